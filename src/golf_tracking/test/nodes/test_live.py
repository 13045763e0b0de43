"""nodes/live.py: a live node drops frames older than max_age_s, counts the frames the transport lost
(stamp gaps against the estimated camera period) and those it gave up on; offline it drops nothing."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from node_harness import private_context
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_tracking.nodes.base import GolfNode
from golf_tracking.nodes.live import CLOCK_SKEW_S, LiveGate

pytestmark = pytest.mark.dds

PERIOD = 33_333_333  # 30 fps, ns
T0 = 1_800_000_000_000_000_000  # a camera clock that agrees with the node's, ns


class _ClockNode(GolfNode):
    """A node whose clock the test sets (ns)."""

    def __init__(self, ctx: Context, **overrides: Any) -> None:
        super().__init__("live_gate_test", context=ctx,
                         parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        self.clock_ns = 0

    def now_ns(self) -> int:
        return self.clock_ns


@pytest.fixture
def ctx() -> Iterator[Context]:
    with private_context(64) as c:
        yield c


def _feed(node: _ClockNode, gate: LiveGate, stamps: list[int], delay_ns: int) -> list[bool]:
    out = []
    for s in stamps:
        node.clock_ns = s + delay_ns
        out.append(gate.admit(s))
    return out


def test_offline_admits_everything_and_counts_nothing(ctx: Context) -> None:
    node = _ClockNode(ctx)
    gate = LiveGate(node, offline=True)
    stamps = [T0 + k * PERIOD for k in (0, 1, 5, 6)]
    assert _feed(node, gate, stamps, delay_ns=10 * 10**9) == [True] * 4  # 10 s late: still fine
    assert gate.dropped == 0 and not gate.enabled
    node.destroy_node()


def test_live_counts_lost_frames_and_drops_stale_ones(ctx: Context) -> None:
    node = _ClockNode(ctx)
    gate = LiveGate(node, offline=False)
    assert gate.max_age_ns == 500_000_000
    # frames 0..4, then 5..7 lost by the transport, then 8, 9
    stamps = [T0 + k * PERIOD for k in (0, 1, 2, 3, 4, 8, 9)]
    assert _feed(node, gate, stamps, delay_ns=20_000_000) == [True] * 7
    assert gate.unseen == 3 and gate.stale == 0
    assert gate.period_ns() == PERIOD
    assert gate.max_age_seen_ns == 20_000_000
    node.clock_ns = T0 + 10 * PERIOD + 600_000_000  # frame 10 taken 0.6 s after its exposure
    assert not gate.admit(T0 + 10 * PERIOD)
    assert gate.stale == 1 and gate.dropped == 4
    assert node.diag.values["dropped_frames"] == 4.0 and node.diag.values["dropped_unseen"] == 3.0
    assert node.diag.values["max_age_ms"] == pytest.approx(20.0)
    node.destroy_node()


def test_superseded_frames_are_not_counted_again_as_lost(ctx: Context) -> None:
    node = _ClockNode(ctx)
    gate = LiveGate(node, offline=False)
    _feed(node, gate, [T0, T0 + PERIOD], delay_ns=1_000_000)
    gate.supersede([T0 + 2 * PERIOD, T0 + 3 * PERIOD])  # a newer frame (4) was ready: 2, 3 given up
    _feed(node, gate, [T0 + 4 * PERIOD], delay_ns=1_000_000)
    assert (gate.superseded, gate.unseen, gate.dropped) == (2, 0, 2)
    gate.supersede([])
    assert gate.superseded == 2
    node.destroy_node()


def test_a_burst_does_not_shrink_the_period(ctx: Context) -> None:
    node = _ClockNode(ctx)
    gate = LiveGate(node, offline=False)
    # frame 2 published 30 ms late and frame 3 right after it (a late camera catching up)
    ms = 1_000_000
    stamps = [T0, T0 + PERIOD, T0 + 2 * PERIOD + 30 * ms, T0 + 2 * PERIOD + 31 * ms,
              *(T0 + k * PERIOD for k in range(4, 9))]
    _feed(node, gate, stamps, delay_ns=0)
    assert gate.period_ns() == PERIOD  # not the 1 ms step
    assert gate.unseen == 0
    node.destroy_node()


def test_camera_clock_of_another_epoch_is_offset(ctx: Context) -> None:
    node = _ClockNode(ctx)
    gate = LiveGate(node, offline=False)
    old = 1_700_000_000_000_000_000  # a bag's stamps, ~3 years before the node's clock
    skew = T0 - old
    assert skew > CLOCK_SKEW_S * 1e9
    assert _feed(node, gate, [old + k * PERIOD for k in range(5)], delay_ns=skew + 5_000_000) == [True] * 5
    assert gate.max_age_seen_ns == 0
    node.clock_ns = old + 5 * PERIOD + skew + 5_000_000 + 700_000_000  # 0.7 s later than its peers
    assert not gate.admit(old + 5 * PERIOD)
    node.destroy_node()


def test_max_age_zero_never_drops_and_bad_values_are_refused(ctx: Context) -> None:
    node = _ClockNode(ctx, max_age_s=0.0)
    gate = LiveGate(node, offline=False)
    assert _feed(node, gate, [T0, T0 + PERIOD], delay_ns=30 * 10**9) == [True, True]
    node.destroy_node()
    bad = _ClockNode(ctx, max_age_s=-1.0)
    with pytest.raises(ValueError, match="max_age_s"):
        LiveGate(bad, offline=False)
    bad.destroy_node()
