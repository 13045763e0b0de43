"""joint_tracker node over DDS (in-process, private context): initialisation paths, one message per
image with the source stamp, NaN before initialisation, parameter validation."""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from node_harness import NodeHarness, private_context, run_node
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import keypoints_to_msg, msg_to_keypoints
from golf_msgs_py.image import array_to_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth import synthesis as synth
from golf_tracking.nodes.joint_tracker import JointTrackerNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

H, W = 240, 320
NAMES = contract.JOINTS_2D
START = np.array([[160.0, 60.0], [140.0, 150.0], [180.0, 150.0], [135.0, 200.0], [185.0, 200.0]])
STAMP0 = 1_700_000_000_000_000_000
DT = 33_333_333


def _texture() -> np.ndarray:
    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.random((H, W)).astype(np.float32), (0, 0), 2.0)
    return (128 + 40 * (tex - tex.mean()) / tex.std()).clip(0, 255).astype(np.uint8)


def _frame(k: int) -> np.ndarray:
    m = np.array([[1, 0, 0.5 * k], [0, 1, 0.25 * k]], dtype=np.float32)
    g = cv2.warpAffine(_texture(), m, (W, H), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)


class _Harness(NodeHarness[JointTrackerNode]):
    """Publisher of images (+ masks / init messages) and collector of /golf/joints_2d."""

    def __init__(self, ctx: Context, node: JointTrackerNode) -> None:
        super().__init__(ctx, node, "joint_tracker_test_io")
        self.pub_img = self.io.create_publisher(Image, contract.IMAGE.name,
                                                qos_for(contract.IMAGE, offline=True))
        self.pub_mask = self.io.create_publisher(Image, contract.FOREGROUND_MASK.name,
                                                 qos_for(contract.FOREGROUND_MASK))
        self.pub_init = self.io.create_publisher(JointState, contract.JOINTS_2D_INIT.name,
                                                 qos_for(contract.JOINTS_2D_INIT))
        self.got: list[Keypoints] = []
        self.io.create_subscription(JointState, contract.JOINTS_2D_TOPIC.name,
                                    lambda m: self.got.append(msg_to_keypoints(m)),
                                    qos_for(contract.JOINTS_2D_TOPIC))
        self.start(lambda: self.pub_img.get_subscription_count() >= 1
                   and self.io.count_publishers(contract.JOINTS_2D_TOPIC.name) >= 1)

    def spin_until(self, n: int, timeout: float = 20.0) -> None:
        self.spin_for_count(lambda: len(self.got), n, timeout, 0.05, "messages")

    def image(self, k: int, img: np.ndarray) -> None:
        self.pub_img.publish(array_to_image(img, "bgr8", STAMP0 + k * DT, contract.CAMERA_FRAME))

    def image_and_mask(self, k: int, img: np.ndarray, mask: np.ndarray) -> None:
        """Publish image ``k`` (bgr8) and its (H, W) bool mask, then wait for the k + 1-th answer."""
        self.image(k, img)
        mono = (mask * 255).astype(np.uint8)
        self.pub_mask.publish(array_to_image(mono, "mono8", STAMP0 + k * DT, contract.CAMERA_FRAME))
        self.spin_until(k + 1)


def _run(domain: int, params: dict[str, Any], body: Any) -> None:
    run_node(domain, JointTrackerNode, _Harness, params, body)


def test_parameter_init_tracks_and_publishes_once_per_image() -> None:
    def body(h: _Harness) -> None:
        n = 8
        for k in range(n):
            h.image(k, _frame(k))
            h.spin_until(k + 1)
        assert [m.stamp_ns for m in h.got] == [STAMP0 + k * DT for k in range(n)]
        assert all(m.names == NAMES and m.frame_id == contract.CAMERA_FRAME for m in h.got)
        np.testing.assert_allclose(h.got[0].uv, START)
        np.testing.assert_allclose(h.got[-1].uv, START + [0.5 * (n - 1), 0.25 * (n - 1)], atol=0.3)
        assert np.all(h.got[-1].confidence > 0.3)

    _run(51, {"initial_uv": START.ravel().tolist(), "auto_init": False}, body)


def test_init_topic_and_nan_before_init() -> None:
    def body(h: _Harness) -> None:
        h.image(0, _frame(0))
        h.spin_until(1)
        assert np.isnan(h.got[0].uv).all() and (h.got[0].confidence == 0).all()
        uv = START.copy()
        uv[2] = np.nan  # right knee not clicked
        h.pub_init.publish(keypoints_to_msg(Keypoints(STAMP0, contract.CAMERA_FRAME, NAMES, uv,
                                                      np.ones(5))))
        for _ in range(10):
            h.ex.spin_once(timeout_sec=0.02)
        for k in (1, 2, 3):
            h.image(k, _frame(k))
            h.spin_until(k + 1)
        last = h.got[-1]
        assert np.isnan(last.uv[2]).all() and last.confidence[2] == 0.0
        ok = [0, 1, 3, 4]
        np.testing.assert_allclose(last.uv[ok], START[ok] + [1.0, 0.5], atol=0.3)

    _run(52, {"auto_init": False}, body)


