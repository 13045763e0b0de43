"""Live frame dropping: a node that is behind drops frames, and says how many, instead of lagging.

Live (``offline:=false``), images come with sensor-data QoS (best effort, a short keep-last queue: the
transport itself overwrites what a slow subscriber did not take) and every image-consuming node passes
each frame through its :class:`LiveGate` before working on it. The gate

* drops a frame older than ``max_age_s`` (parameter, default 0.5 s): its age is the node's clock minus
  the image stamp, less the clock offset when the camera's clock is not the node's (a first frame more
  than ``CLOCK_SKEW_S`` off sets the offset; the smallest offset seen since is kept, so the age is then
  the delay beyond the fastest frame's);
* counts the frames the node never saw (the transport dropped them): a stamp gap of n camera periods
  (:meth:`LiveGate.period_ns`) means n - 1 frames lost before the node;
* counts frames the node itself gave up on (:meth:`LiveGate.supersede`: a newer frame was ready).

Diagnostics values: ``dropped_frames`` (all three), ``dropped_stale``, ``dropped_unseen``,
``dropped_superseded``, ``max_age_ms`` (oldest frame processed, ms) and ``age_ms_last``. Offline the
gate admits everything and counts nothing: bag replay stays lossless.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from golf_tracking.nodes.base import GolfNode, declare_param

__all__ = ["CLOCK_SKEW_S", "PERIOD_FLOOR", "PERIOD_STEPS", "LiveGate"]

#: A first frame whose stamp is further than this from the node's clock is from another clock (s).
CLOCK_SKEW_S = 60.0
#: Stamp steps the frame period is estimated from, and the fraction of their median below which a step
#: is a burst (two frames stamped nearly together), not a period.
PERIOD_STEPS = 31
PERIOD_FLOOR = 0.6


class LiveGate:
    """Admits or drops a live node's frames by age; see the module docstring. Stamps in ns."""

    def __init__(self, node: GolfNode, *, offline: bool) -> None:
        max_age = declare_param(node, "max_age_s", 0.5, "Live: a frame older than this (image stamp vs "
                                "the node's clock) is dropped, not processed, and counted in the "
                                "diagnostics' dropped_frames; 0 = never (offline runs drop nothing)",
                                float_range=(0.0, 60.0, 0.0), read_only=True)
        self._node = node
        self.enabled = not offline
        self.max_age_ns = int(round(max_age * 1e9))
        self.stale = 0
        self.unseen = 0
        self.superseded = 0
        self.max_age_seen_ns = 0
        self._offset: int | None = None
        self._last_stamp: int | None = None
        self._steps: deque[int] = deque(maxlen=PERIOD_STEPS)

    @property
    def dropped(self) -> int:
        """Frames dropped so far, for every reason."""
        return self.stale + self.unseen + self.superseded

    def age_ns(self, stamp_ns: int, now_ns: int) -> int:
        """Age of the frame stamped ``stamp_ns`` at ``now_ns`` (the node's clock), clock offset removed."""
        delay = now_ns - stamp_ns
        if self._offset is None:
            self._offset = 0 if 0 <= delay < CLOCK_SKEW_S * 1e9 else delay
        elif self._offset and delay < self._offset:
            self._offset = delay
        return delay - self._offset

    def admit(self, stamp_ns: int) -> bool:
        """Whether to process the frame stamped ``stamp_ns`` now (always, offline); counts the frames
        lost before it and a stale one."""
        if not self.enabled:
            return True
        self._count_unseen(stamp_ns)
        age = self.age_ns(stamp_ns, self._node.now_ns())
        if self.max_age_ns > 0 and age > self.max_age_ns:
            self.stale += 1
            self._report(age)
            return False
        self.max_age_seen_ns = max(self.max_age_seen_ns, age)
        self._report(age)
        return True

    def supersede(self, stamps_ns: Sequence[int]) -> None:
        """Count the frames stamped ``stamps_ns``, given up on because a newer one was ready (live
        only)."""
        if self.enabled and stamps_ns:
            self.superseded += len(stamps_ns)
            last = max(stamps_ns)
            if self._last_stamp is None or last > self._last_stamp:
                self._last_stamp = last
            self._report(None)

    def _count_unseen(self, stamp_ns: int) -> None:
        last = self._last_stamp
        if last is not None and stamp_ns > last:
            step = stamp_ns - last
            self._steps.append(step)
            period = self.period_ns()
            self.unseen += max(int(round(step / period)) - 1, 0)
        if last is None or stamp_ns > last:
            self._last_stamp = stamp_ns

    def period_ns(self) -> int:
        """The camera's frame period estimated from the recent stamp steps, ns: the smallest step of
        at least ``PERIOD_FLOOR`` x their median (a burst of early frames does not count, and with
        every other frame lost the single steps still give it); 0 before two frames."""
        if not self._steps:
            return 0
        steps = sorted(self._steps)
        floor = PERIOD_FLOOR * steps[len(steps) // 2]
        return next(s for s in steps if s >= floor)

    def _report(self, age_ns: int | None) -> None:
        diag = self._node.diag
        diag.set("dropped_frames", float(self.dropped))
        diag.set("dropped_stale", float(self.stale))
        diag.set("dropped_unseen", float(self.unseen))
        diag.set("dropped_superseded", float(self.superseded))
        diag.set("max_age_ms", self.max_age_seen_ns / 1e6)
        if age_ns is not None:
            diag.set("age_ms_last", age_ns / 1e6)
        diag.tick()
