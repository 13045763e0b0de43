"""Tests for the exact-stamp synchroniser."""

from __future__ import annotations

import pytest

from golf_tracking.core.streams.joiner import StampSync, SyncConfig

MS = 1_000_000


def make(wait_ms: int = 100, max_pending: int = 4) -> StampSync:
    return StampSync(SyncConfig("image", ("mask", "joints"), wait_ns=wait_ms * MS, max_pending=max_pending))


def test_complete_frame_released_once_all_inputs_arrive() -> None:
    s = make()
    assert s.add("mask", 10, "m10", now_ns=0) == []
    assert s.add("image", 10, "i10", now_ns=1) == []
    out = s.add("joints", 10, "j10", now_ns=2)
    assert len(out) == 1
    f = out[0]
    assert f.stamp_ns == 10 and f.complete
    assert f.items == {"image": "i10", "mask": "m10", "joints": "j10"}
    assert s.pending == 0 and s.stats.released_complete == 1


def test_incomplete_frame_released_after_bounded_wait() -> None:
    s = make(wait_ms=100)
    s.add("image", 10, "i", now_ns=0)
    s.add("mask", 10, "m", now_ns=5 * MS)
    assert s.poll(99 * MS) == []
    out = s.poll(100 * MS)
    assert len(out) == 1 and not out[0].complete
    assert out[0].get("joints") is None and out[0].get("mask") == "m"
    # The missing input arriving now is late and dropped.
    assert s.add("joints", 10, "j", now_ns=101 * MS) == []
    assert s.stats.late_dropped == 1


def test_frames_released_in_stamp_order_even_if_later_completes_first() -> None:
    s = make(wait_ms=100)
    s.add("image", 10, "i10", now_ns=0)
    s.add("image", 20, "i20", now_ns=1)
    assert s.add("mask", 20, "m20", 2) == []
    assert s.add("joints", 20, "j20", 3) == []  # 20 complete but 10 is still waiting
    out = s.poll(100 * MS)
    assert [f.stamp_ns for f in out] == [10, 20]
    assert [f.complete for f in out] == [False, True]


def test_overflow_releases_oldest() -> None:
    s = make(wait_ms=10_000, max_pending=2)
    s.add("image", 1, "a", 0)
    s.add("image", 2, "b", 0)
    out = s.add("image", 3, "c", 0)
    assert [f.stamp_ns for f in out] == [1]
    assert s.pending == 2


def test_orphans_before_released_stamp_are_dropped_and_flush_releases_all() -> None:
    s = make(wait_ms=10_000)
    s.add("mask", 5, "m5", 0)  # never gets its image
    s.add("image", 7, "i7", 0)
    s.add("image", 8, "i8", 0)
    out = s.flush()
    assert [f.stamp_ns for f in out] == [7, 8]
    assert s.stats.orphans_dropped == 1
    assert s.flush() == []


def test_bad_input_rejected() -> None:
    s = make()
    with pytest.raises(KeyError, match="unknown key 'clubs'"):
        s.add("clubs", 1, None, 0)
    with pytest.raises(ValueError, match="anchor"):
        SyncConfig("image", ("image",))
    with pytest.raises(ValueError, match="wait_ns"):
        SyncConfig("image", ("mask",), wait_ns=-1)
    with pytest.raises(ValueError, match="max_pending"):
        SyncConfig("image", ("mask",), max_pending=0)


def test_set_expected_narrows_the_wait() -> None:
    s = make(wait_ms=10_000)
    s.set_expected(["mask"])
    s.add("image", 1, "i", 0)
    out = s.add("mask", 1, "m", 0)
    assert len(out) == 1 and out[0].complete and s.expected == ("mask",)
    with pytest.raises(KeyError, match="not in the configured"):
        s.set_expected(["club"])
