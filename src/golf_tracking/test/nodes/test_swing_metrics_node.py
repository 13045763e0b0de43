"""swing_metrics node over DDS (in-process, private context, domain 44): one metrics message per
joints_3d message with its stamp, tempo from the phase events, a new swing after a finish, bad input
answered without stalling."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from node_harness import NodeHarness, run_node
from rclpy.context import Context
from sensor_msgs.msg import JointState, TimeReference

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_scalars, phase_to_msg, points3d_to_msg
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import NamedScalars, PhaseEvent, Points3D
from golf_tracking.core.metrics.swing import compute_metrics
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES
from golf_tracking.nodes.swing_metrics import SwingMetricsNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
DOMAIN = 44
FPS = 30.0


class _Harness(NodeHarness[SwingMetricsNode]):
    def __init__(self, ctx: Context, node: SwingMetricsNode) -> None:
        super().__init__(ctx, node, "metrics_test_io")
        self.pub_j = self.io.create_publisher(PoseArray, contract.JOINTS_3D.name, qos_for(contract.JOINTS_3D))
        self.pub_p = self.io.create_publisher(TimeReference, contract.SWING_PHASE.name,
                                              qos_for(contract.SWING_PHASE))
        self.got: list[NamedScalars] = []
        self.io.create_subscription(JointState, contract.METRICS.name,
                                    lambda m: self.got.append(msg_to_scalars(m)), qos_for(contract.METRICS))
        self.start(lambda: self.pub_j.get_subscription_count() > 0 and self.pub_p.get_subscription_count() > 0
                   and self.io.count_publishers(contract.METRICS.name) > 0)

    def joints(self, stamp: int, pts: np.ndarray) -> None:
        """Publish one frame and wait for its answer (lock step: topics are not ordered across)."""
        n = len(self.got)
        self.pub_j.publish(points3d_to_msg(Points3D(stamp, contract.CAMERA_FRAME, pts, None)))
        self.spin_for_count(lambda: len(self.got), n + 1, 10.0, 0.02, "metrics messages")

    def phase(self, name: str, stamp: int) -> None:
        self.pub_p.publish(phase_to_msg(PhaseEvent(stamp, name, stamp)))
        node: SwingMetricsNode = self.node
        self.spin_for_count(lambda: int(node.phases.get(name) == stamp), 1, 10.0, 0.02, f"{name} event")


def _swing(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, J, 3) joints with the hands on an arc (a moving grip)."""
    base = rng.normal(scale=0.3, size=(len(JOINT_NAMES), 3)) + np.array([0.0, 0.0, 4.0])
    out = np.repeat(base[None], n, axis=0)
    a = np.linspace(0.0, 3.0, n)
    for hand in ("left_hand", "right_hand"):
        out[:, JOINT_INDEX[hand]] += 0.7 * np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=1)
    return out


def test_one_message_per_frame_with_the_swing_metrics() -> None:
    rng = np.random.default_rng(3)
    n = 24
    stamps = [5 * 10**9 + round(i * 1e9 / FPS) for i in range(n)]
    joints = _swing(n, rng)
    events = {"address": stamps[2], "top": stamps[11], "impact": stamps[14], "finish": stamps[20]}

    def body(h: _Harness) -> None:
        for i, s in enumerate(stamps):
            for name, at in events.items():
                if at == stamps[max(i - 3, 0)] and i >= 3:  # events arrive a few frames late
                    h.phase(name, at)
            h.joints(s, joints[i])

    got: list[NamedScalars] = []

    def run(h: _Harness) -> None:
        body(h)
        got.extend(h.got)

    run_node(DOMAIN, SwingMetricsNode, _Harness, {}, run)
    assert [m.stamp_ns for m in got] == stamps
    assert all(m.frame_id == contract.METRICS.frame_id for m in got)
    last = got[-1].as_dict()
    expect = compute_metrics(np.array(stamps), joints, {k: v for k, v in events.items() if v <= stamps[-4]})
    assert last["tempo_ratio"] == pytest.approx(9 / 3)
    for k, v in expect.items():
        assert (math.isnan(v) and math.isnan(last[k])) or last[k] == pytest.approx(v), k
    assert math.isnan(got[3].as_dict()["tempo_ratio"])  # before the top was known


def test_new_swing_after_finish_and_bad_input() -> None:
    rng = np.random.default_rng(4)
    stamps = [10**9 + round(i * 1e9 / FPS) for i in range(12)]
    joints = _swing(12, rng)
    got: list[NamedScalars] = []

    def body(h: _Harness) -> None:
        for name, k in (("address", 0), ("top", 3), ("impact", 4), ("finish", 5)):
            h.phase(name, stamps[k])
        for i in range(8):
            h.joints(stamps[i], joints[i])
        h.joints(stamps[8], joints[8][:5])  # malformed: too few joints
        h.joints(stamps[7], joints[7])  # out of order
        h.phase("address", stamps[9])  # the next swing starts
        for i in range(9, 12):
            h.joints(stamps[i], joints[i])
        got.extend(h.got)

    run_node(DOMAIN, SwingMetricsNode, _Harness, {}, body)
    first = got[7].as_dict()
    assert first["tempo_ratio"] == pytest.approx(3.0)
    assert [m.stamp_ns for m in got[8:10]] == [stamps[8], stamps[7]]  # answered, not dropped
    assert got[9].as_dict()["tempo_ratio"] == pytest.approx(3.0)
    new = got[-1].as_dict()
    assert math.isnan(new["tempo_ratio"]) and math.isnan(new["swing_s"])
    expect = compute_metrics(np.array(stamps[9:]), joints[9:], {"address": stamps[9]})
    assert new["hand_speed_peak_mps"] == pytest.approx(expect["hand_speed_peak_mps"])


def test_parameter_is_validated() -> None:
    with pytest.raises(ValueError, match="max_frames"):
        run_node(DOMAIN, SwingMetricsNode, _Harness, {"max_frames": 1}, lambda h: None)
