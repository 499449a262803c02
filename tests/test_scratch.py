"""Scratch volumes kept between calls: reused, bounded, per thread, and never seen in a result."""

import threading

import numpy as np
import pytest
from helpers import scene

from stereomatch import match, scratch


@pytest.fixture(autouse=True)
def _clear():
    scratch.clear()
    yield
    scratch.clear()


def test_a_session_reuses_the_last_sessions_array_of_the_same_shape_and_dtype():
    with scratch.session() as ws:
        a = ws.empty("C", (4, 5, 6), np.uint16)
    assert scratch.kept_bytes() == a.nbytes
    with scratch.session() as ws:
        assert ws.empty("C", (4, 5, 6), np.uint16) is a
        b = ws.empty("S", (4, 5, 6), np.uint32)  # a key not kept: new
    with scratch.session() as ws:
        assert ws.empty("C", (4, 5, 7), np.uint16) is not a  # another shape
        assert ws.empty("S", (4, 5, 6), np.uint16) is not b  # another dtype
        with pytest.raises(ValueError, match="lent twice"):
            ws.empty("S", (1,), np.uint8)


def test_what_is_kept_is_bounded_least_recently_used_first_and_an_error_keeps_nothing(monkeypatch):
    monkeypatch.setattr(scratch, "KEEP_BYTES", 1000)
    with scratch.session() as ws:
        ws.empty("C", (2000,), np.uint8)
    assert scratch.kept_bytes() == 0  # over the bound: freed
    with scratch.session() as ws:
        big = ws.empty("C", (600,), np.uint8)
    with scratch.session() as ws:  # a small call between two large ones keeps the large array
        small = ws.empty("C", (10,), np.uint8)
    assert scratch.kept_bytes() == 610
    with scratch.session() as ws:
        assert ws.empty("C", (600,), np.uint8) is big
    with scratch.session() as ws:
        ws.empty("S", (390,), np.uint8)  # 1000 bytes kept: all stay
    assert scratch.kept_bytes() == 1000
    with scratch.session() as ws:
        ws.empty("L", (1,), np.uint8)  # one byte over: the least recently used (small) goes
    assert scratch.kept_bytes() == 991
    with scratch.session() as ws:
        assert ws.empty("C", (10,), np.uint8) is not small
        assert ws.empty("S", (390,), np.uint8) is not None
    assert scratch.kept_bytes() == 401  # big, now the least recently used, made room
    with scratch.session() as ws:
        assert ws.empty("C", (600,), np.uint8) is not big
    with pytest.raises(RuntimeError), scratch.session() as ws:
        ws.empty("C", (600,), np.uint8)
        raise RuntimeError
    assert scratch.kept_bytes() == 400  # the lent array is freed with the error


def test_threads_never_share_an_array():
    with scratch.session() as ws:
        mine = ws.empty("C", (8,), np.float32)
    seen = []

    def other():
        with scratch.session() as ws:
            seen.append(ws.empty("C", (8,), np.float32))

    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert seen[0] is not mine
    with scratch.session() as ws:
        assert ws.empty("C", (8,), np.float32) is mine


@pytest.mark.parametrize("method", ["sgm", "mgm"])
def test_a_map_does_not_depend_on_the_call_before_it(method):
    """The volumes of a call on another scene are reused and every cell is written again: the
    maps equal those of a call with nothing kept, and the volumes were indeed kept."""
    a = scene("slanted", w=48, h=30, ndisp=8)
    b = scene("occlusion", w=48, h=30, ndisp=8)
    kw = dict(method=method, cost="census", ndisp=8)
    scratch.clear()
    fresh = match(b[0], b[1], **kw)
    match(a[0], a[1], **kw)
    assert scratch.kept_bytes() > 0
    np.testing.assert_array_equal(match(b[0], b[1], **kw), fresh)


def test_a_large_array_of_a_new_shape_frees_its_keys_kept_arrays_first(monkeypatch):
    """Strips of different heights, or another scene: the volumes of the earlier size are freed
    before the new ones are made, so they never add to a call's peak; small ones (a warm-up on
    a crop) free nothing."""
    monkeypatch.setattr(scratch, "SMALL_BYTES", 100)
    with scratch.session() as ws:
        big = ws.empty("C", (400,), np.uint8)
        other = ws.empty("S", (400,), np.uint8)
    with scratch.session() as ws:
        ws.empty("C", (50,), np.uint8)  # small: the big one stays
    assert scratch.kept_bytes() == 850
    with scratch.session() as ws:
        assert ws.empty("C", (400,), np.uint8) is big
    with scratch.session() as ws:
        ws.empty("C", (300,), np.uint8)  # large and new: C's kept arrays (400 and 50) go first
        assert scratch.kept_bytes() == 400  # S's stays
    assert scratch.kept_bytes() == 700
    with scratch.session() as ws:
        assert ws.empty("S", (400,), np.uint8) is other
