"""Scratch volumes kept from one call to the next, per thread.

The semi-global methods write every cell of their cost volume C and their sums S before they
read it, so the arrays of an earlier call serve a later one of the same shape and dtype. A
fresh array costs the operating system a mapping and a zeroed page for every cell at first
touch: about 3 ms per 50 MB volume on the 2-core reference machine, 5 to 8 % of sgm-census's
time on Motorcycle (OpenCV's StereoSGBM keeps its buffer between calls for the same reason).

What a session lends lives until it ends; then the arrays join the calling thread's kept ones,
the least recently used of which are freed beyond :data:`KEEP_BYTES` (an array larger than
that is never kept: a full-size volume of gigabytes is not held between calls). Arrays are
kept by key, shape and dtype, so a small call between two large ones (a warm-up on a crop)
does not push the large ones out; a large array of a new shape frees its key's kept arrays
before it is made (:data:`SMALL_BYTES`), so the volumes of an earlier size (the previous strip
of ``bands``, another scene) never add to a call's peak. What stays on top of a call's own
memory is at most :data:`KEEP_BYTES` of arrays under keys it does not use, and small ones;
:func:`clear` frees them. Every thread has its own, so concurrent calls from threads never
share one.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from contextlib import contextmanager

import numpy as np

__all__ = ["KEEP_BYTES", "SMALL_BYTES", "Scratch", "session", "empty", "clear", "kept_bytes"]

#: The most bytes of scratch arrays a thread keeps between sessions.
KEEP_BYTES = 256 * 2**20
#: A new array of at least this many bytes frees the kept arrays of its key before it is made.
SMALL_BYTES = 2**20

_local = threading.local()


class Scratch:
    """The arrays one session lends, by key (a name the caller chooses, unique in its session)."""

    def __init__(self, kept: OrderedDict):
        self._kept = kept
        self.lent: dict = {}

    def empty(self, key: str, shape, dtype) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype``: a kept one of the same key, shape
        and dtype where there is one, else a new one. The caller writes every cell it reads,
        and drops every reference to it when the session ends."""
        if key in self.lent:
            raise ValueError(f"scratch key {key!r} lent twice in one session")
        shape, dtype = tuple(int(n) for n in shape), np.dtype(dtype)
        a = self._kept.pop((key, shape, dtype.str), None)
        if a is None:
            if np.prod(shape, dtype=np.int64) * dtype.itemsize >= SMALL_BYTES:
                # a large new one frees the key's other kept arrays first, so a call's volumes
                # never sit beside those of an earlier size (strips of bands, another scene)
                for k in [k for k in self._kept if k[0] == key]:
                    del self._kept[k]
            a = np.empty(shape, dtype)
        self.lent[key] = a
        return a


def empty(ws: Scratch | None, key: str, shape, dtype) -> np.ndarray:
    """``ws.empty(key, shape, dtype)``, or a new array where ``ws`` is None (a caller without a
    session): one spelling for the functions that take an optional :class:`Scratch`."""
    return np.empty(shape, dtype) if ws is None else ws.empty(key, shape, dtype)


def _kept() -> OrderedDict:
    kept = getattr(_local, "kept", None)
    if kept is None:
        kept = _local.kept = OrderedDict()
    return kept


@contextmanager
def session():
    """A :class:`Scratch` whose arrays are kept for this thread's later sessions when it ends
    normally (an error frees them), the least recently used beyond :data:`KEEP_BYTES` freed."""
    kept = _kept()
    ws = Scratch(kept)
    ok = False
    try:
        yield ws
        ok = True
    finally:
        if ok:
            for key, a in ws.lent.items():
                if a.nbytes <= KEEP_BYTES:
                    kept[(key, a.shape, a.dtype.str)] = a  # the most recent last
            total = sum(a.nbytes for a in kept.values())
            while total > KEEP_BYTES:
                total -= kept.popitem(last=False)[1].nbytes
        ws.lent = {}


def clear() -> None:
    """Free the calling thread's kept arrays."""
    _kept().clear()


def kept_bytes() -> int:
    """Bytes the calling thread keeps between sessions."""
    return sum(a.nbytes for a in _kept().values())
