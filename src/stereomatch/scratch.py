"""Scratch volumes kept from one call to the next, per thread.

The semi-global methods write every cell of their cost volume C and their sums S before they
read it, so the arrays of the previous call serve the next one of the same shape and dtype. A
fresh array costs the operating system a mapping and a zeroed page for every cell at first
touch: about 3 ms per 50 MB volume on the 2-core reference machine, 5 to 8 % of sgm-census's
time on Motorcycle (OpenCV's StereoSGBM keeps its buffer between calls for the same reason).

What a session lends lives until it ends; then, where they add up to at most
:data:`KEEP_BYTES`, the arrays are kept for the calling thread's next session (larger ones are
freed: a full-size volume of gigabytes is not held between calls). :func:`clear` frees them.
Every thread has its own arrays, so concurrent calls from threads never share one.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

import numpy as np

__all__ = ["KEEP_BYTES", "Scratch", "session", "clear", "kept_bytes"]

#: The most bytes of scratch arrays a thread keeps between sessions.
KEEP_BYTES = 256 * 2**20

_local = threading.local()


class Scratch:
    """The arrays one session lends, by key (a name the caller chooses, unique in its session)."""

    def __init__(self, kept: dict):
        self._kept = kept
        self.lent: dict = {}

    def empty(self, key: str, shape, dtype) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype``: the one kept under ``key`` when it
        has both, else a new one. The caller writes every cell it reads, and drops every
        reference to it when the session ends."""
        if key in self.lent:
            raise ValueError(f"scratch key {key!r} lent twice in one session")
        shape, dtype = tuple(int(n) for n in shape), np.dtype(dtype)
        a = self._kept.pop(key, None)
        if a is None or a.shape != shape or a.dtype != dtype:
            a = None  # the old one freed before the new one is allocated
            a = np.empty(shape, dtype)
        self.lent[key] = a
        return a


def _kept() -> dict:
    kept = getattr(_local, "kept", None)
    if kept is None:
        kept = _local.kept = {}
    return kept


@contextmanager
def session():
    """A :class:`Scratch` whose arrays are kept for this thread's next session when it ends
    normally (at most :data:`KEEP_BYTES` of them; an error frees them)."""
    kept = _kept()
    ws = Scratch(kept)
    ok = False
    try:
        yield ws
        ok = True
    finally:
        kept.clear()  # what this session did not borrow again is freed
        if ok and sum(a.nbytes for a in ws.lent.values()) <= KEEP_BYTES:
            kept.update(ws.lent)
        ws.lent = {}


def clear() -> None:
    """Free the calling thread's kept arrays."""
    _kept().clear()


def kept_bytes() -> int:
    """Bytes the calling thread keeps between sessions."""
    return sum(a.nbytes for a in _kept().values())
