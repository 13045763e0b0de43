"""Exact-stamp synchroniser with a bounded wait (pure Python, no ROS).

Every upstream node stamps its outputs with the source image's stamp, so inputs of one frame are joined
by *equal* stamps (int nanoseconds), not by nearest time. A frame is anchored on one key (the image): it is
released when every expected key has arrived, or when it has waited ``wait_ns`` since its anchor arrived,
or when more than ``max_pending`` frames are queued behind it -- then it is fitted with what arrived.
Frames are released strictly in increasing stamp order, because the motion optimizer is sequential; a
message for a stamp that has already been released is counted as late and dropped.

Time is passed in explicitly (``now_ns``), so the synchroniser is deterministic and testable; the node
passes its clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class SyncConfig:
    """Synchroniser settings.

    anchor: key whose arrival creates a frame (the image); frames without it are never released.
    expected: the other keys a frame waits for.
    wait_ns: longest wait after the anchor arrived before the frame is released incomplete, ns.
    max_pending: most frames queued; beyond it the oldest is released incomplete.
    max_orphans: most stamps held that have inputs but no anchor yet; the oldest are dropped beyond it.
    """

    anchor: str
    expected: tuple[str, ...]
    wait_ns: int = 500_000_000
    max_pending: int = 8
    max_orphans: int = 64

    def __post_init__(self) -> None:
        if not self.anchor:
            raise ValueError("SyncConfig.anchor must be a non-empty key")
        if self.anchor in self.expected:
            raise ValueError(f"SyncConfig.anchor {self.anchor!r} must not also be in expected")
        if len(set(self.expected)) != len(self.expected):
            raise ValueError(f"SyncConfig.expected has duplicate keys: {self.expected}")
        if self.wait_ns < 0:
            raise ValueError(f"SyncConfig.wait_ns must be >= 0, got {self.wait_ns}")
        if self.max_pending < 1:
            raise ValueError(f"SyncConfig.max_pending must be >= 1, got {self.max_pending}")
        if self.max_orphans < 1:
            raise ValueError(f"SyncConfig.max_orphans must be >= 1, got {self.max_orphans}")


@dataclass
class SyncedFrame:
    """One released frame: the anchor and whichever expected inputs arrived (missing keys absent)."""

    stamp_ns: int
    items: dict[str, Any]
    complete: bool

    def get(self, key: str) -> Any:
        """The input for ``key``, or None if it did not arrive."""
        return self.items.get(key)


@dataclass
class _Slot:
    items: dict[str, Any] = field(default_factory=dict)
    anchor_time_ns: int | None = None


@dataclass
class SyncStats:
    """Counters since construction."""

    released_complete: int = 0
    released_incomplete: int = 0
    late_dropped: int = 0
    orphans_dropped: int = 0
    duplicates: int = 0


class StampSync:
    """Joins keyed messages by exact stamp; see the module docstring for the release rules."""

    def __init__(self, config: SyncConfig) -> None:
        self.config = config
        self._keys = frozenset((config.anchor, *config.expected))
        self._expected: tuple[str, ...] = config.expected
        self._slots: dict[int, _Slot] = {}
        self._last_released: int | None = None
        self.stats = SyncStats()

    @property
    def expected(self) -> tuple[str, ...]:
        """Keys a frame currently waits for (a subset of ``config.expected``)."""
        return self._expected

    def set_expected(self, keys: tuple[str, ...] | list[str]) -> None:
        """Wait only for ``keys`` from now on (e.g. the inputs that have a live publisher)."""
        bad = [k for k in keys if k not in self.config.expected]
        if bad:
            raise KeyError(f"StampSync.set_expected: {bad} not in the configured {self.config.expected}")
        self._expected = tuple(keys)

    @property
    def pending(self) -> int:
        """Number of anchored frames waiting."""
        return sum(1 for s in self._slots.values() if s.anchor_time_ns is not None)

    def add(self, key: str, stamp_ns: int, value: Any, now_ns: int) -> list[SyncedFrame]:
        """Store one input; returns the frames this releases (possibly none), in stamp order."""
        if key not in self._keys:
            raise KeyError(f"StampSync: unknown key {key!r}; expected one of {sorted(self._keys)}")
        stamp_ns = int(stamp_ns)
        if self._last_released is not None and stamp_ns <= self._last_released:
            self.stats.late_dropped += 1
            return self.poll(now_ns)
        slot = self._slots.setdefault(stamp_ns, _Slot())
        if key in slot.items:
            self.stats.duplicates += 1  # keep the newest
        slot.items[key] = value
        if key == self.config.anchor and slot.anchor_time_ns is None:
            slot.anchor_time_ns = int(now_ns)
        self._drop_orphans()
        return self.poll(now_ns)

    def poll(self, now_ns: int) -> list[SyncedFrame]:
        """Release every frame that is due at ``now_ns`` (call from a timer too)."""
        out: list[SyncedFrame] = []
        while True:
            anchored = sorted(s for s, sl in self._slots.items() if sl.anchor_time_ns is not None)
            if not anchored:
                break
            head = anchored[0]
            slot = self._slots[head]
            complete = all(k in slot.items for k in self._expected)
            assert slot.anchor_time_ns is not None
            timed_out = now_ns - slot.anchor_time_ns >= self.config.wait_ns
            overflow = len(anchored) > self.config.max_pending
            if not (complete or timed_out or overflow):
                break
            out.append(self._release(head, complete))
        return out

    def flush(self) -> list[SyncedFrame]:
        """Release every anchored frame now, complete or not (end of stream)."""
        out = []
        for stamp in sorted(s for s, sl in self._slots.items() if sl.anchor_time_ns is not None):
            slot = self._slots[stamp]
            out.append(self._release(stamp, all(k in slot.items for k in self._expected)))
        return out

    def _release(self, stamp: int, complete: bool) -> SyncedFrame:
        slot = self._slots.pop(stamp)
        self._last_released = stamp
        # Anything older that never got its anchor can no longer be released.
        for s in [s for s in self._slots if s <= stamp]:
            del self._slots[s]
            self.stats.orphans_dropped += 1
        if complete:
            self.stats.released_complete += 1
        else:
            self.stats.released_incomplete += 1
        return SyncedFrame(stamp, dict(slot.items), complete)

    def _drop_orphans(self) -> None:
        orphans = sorted(s for s, sl in self._slots.items() if sl.anchor_time_ns is None)
        while len(orphans) > self.config.max_orphans:
            del self._slots[orphans.pop(0)]
            self.stats.orphans_dropped += 1
