"""Nodes answer the frames they cannot process (in-process DDS, private contexts, domains 45-47): an
unfitted frame still gets its swing metrics, and a rejected camera_info is the named cause of every
unfitted frame; an out-of-order image is answered too."""

from __future__ import annotations

import os

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import NodeHarness, run_node
from rclpy.context import Context
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import joint_angles_to_msg, msg_to_joint_angles, msg_to_scalars
from golf_msgs_py.image import array_to_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import JointAngles, NamedScalars
from golf_tracking.nodes.motion_optimizer import MotionOptimizerNode
from golf_tracking.nodes.swing_metrics import SwingMetricsNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
T0 = 1_700_000_000_000_000_000


class _Io(NodeHarness):
    def __init__(self, ctx: Context, node: Node) -> None:
        super().__init__(ctx, node, "faults_test_io")
        self.got_metrics: list[NamedScalars] = []
        self.got_js: list[JointAngles] = []
        self.diag: list[str] = []
        self.pub_js = self.io.create_publisher(JointState, contract.JOINT_STATES.name,
                                               qos_for(contract.JOINT_STATES))
        self.pub_info = self.io.create_publisher(CameraInfo, contract.CAMERA_INFO.name,
                                                 qos_for(contract.CAMERA_INFO))
        self.pub_img = self.io.create_publisher(Image, contract.IMAGE.name,
                                                qos_for(contract.IMAGE, offline=True))
        self.io.create_subscription(JointState, contract.METRICS.name,
                                    lambda m: self.got_metrics.append(msg_to_scalars(m)),
                                    qos_for(contract.METRICS))
        self.io.create_subscription(JointState, contract.JOINT_STATES.name,
                                    lambda m: self.got_js.append(msg_to_joint_angles(m)),
                                    qos_for(contract.JOINT_STATES))
        self.io.create_subscription(DiagnosticArray, contract.DIAGNOSTICS.name,
                                    self._on_diagnostics,
                                    qos_for(contract.DIAGNOSTICS))
        name = node.get_name()
        self.start(lambda: self.io.count_subscribers(contract.JOINT_STATES.name) > 1
                   if name == "swing_metrics" else self.pub_img.get_subscription_count() > 0)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.diag.extend(st.message for st in msg.status)


def test_unfitted_frame_still_gets_its_metrics() -> None:
    def body(h: _Io) -> None:
        nan = JointAngles(T0, contract.GOLFER_FRAME, ("a", "b"), np.full(2, np.nan))
        h.pub_js.publish(joint_angles_to_msg(nan))  # no joints_3d will come for this frame
        h.spin_for_count(lambda: len(h.got_metrics), 1, 10.0, 0.02, "metrics messages")
        assert h.got_metrics[0].stamp_ns == T0
        assert all(np.isnan(v) for v in h.got_metrics[0].values)
        h.spin_for_count(lambda: sum("invalid" in m for m in h.diag), 1, 10.0, 0.02, "invalid reports")
        fitted = JointAngles(T0 + 1, contract.GOLFER_FRAME, ("a", "b"), np.zeros(2))
        h.pub_js.publish(joint_angles_to_msg(fitted))  # fitted: its joints_3d answers it, not this
        for _ in range(20):
            h.ex.spin_once(timeout_sec=0.01)
        assert len(h.got_metrics) == 1

    run_node(45, SwingMetricsNode, _Io, {}, body)


@pytest.mark.parametrize("fx", [0.0, float("nan")])
def test_rejected_camera_info_is_the_named_cause(fx: float) -> None:
    def body(h: _Io) -> None:
        info = CameraInfo(width=64, height=48)
        info.k = [fx, 0.0, 32.0, 0.0, fx, 24.0, 0.0, 0.0, 1.0]
        h.pub_info.publish(info)
        for _ in range(10):
            h.ex.spin_once(timeout_sec=0.02)
        for i in range(2):
            img = np.zeros((48, 64, 3), np.uint8)
            h.pub_img.publish(array_to_image(img, "bgr8", T0 + i, contract.CAMERA_FRAME))
        h.spin_for_count(lambda: len(h.got_js), 2, 10.0, 0.02, "joint_states")
        assert all(np.isnan(j.positions).all() for j in h.got_js)
        h.spin_for_count(lambda: sum("camera_info rejected" in m for m in h.diag), 2, 10.0, 0.02,
                         "reports naming the camera_info")
        assert not any("received yet" in m for m in h.diag)

    run_node(46, MotionOptimizerNode, _Io, {"wait_for": ["club"]}, body)


def test_out_of_order_image_is_answered() -> None:
    def body(h: _Io) -> None:
        for stamp in (T0 + 10, T0):  # the second is older than a frame already settled
            img = np.zeros((48, 64, 3), np.uint8)
            h.pub_img.publish(array_to_image(img, "bgr8", stamp, contract.CAMERA_FRAME))
            h.spin_for_count(lambda: len(h.got_js), 1 if stamp > T0 else 2, 10.0, 0.02, "joint_states")
        assert [j.stamp_ns for j in h.got_js] == [T0 + 10, T0]
        h.spin_for_count(lambda: sum("out of order" in m for m in h.diag), 1, 10.0, 0.02,
                         "reports of the out-of-order stamp")

    run_node(47, MotionOptimizerNode, _Io, {"wait_for": ["club"]}, body)
