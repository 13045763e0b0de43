"""FrameJoiner: the release rules, against a brute-force reference over seeded random arrival orders."""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

import pytest

from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame

MS = 1_000_000


def make(wait_ms: int | None = 100, max_behind: int | None = 4, overtake: bool = False) -> FrameJoiner:
    return FrameJoiner(JoinConfig("image", ("mask", "joints"), max_behind=max_behind,
                                  wait_ns=None if wait_ms is None else wait_ms * MS, overtake=overtake))


# -- a brute-force reference: every rule re-evaluated from the whole history of inputs -----------------
@dataclass
class Reference:
    """Keeps every input ever given; at each poll recomputes from scratch which frames are due."""

    config: JoinConfig
    inputs: list[tuple[str, int, Any, int]] = field(default_factory=list)  # (key, stamp, value, now)
    released: list[int] = field(default_factory=list)
    late: int = 0

    def add(self, key: str, stamp: int, value: Any, now: int) -> bool:
        if self.released and stamp <= self.released[-1]:
            self.late += 1
            return False
        self.inputs.append((key, stamp, value, now))
        return True

    def _frame(self, stamp: int) -> tuple[dict[str, Any], int]:
        items: dict[str, Any] = {}
        anchor_at = -1
        for key, s, value, now in self.inputs:
            if s == stamp:
                if key == self.config.anchor and anchor_at < 0:
                    anchor_at = now
                items[key] = value
        return items, anchor_at

    def _waiting(self) -> list[int]:
        done = set(self.released)
        last = self.released[-1] if self.released else None
        stamps = {s for k, s, _, _ in self.inputs if k == self.config.anchor}
        return sorted(s for s in stamps if s not in done and (last is None or s > last))

    def poll(self, now: int, flush: bool = False) -> list[tuple[int, dict[str, Any], bool]]:
        out: list[tuple[int, dict[str, Any], bool]] = []
        c = self.config
        while True:
            waiting = self._waiting()
            if not waiting:
                return out
            head = waiting[0]
            items, anchor_at = self._frame(head)
            complete = all(k in items for k in c.inputs)
            later_complete = any(all(k in self._frame(s)[0] for k in c.inputs) for s in waiting[1:])
            due = (flush or complete
                   or (c.max_behind is not None and len(waiting) - 1 >= c.max_behind)
                   or (c.wait_ns is not None and now - anchor_at >= c.wait_ns)
                   or (c.overtake and later_complete))
            if not due:
                return out
            self.released.append(head)
            out.append((head, items, complete))


def _as_tuples(frames: list[JoinedFrame]) -> list[tuple[int, dict[str, Any], bool]]:
    return [(f.stamp_ns, f.items, f.complete) for f in frames]


def _arrivals(rng: random.Random, n: int, drop: float) -> list[tuple[str, int]]:
    """Inputs of ``n`` frames (stamps 10, 20, ...), each key dropped with probability ``drop`` (never
    the anchor), in an order where each input arrives up to a few frames late."""
    events = []
    for i in range(n):
        for key in ("image", "mask", "joints"):
            if key != "image" and rng.random() < drop:
                continue
            events.append((i + rng.uniform(0.0, 3.0), key, 10 * (i + 1)))
    events.sort()
    return [(k, s) for _, k, s in events]


@pytest.mark.parametrize("seed", range(40))
def test_random_arrival_orders_match_the_reference(seed: int) -> None:
    rng = random.Random(seed)
    config = JoinConfig("image", ("mask", "joints"),
                        max_behind=rng.choice([None, 0, 1, 3]),
                        wait_ns=rng.choice([None, 5 * MS, 40 * MS]),
                        max_orphans=1000, overtake=rng.random() < 0.5)
    joiner, ref = FrameJoiner(config), Reference(config)
    now = 0
    got: list[tuple[int, dict[str, Any], bool]] = []
    want: list[tuple[int, dict[str, Any], bool]] = []
    for key, stamp in _arrivals(rng, 30, drop=rng.choice([0.0, 0.2])):
        now += rng.randrange(0, 4 * MS)
        value = f"{key}{stamp}"
        assert joiner.add(key, stamp, value, now) == ref.add(key, stamp, value, now)
        got += _as_tuples(joiner.poll(now))
        want += ref.poll(now)
        assert got == want
        if rng.random() < 0.2:  # a timer tick without input
            now += rng.randrange(0, 10 * MS)
            got += _as_tuples(joiner.poll(now))
            want += ref.poll(now)
    got += _as_tuples(joiner.flush())
    want += ref.poll(now, flush=True)
    assert got == want
    assert joiner.stats.late_dropped == ref.late
    stamps = [s for s, _, _ in got]
    assert stamps == sorted(set(stamps))  # strictly increasing, each frame once
    assert joiner.stats.released_complete + joiner.stats.released_incomplete == len(got)
    assert joiner.pending == 0


def test_every_frame_released_once_without_waiting_limits_after_flush() -> None:
    rng = random.Random(7)
    joiner = make(wait_ms=None, max_behind=None)
    arrivals = _arrivals(rng, 20, drop=0.3)
    out: list[JoinedFrame] = []
    for key, stamp in arrivals:
        joiner.add(key, stamp, key)
        out += joiner.poll()
    out += joiner.flush()
    assert [f.stamp_ns for f in out] == [10 * (i + 1) for i in range(20)]
    for f in out:
        assert f.complete == ("mask" in f.items and "joints" in f.items)


def test_complete_frame_released_once_all_inputs_arrive() -> None:
    s = make()
    assert s.add("mask", 10, "m10", now_ns=0)
    assert s.add("image", 10, "i10", now_ns=1)
    assert s.poll(1) == []
    assert s.add("joints", 10, "j10", now_ns=2)
    out = s.poll(2)
    assert len(out) == 1
    f = out[0]
    assert f.stamp_ns == 10 and f.complete
    assert f.items == {"image": "i10", "mask": "m10", "joints": "j10"}
    assert s.pending == 0 and s.stats.released_complete == 1


