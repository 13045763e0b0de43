"""Joins a node's per-frame inputs by exact stamp, with bounded waiting and end of stream (pure Python).

Every upstream node stamps its outputs with the source image's stamp, so the inputs of one frame are
joined by *equal* stamps (int ns), not by nearest time. A frame exists once its *anchor* input (the
image) has arrived; it is complete when every *expected* input has arrived too, or when the node
:meth:`~FrameJoiner.settle` s it (e.g. an image that cannot be decoded needs no mask).

Frames are released strictly in increasing stamp order (the consumers are sequential), from
:meth:`~FrameJoiner.poll`, when the oldest waiting frame

* is complete; or
* has ``max_behind`` newer anchored frames waiting behind it (a bound in frames: deterministic, the
  rule for offline runs); or
* has waited ``wait_ns`` since its anchor arrived, on the clock the node passes in as ``now_ns`` (a
  bound in time: live runs); or
* (``overtake``) a newer frame is complete: the older ones are given up on.

:meth:`~FrameJoiner.flush` releases every waiting frame (end of stream). An input for a stamp at or
before the last released one is *late*: it is counted and dropped. Inputs whose anchor has not arrived
(orphans) are held, at most ``max_orphans`` stamps (the oldest are dropped beyond), and dropped once a
newer frame is released.

Time is only ever what the caller passes in, so the joiner is deterministic and testable.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["FrameJoiner", "JoinConfig", "JoinStats", "JoinedFrame"]


@dataclass(frozen=True)
class JoinConfig:
    """Joiner settings.

    anchor: key whose arrival creates a frame (the image); inputs: the other keys a frame may wait for.
    max_behind: newer anchored frames after which a waiting frame is released incomplete (None = no
    bound in frames; 0 = never wait). wait_ns: longest wait after the anchor arrived, ns of the caller's
    clock (None = no bound in time). max_orphans: most stamps held without an anchor. overtake: a
    complete frame releases the older incomplete ones before it instead of waiting behind them.
    """

    anchor: str
    inputs: tuple[str, ...]
    max_behind: int | None = None
    wait_ns: int | None = None
    max_orphans: int = 64
    overtake: bool = False

    def __post_init__(self) -> None:
        if not self.anchor:
            raise ValueError("JoinConfig.anchor must be a non-empty key")
        if self.anchor in self.inputs:
            raise ValueError(f"JoinConfig.anchor {self.anchor!r} must not also be in inputs")
        if len(set(self.inputs)) != len(self.inputs):
            raise ValueError(f"JoinConfig.inputs has duplicate keys: {self.inputs}")
        if self.max_behind is not None and self.max_behind < 0:
            raise ValueError(f"JoinConfig.max_behind must be >= 0 or None, got {self.max_behind}")
        if self.wait_ns is not None and self.wait_ns < 0:
            raise ValueError(f"JoinConfig.wait_ns must be >= 0 or None, got {self.wait_ns}")
        if self.max_orphans < 1:
            raise ValueError(f"JoinConfig.max_orphans must be >= 1, got {self.max_orphans}")


@dataclass
class JoinedFrame:
    """One released frame: stamp (ns), the anchor and whichever inputs arrived (missing keys absent),
    and whether it was complete."""

    stamp_ns: int
    items: dict[str, Any]
    complete: bool

    def get(self, key: str) -> Any:
        """The input for ``key``, or None if it did not arrive."""
        return self.items.get(key)


@dataclass
class JoinStats:
    """Counters since construction."""

    released_complete: int = 0
    released_incomplete: int = 0
    late_dropped: int = 0
    orphans_dropped: int = 0
    duplicates: int = 0


@dataclass
class _Slot:
    items: dict[str, Any] = field(default_factory=dict)
    anchor_ns: int | None = None  # caller's clock when the anchor arrived; None = orphan
    settled: bool = False


class FrameJoiner:
    """Joins keyed inputs by exact stamp; see the module docstring for the release rules."""

    def __init__(self, config: JoinConfig) -> None:
        self.config = config
        self._keys = frozenset((config.anchor, *config.inputs))
        self._expected: tuple[str, ...] = config.inputs
        self._max_behind = config.max_behind
        self._slots: dict[int, _Slot] = {}
        self._last_released: int | None = None
        self.stats = JoinStats()

    # -- settings that may change while running ---------------------------------------------------------
    @property
    def expected(self) -> tuple[str, ...]:
        """Keys a frame currently waits for (a subset of ``config.inputs``)."""
        return self._expected

    def set_expected(self, keys: Iterable[str]) -> None:
        """Wait only for ``keys`` from now on (e.g. the inputs that have a live publisher)."""
        keys = tuple(keys)
        bad = [k for k in keys if k not in self.config.inputs]
        if bad:
            raise KeyError(f"FrameJoiner.set_expected: {bad} not in the configured {self.config.inputs}")
        self._expected = keys

    @property
    def max_behind(self) -> int | None:
        """The bound in frames now in force (see :class:`JoinConfig`)."""
        return self._max_behind

    def set_max_behind(self, max_behind: int | None) -> None:
        """Change the bound in frames (e.g. stop waiting for an input that is not coming)."""
        if max_behind is not None and max_behind < 0:
            raise ValueError(f"FrameJoiner.set_max_behind: must be >= 0 or None, got {max_behind}")
        self._max_behind = max_behind

    # -- state ------------------------------------------------------------------------------------------
    @property
    def pending(self) -> int:
        """Number of anchored frames waiting."""
        return sum(1 for s in self._slots.values() if s.anchor_ns is not None)

    @property
    def waiting(self) -> int:
        """Number of anchored frames waiting that are not complete."""
        return sum(1 for s in self._slots.values() if s.anchor_ns is not None and not self._complete(s))

    def missing(self, key: str) -> int:
        """Number of anchored frames waiting that do not hold ``key`` (settled ones included)."""
        return sum(1 for s in self._slots.values() if s.anchor_ns is not None and key not in s.items)

    # -- input ------------------------------------------------------------------------------------------
    def add(self, key: str, stamp_ns: int, value: Any, now_ns: int = 0) -> bool:
        """Store one input (``now_ns``: the caller's clock, read only for an anchor when ``wait_ns`` is
        set). Returns False when the input is late (dropped and counted). Call :meth:`poll` next."""
        if key not in self._keys:
            raise KeyError(f"FrameJoiner: unknown key {key!r}; expected one of {sorted(self._keys)}")
        stamp_ns = int(stamp_ns)
        if self._last_released is not None and stamp_ns <= self._last_released:
            self.stats.late_dropped += 1
            return False
        slot = self._slots.setdefault(stamp_ns, _Slot())
        if key in slot.items:
            self.stats.duplicates += 1  # keep the newest
        slot.items[key] = value
        if key == self.config.anchor and slot.anchor_ns is None:
            slot.anchor_ns = int(now_ns)
        if slot.anchor_ns is None:
            self._drop_orphans()
        return True

    def settle(self, stamp_ns: int) -> None:
        """The anchored frame at ``stamp_ns`` waits for nothing more (KeyError if there is none)."""
        slot = self._slots.get(int(stamp_ns))
        if slot is None or slot.anchor_ns is None:
            raise KeyError(f"FrameJoiner.settle: no waiting frame at stamp {stamp_ns}")
        slot.settled = True

    # -- output -----------------------------------------------------------------------------------------
    def poll(self, now_ns: int = 0) -> list[JoinedFrame]:
        """Release every frame that is due at ``now_ns`` (the caller's clock), in stamp order."""
        anchored = sorted(s for s, sl in self._slots.items() if sl.anchor_ns is not None)
        out: list[JoinedFrame] = []
        wait_ns, behind = self.config.wait_ns, self._max_behind
        while anchored:
            slot = self._slots[anchored[0]]
            complete = self._complete(slot)
            assert slot.anchor_ns is not None
            due = (complete
                   or (behind is not None and len(anchored) - 1 >= behind)
                   or (wait_ns is not None and now_ns - slot.anchor_ns >= wait_ns)
                   or (self.config.overtake and any(self._complete(self._slots[s]) for s in anchored[1:])))
            if not due:
                break
            out.append(self._release(anchored.pop(0), complete))
        return out

    def flush(self) -> list[JoinedFrame]:
        """Release every anchored frame now, complete or not (end of stream)."""
        return [self._release(stamp, self._complete(self._slots[stamp]))
                for stamp in sorted(s for s, sl in self._slots.items() if sl.anchor_ns is not None)]

    # -- internals --------------------------------------------------------------------------------------
    def _complete(self, slot: _Slot) -> bool:
        return slot.settled or all(k in slot.items for k in self._expected)

    def _release(self, stamp: int, complete: bool) -> JoinedFrame:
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
        return JoinedFrame(stamp, slot.items, complete)

    def _drop_orphans(self) -> None:
        orphans = sorted(s for s, sl in self._slots.items() if sl.anchor_ns is None)
        for s in orphans[:max(len(orphans) - self.config.max_orphans, 0)]:
            del self._slots[s]
            self.stats.orphans_dropped += 1
