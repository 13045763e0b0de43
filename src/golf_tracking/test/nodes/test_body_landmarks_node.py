"""body_landmarks node over DDS (in-process, private context): one keypoints message per image with the
source stamp, joints near the rendered skeleton's, nothing invented when there is no person."""

from __future__ import annotations

import os

import numpy as np
import pytest
from node_harness import NodeHarness, run_node
from rclpy.context import Context
from sensor_msgs.msg import Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_keypoints
from golf_msgs_py.image import array_to_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, SynthFrame
from golf_tracking.nodes.body_landmarks import LANDMARK_KEYPOINTS, BodyLandmarksNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="module")
def frames() -> list[SynthFrame]:
    syn = Synthesizer(data_path("cmu_golf", "64_08.bvh"), SynthConfig(view="face-on", width=320, height=240,
                                                                      seed=2))
    out = []
    for fr in syn.frames():
        if fr.index >= 6:
            break
        out.append(fr)
    return out


class _Harness(NodeHarness[BodyLandmarksNode]):
    def __init__(self, ctx: Context, node: BodyLandmarksNode) -> None:
        super().__init__(ctx, node, "landmarks_test_io")
        self.pub_img = self.io.create_publisher(Image, contract.IMAGE.name,
                                                qos_for(contract.IMAGE, offline=True))
        self.pub_mask = self.io.create_publisher(Image, contract.FOREGROUND_MASK.name,
                                                 qos_for(contract.FOREGROUND_MASK))
        self.got: list[Keypoints] = []
        self.io.create_subscription(JointState, contract.BODY_LANDMARKS.name,
                                    lambda m: self.got.append(msg_to_keypoints(m)),
                                    qos_for(contract.BODY_LANDMARKS))
        self.start(lambda: self.pub_img.get_subscription_count() >= 1
                   and self.io.count_publishers(contract.BODY_LANDMARKS.name) >= 1)

    def frame(self, stamp: int, image: np.ndarray, mask: np.ndarray) -> None:
        self.pub_img.publish(array_to_image(image, "bgr8", stamp, contract.CAMERA_FRAME))
        self.pub_mask.publish(array_to_image((mask > 0).astype(np.uint8) * 255, "mono8", stamp,
                                             contract.CAMERA_FRAME))

    def spin_until(self, n: int) -> None:
        self.spin_for_count(lambda: len(self.got), n, 30.0, 0.05, "messages")


def test_one_message_per_image_near_the_skeleton(frames: list[SynthFrame]) -> None:
    def body(h: _Harness) -> None:
        for fr in frames:
            h.frame(fr.stamp_ns, fr.image, fr.mask)
        h.spin_until(len(frames))
        assert [m.stamp_ns for m in h.got] == [fr.stamp_ns for fr in frames]
        assert all(m.names == LANDMARK_KEYPOINTS for m in h.got)
        for m, fr in zip(h.got, frames):
            uv, conf = m.get("head")
            assert conf > 0.5
            assert np.linalg.norm(uv - fr.joints_px[JOINT_INDEX["head"]]) < 10.0
            seen = m.confidence > 0
            assert np.isfinite(m.uv[seen]).all() and np.isnan(m.uv[~seen]).all()
        assert h.node.diag.snapshot()["tracked_fraction"] == 1.0

    run_node(43, BodyLandmarksNode, _Harness, {"offline": True}, body)


def test_no_person_gives_empty_messages(frames: list[SynthFrame]) -> None:
    def body(h: _Harness) -> None:
        black = np.zeros_like(frames[0].image)
        for k in range(3):
            h.frame(1000 + k, black, np.zeros(black.shape[:2], np.uint8))
        h.spin_until(3)
        assert [m.stamp_ns for m in h.got] == [1000, 1001, 1002]
        assert all(np.isnan(m.uv).all() and not m.confidence.any() for m in h.got)

    run_node(43, BodyLandmarksNode, _Harness, {"offline": True}, body)