def test_incomplete_frame_released_after_bounded_wait_and_late_input_dropped() -> None:
    s = make(wait_ms=100)
    s.add("image", 10, "i", now_ns=0)
    s.add("mask", 10, "m", now_ns=5 * MS)
    assert s.poll(99 * MS) == []
    out = s.poll(100 * MS)
    assert len(out) == 1 and not out[0].complete
    assert out[0].get("joints") is None and out[0].get("mask") == "m"
    assert not s.add("joints", 10, "j", now_ns=101 * MS)
    assert s.stats.late_dropped == 1


def test_frames_released_in_stamp_order_even_if_later_completes_first() -> None:
    s = make(wait_ms=100)
    s.add("image", 10, "i10", now_ns=0)
    s.add("image", 20, "i20", now_ns=1)
    s.add("mask", 20, "m20", 2)
    s.add("joints", 20, "j20", 3)
    assert s.poll(3) == []  # 20 complete but 10 is still waiting
    out = s.poll(100 * MS)
    assert [(f.stamp_ns, f.complete) for f in out] == [(10, False), (20, True)]


def test_overtake_gives_up_on_older_frames() -> None:
    s = make(wait_ms=None, max_behind=None, overtake=True)
    s.add("image", 10, "i10")
    s.add("image", 20, "i20")
    s.add("image", 30, "i30")
    assert s.poll() == []
    s.add("mask", 20, "m20")
    s.add("joints", 20, "j20")
    assert [(f.stamp_ns, f.complete) for f in s.poll()] == [(10, False), (20, True)]
    assert s.pending == 1


def test_max_behind_counts_newer_frames() -> None:
    s = make(wait_ms=None, max_behind=2)
    s.add("image", 1, "a")
    s.add("image", 2, "b")
    assert s.poll() == []
    s.add("image", 3, "c")
    assert [f.stamp_ns for f in s.poll()] == [1]
    assert s.pending == 2
    zero = make(wait_ms=None, max_behind=0)
    zero.add("image", 1, "a")
    assert [(f.stamp_ns, f.complete) for f in zero.poll()] == [(1, False)]


def test_settle_missing_waiting_and_set_max_behind() -> None:
    s = make(wait_ms=None, max_behind=None)
    s.add("image", 1, "a")
    s.add("image", 2, "b")
    s.add("mask", 2, "m")
    assert (s.pending, s.waiting, s.missing("mask"), s.missing("joints")) == (2, 2, 1, 2)
    s.settle(1)
    assert s.waiting == 1 and s.missing("mask") == 1  # settled, still without its mask
    assert [(f.stamp_ns, f.complete) for f in s.poll()] == [(1, True)]
    with pytest.raises(KeyError, match="no waiting frame"):
        s.settle(1)
    s.set_max_behind(0)
    assert s.max_behind == 0
    assert [f.stamp_ns for f in s.poll()] == [2]
    with pytest.raises(ValueError, match="max_behind"):
        s.set_max_behind(-1)


def test_orphans_bounded_and_dropped_once_a_newer_frame_is_released() -> None:
    s = FrameJoiner(JoinConfig("image", ("mask",), max_orphans=2))
    for stamp in (1, 2, 3):
        s.add("mask", stamp, stamp)
    assert s.stats.orphans_dropped == 1  # the oldest of three
    s.add("image", 7, "i7")
    s.add("image", 8, "i8")
    out = s.flush()
    assert [f.stamp_ns for f in out] == [7, 8]
    assert s.stats.orphans_dropped == 3
    assert s.flush() == [] and s.poll() == []


def test_duplicates_keep_the_newest() -> None:
    s = FrameJoiner(JoinConfig("image", ("mask",)))
    s.add("mask", 1, "old")
    s.add("mask", 1, "new")
    s.add("image", 1, "i")
    assert s.poll()[0].get("mask") == "new" and s.stats.duplicates == 1


def test_degenerate_joins() -> None:
    anchor_only = FrameJoiner(JoinConfig("image", ()))
    anchor_only.add("image", 5, "i")
    assert [(f.stamp_ns, f.complete) for f in anchor_only.poll()] == [(5, True)]
    empty = make()
    assert empty.poll(10**12) == [] and empty.flush() == [] and empty.pending == 0
    narrowed = make(wait_ms=None, max_behind=None)
    narrowed.set_expected(["mask"])
    narrowed.add("image", 1, "i")
    narrowed.add("mask", 1, "m")
    out = narrowed.poll()
    assert len(out) == 1 and out[0].complete and narrowed.expected == ("mask",)


def test_bad_input_and_bad_config_raise() -> None:
    s = make()
    with pytest.raises(KeyError, match="unknown key 'clubs'"):
        s.add("clubs", 1, None)
    with pytest.raises(KeyError, match="not in the configured"):
        s.set_expected(["club"])
    with pytest.raises(ValueError, match="anchor"):
        JoinConfig("image", ("image",))
    with pytest.raises(ValueError, match="anchor"):
        JoinConfig("", ("mask",))
    with pytest.raises(ValueError, match="duplicate"):
        JoinConfig("image", ("mask", "mask"))
    with pytest.raises(ValueError, match="wait_ns"):
        JoinConfig("image", ("mask",), wait_ns=-1)
    with pytest.raises(ValueError, match="max_behind"):
        JoinConfig("image", ("mask",), max_behind=-1)
    with pytest.raises(ValueError, match="max_orphans"):
        JoinConfig("image", ("mask",), max_orphans=0)
