"""joint_tracker on a synthetic bag over DDS: bag_player -> joint_tracker (auto-initialised from the
silhouette) -> collector; one message per image with the image stamps, and the error bounds against
/ground_truth/joints_2d. Plus unit tests of the joints2d evaluator's metrics."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from bagfixtures import face_on_bag
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_keypoints
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_tracking.evaluation.data import TruthData
from golf_tracking.evaluation.joints2d import joint_metrics
from golf_tracking.nodes.bag_player import BagPlayerNode
from golf_tracking.nodes.base import make_executor
from golf_tracking.nodes.joint_tracker import JointTrackerNode

NAMES = contract.JOINTS_2D


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return face_on_bag(tmp_path_factory.mktemp("jt"))


@pytest.mark.dds
def test_bag_replay_through_node_meets_error_bounds(bag: Path) -> None:
    truth = TruthData(bag)
    gt = truth.topic(contract.GT_JOINTS_2D.name)
    stamps = sorted(gt)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=55)
    got: dict[int, Keypoints] = {}
    order: list[int] = []
    try:
        tracker = JointTrackerNode(context=ctx, parameter_overrides=[
            Parameter("offline", value=True), Parameter("mask_topic", value=contract.GT_MASK.name)])
        sink = Node("joints_sink", context=ctx)

        def on_msg(m: JointState) -> None:
            kp = msg_to_keypoints(m)
            got[kp.stamp_ns] = kp
            order.append(kp.stamp_ns)

        sink.create_subscription(JointState, contract.JOINTS_2D_TOPIC.name, on_msg,
                                 qos_for(contract.JOINTS_2D_TOPIC))
        player = BagPlayerNode(context=ctx, parameter_overrides=[
            Parameter("bag", value=str(bag)), Parameter("rate", value=0.0), Parameter("offline", value=True),
            Parameter("pace_topics", value=[contract.JOINTS_2D_TOPIC.name]), Parameter("max_lead", value=3),
            Parameter("wait_subscribers", value=1),
            Parameter("topics", value=[contract.IMAGE.name, contract.BACKGROUND.name,
                                       contract.CAMERA_INFO.name, contract.GT_MASK.name])])
        ex = make_executor(ctx)
        for n in (tracker, sink, player):
            ex.add_node(n)
        deadline = time.monotonic() + 120
        while (not player.done.done() or len(got) < len(stamps)) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        for n in (player, sink, tracker):
            n.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert order == stamps  # exactly one message per image, in order, with the image stamps
    m = joint_metrics(got, gt)
    intrinsics = truth.intrinsics()
    assert intrinsics is not None, "the bag has no camera_info"
    scale = 480.0 / intrinsics.height  # bounds are stated at 640x480
    assert m["joint_losses"] == 0 and m["joint_coverage"] == 1.0
    assert m["joint_err_px_median"] * scale <= 4.0, m
    assert m["joint_err_px_p90"] * scale <= 10.0, m


def _kp(stamp: int, uv: np.ndarray, names: tuple[str, ...] = NAMES) -> Keypoints:
    return Keypoints(stamp, "camera_optical", names, np.asarray(uv, float), np.ones(len(names)))


def test_joint_metrics_known_errors() -> None:
    truth = {s: _kp(s, np.zeros((5, 2))) for s in range(10)}
    est = {}
    for s in range(10):
        uv = np.zeros((5, 2))
        uv[:, 0] = s  # error = s px for every joint
        if s in (4, 5):
            uv[1] = np.nan  # left knee lost twice in a row
        est[s] = _kp(s, uv)
    del est[8]  # no message at all for frame 8
    m = joint_metrics(est, truth)
    errs = [s for s in range(10) if s != 8]
    knee = [s for s in errs if s not in (4, 5)]
    assert m["joint_err_px_median_head"] == pytest.approx(np.median(errs))
    assert m["joint_err_px_p90_left_knee"] == pytest.approx(np.percentile(knee, 90))
    assert m["joint_err_px_median"] == pytest.approx(np.median(errs * 4 + knee))
    assert m["joint_losses"] == 2 + 5  # two knee frames + frame 8 for all five joints
    assert m["joint_lost_events"] == 1 + 5
    assert m["joint_coverage"] == pytest.approx((50 - 7) / 50)


def test_joint_metrics_skips_invisible_truth_and_late_start() -> None:
    truth = {}
    for s in range(4):
        conf = np.ones(5)
        conf[0] = 0.0 if s == 3 else 1.0  # head behind the camera in frame 3
        truth[s] = Keypoints(s, "c", NAMES, np.zeros((5, 2)), conf)
    est = {s: _kp(s, np.full((5, 2), np.nan) if s == 0 else np.ones((5, 2))) for s in range(4)}
    m = joint_metrics(est, truth)
    assert m["joint_losses"] == 0  # frame 0 is before the tracker started
    assert m["joint_err_px_median"] == pytest.approx(np.sqrt(2))
    assert joint_metrics({}, {}) == {}