def test_auto_init_from_mask_at_address() -> None:
    mocap = data_path("cmu_golf", "64_08.bvh")
    from golf_tracking.core.mocap.skeleton import JOINT_INDEX

    syn = synth.Synthesizer(mocap, synth.SynthConfig(width=W, height=H, seed=4))
    frames = list(itertools.islice(syn.frames(), 12))  # the clip starts 0.3 s before address
    idx = [JOINT_INDEX[n] for n in NAMES]

    def body(h: _Harness) -> None:
        for k, f in enumerate(frames):
            h.image_and_mask(k, f.image, f.mask)
        assert [m.stamp_ns for m in h.got] == [STAMP0 + k * DT for k in range(len(frames))]
        for m, f in zip(h.got, frames):
            err = np.linalg.norm(m.uv - f.joints_px[idx], axis=1)
            assert err.max() < 4.0, err  # half-size images: 4 px here is 8 px at 640x480
        assert h.got[0].confidence.min() > 0.6  # IoU of the address fit

    _run(53, {}, body)


@pytest.mark.parametrize("report", [True, False])
def test_report_hidden_down_the_line(report: bool) -> None:
    """Down the line the far knee is behind the near one at address: with report_hidden it is
    published with its tracked position and confidence 0 (the default leaves it)."""
    mocap = data_path("cmu_golf", "64_08.bvh")
    syn = synth.Synthesizer(mocap, synth.SynthConfig(width=W, height=H, view="down-the-line", seed=4))
    frames = list(itertools.islice(syn.frames(), 6))
    far = [NAMES.index("left_knee")]
    ankle = NAMES.index("left_ankle")  # 9.0 px from the near ankle, the rule's radius: either way

    def body(h: _Harness) -> None:
        for k, f in enumerate(frames):
            h.image_and_mask(k, f.image, f.mask)
        for m in h.got:
            assert np.isfinite(m.uv).all()
            near = [j for j in range(len(NAMES)) if j not in far and j != ankle]
            assert m.confidence[near].min() > 0.2
            if report:
                assert (m.confidence[far] == 0.0).all(), m.confidence
            else:
                assert m.confidence[far].min() > 0.2, m.confidence

    _run(24 if report else 25, {"report_hidden": report}, body)


def test_bad_parameters_are_named(tmp_path: Path) -> None:
    with private_context(54) as ctx:
        with pytest.raises(ValueError, match="initial_uv"):
            JointTrackerNode(context=ctx, parameter_overrides=[Parameter("initial_uv", value=[1.0, 2.0])])
        bad = tmp_path / "init.yaml"
        bad.write_text("joints: {nose: [1, 2]}\n")
        with pytest.raises(ValueError, match="unknown joint names"):
            JointTrackerNode(context=ctx, parameter_overrides=[Parameter("init_file", value=str(bad))])
        with pytest.raises(ValueError, match="not found"):
            JointTrackerNode(context=ctx, parameter_overrides=[
                Parameter("init_file", value="/nonexistent.yaml")])
        with pytest.raises(ValueError, match="patch_radius_px"):
            JointTrackerNode(context=ctx, parameter_overrides=[Parameter("patch_radius_px", value=1)])


def test_unusable_masks_give_one_empty_message_per_image() -> None:
    def body(h: _Harness) -> None:
        empty = np.zeros((H, W), np.uint8)
        for k in range(4):
            h.image(k, _frame(k))
            h.pub_mask.publish(array_to_image(empty, "mono8", STAMP0 + k * DT, contract.CAMERA_FRAME))
            h.spin_until(k + 1)
        assert [m.stamp_ns for m in h.got] == [STAMP0 + k * DT for k in range(4)]
        assert all(np.isnan(m.uv).all() and (m.confidence == 0).all() for m in h.got)

    _run(56, {}, body)


def _texture_of(h: int, w: int) -> np.ndarray:
    rng = np.random.default_rng(1)
    tex = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 2.0)
    g = (128 + 40 * (tex - tex.mean()) / tex.std()).clip(0, 255).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)


def test_a_360_line_video_initialises_and_tracks() -> None:
    # 360 lines scale the patch so that its region (42 px) is smaller than the next fast FFT size of
    # the band grid (48): the grid must stay within the region instead of rejecting the start.
    img = _texture_of(360, 640)
    start = np.array([[320.0, 60.0], [300.0, 200.0], [340.0, 200.0], [300.0, 300.0], [340.0, 300.0]])

    def body(h: _Harness) -> None:
        for k in range(4):
            h.image(k, img)
            h.spin_until(k + 1)
        assert h.node.tracking
        assert all(np.isfinite(m.uv).all() for m in h.got)
        np.testing.assert_allclose(h.got[-1].uv, start, atol=0.5)

    _run(51, {"initial_uv": start.ravel().tolist(), "auto_init": False}, body)


def test_a_rejected_initialisation_gives_invalid_messages_not_a_crash() -> None:
    outside = START.copy()
    outside[0] = [W + 50.0, 10.0]  # the head off the image: the start is rejected

    def body(h: _Harness) -> None:
        for k in range(4):
            h.image(k, _frame(k))
            h.spin_until(k + 1)
        assert not h.node.tracking
        assert [m.stamp_ns for m in h.got] == [STAMP0 + k * DT for k in range(4)]
        assert all(np.isnan(m.uv).all() and not m.confidence.any() for m in h.got)

    _run(51, {"initial_uv": outside.ravel().tolist(), "auto_init": False}, body)
