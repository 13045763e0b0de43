"""foreground_masking node over DDS (in-process, private context, domain 41): one mono8 mask per
image with the source stamp, images held until the plate arrives, bad input answered with an empty
mask, parameter validation."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import NodeHarness, private_context, run_node
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image

from golf_msgs_py import contract
from golf_msgs_py.convert import diagnostics_msg, stamp_to_ns
from golf_msgs_py.image import array_to_image, image_to_array
from golf_msgs_py.qos import qos_for
from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import mask_iou
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer
from golf_tracking.nodes.foreground_masking import ForegroundMaskingNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
MOCAP = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def scene() -> tuple[np.ndarray, list]:
    syn = Synthesizer(MOCAP, SynthConfig(view="face-on", width=320, height=240, seed=2))
    frames = []
    for fr in syn.frames():
        if fr.index >= 8:
            break
        frames.append(fr)
    return syn.background, frames


class _Harness(NodeHarness[ForegroundMaskingNode]):
    def __init__(self, ctx: Context, node: ForegroundMaskingNode) -> None:
        super().__init__(ctx, node, "fg_test_io")
        self.pub_img = self.io.create_publisher(
            Image, contract.IMAGE.name, qos_for(contract.IMAGE, offline=True)
        )
        self.pub_bg = self.io.create_publisher(Image, contract.BACKGROUND.name, qos_for(contract.BACKGROUND))
        self.pub_diag = self.io.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name,
                                                 qos_for(contract.DIAGNOSTICS))
        self.got: dict[int, np.ndarray] = {}
        self.order: list[int] = []
        self.io.create_subscription(
            Image, contract.FOREGROUND_MASK.name, self._on_mask, qos_for(contract.FOREGROUND_MASK)
        )
        self.start(lambda: self.pub_img.get_subscription_count() >= 1
                   and self.io.count_publishers(contract.FOREGROUND_MASK.name) >= 1)

    def _on_mask(self, msg: Image) -> None:
        assert msg.encoding == "mono8"
        s = stamp_to_ns(msg.header.stamp)
        self.order.append(s)
        self.got[s] = image_to_array(msg)

    def spin(self, n: int, timeout: float = 20.0) -> None:
        self.spin_for_count(lambda: len(self.got), n, timeout, 0.05, "masks")


def test_masks_per_image_after_a_late_plate(scene: tuple[np.ndarray, list]) -> None:
    plate, frames = scene

    def body(h: _Harness) -> None:
        for fr in frames[:3]:  # before the plate: held, not dropped
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin_for(0.5)
        assert h.got == {}
        h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
        for fr in frames[3:]:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin(len(frames))
        assert h.order == [fr.stamp_ns for fr in frames]  # source stamps, in order, once each
        ious = [mask_iou(h.got[fr.stamp_ns], fr.mask) for fr in frames]
        assert np.median(ious) >= 0.85
        assert h.node.mode == "plate"

    run_node(41, ForegroundMaskingNode, _Harness, {"mode": "plate"}, body)


def test_auto_takes_a_plate_that_comes_within_the_wait(scene: tuple[np.ndarray, list]) -> None:
    plate, frames = scene

    def body(h: _Harness) -> None:
        for fr in frames[:2]:  # auto_wait_frames = 2: still waiting for a plate
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin_for(0.5)
        assert h.got == {} and h.node.mode is None
        h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
        h.spin_until_true(lambda: h.node.mode is not None)
        for fr in frames[2:]:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin(len(frames))
        assert h.node.mode == "plate"
        assert h.order == [fr.stamp_ns for fr in frames]

    run_node(41, ForegroundMaskingNode, _Harness, {"auto_wait_frames": 2}, body)


def test_auto_without_a_plate_segments_the_person(scene: tuple[np.ndarray, list]) -> None:
    _, frames = scene

    def body(h: _Harness) -> None:
        for fr in frames:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin(len(frames))
        assert h.node.mode == "learned"
        assert h.order == [fr.stamp_ns for fr in frames]  # the held ones too, in order
        ious = [mask_iou(h.got[fr.stamp_ns], fr.mask) for fr in frames]
        assert np.median(ious) >= 0.8
        snap = h.node.diag.snapshot()
        assert snap["mask_source"] == "learned" and snap["person_found"] == 1.0
        assert float(snap["person_confidence"]) > 0.6

    run_node(41, ForegroundMaskingNode, _Harness, {}, body)


def test_a_clip_shorter_than_the_wait_ends_with_its_masks(scene: tuple[np.ndarray, list]) -> None:
    _, frames = scene

    def body(h: _Harness) -> None:
        for fr in frames[:2]:  # fewer images than auto_wait_frames: still waiting for a plate
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin_for(0.5)
        assert h.got == {}
        h.pub_diag.publish(diagnostics_msg(frames[1].stamp_ns, contract.END_OF_STREAM, 0, "end of stream",
                                           {"images": 2, "last_image_stamp_ns": str(frames[1].stamp_ns)}))
        h.spin(2)
        assert h.node.mode == "learned" and h.order == [fr.stamp_ns for fr in frames[:2]]

    run_node(41, ForegroundMaskingNode, _Harness, {"offline": True}, body)


def test_fused_keeps_the_plate_mask_near_the_person(scene: tuple[np.ndarray, list]) -> None:
    plate, frames = scene

    def body(h: _Harness) -> None:
        h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
        h.spin_for(0.3)
        for fr in frames:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin(len(frames))
        assert h.node.mode == "fused"
        ious = [mask_iou(h.got[fr.stamp_ns], fr.mask) for fr in frames]
        assert np.median(ious) >= 0.85

    run_node(41, ForegroundMaskingNode, _Harness, {"mode": "fused"}, body)


def test_bad_images_get_empty_masks(scene: tuple[np.ndarray, list]) -> None:
    plate, frames = scene

    def body(h: _Harness) -> None:
        node = h.node
        h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
        h.spin_for(0.3)
        good = frames[0]
        h.pub_img.publish(array_to_image(np.zeros((240, 320), np.uint16), "16UC1", 11, contract.CAMERA_FRAME))
        h.pub_img.publish(
            array_to_image(np.zeros((100, 120, 3), np.uint8), "bgr8", 12, contract.CAMERA_FRAME)
        )
        h.pub_img.publish(array_to_image(good.image, "bgr8", good.stamp_ns, contract.CAMERA_FRAME))
        h.spin(3)
        assert h.order == [11, 12, good.stamp_ns]
        assert not h.got[11].any() and h.got[11].shape == (240, 320)
        assert not h.got[12].any() and h.got[12].shape == (100, 120)
        assert h.got[good.stamp_ns].any()
        assert node.errors == 2

    run_node(41, ForegroundMaskingNode, _Harness, {}, body)


def test_learned_background_needs_no_plate(scene: tuple[np.ndarray, list]) -> None:
    _, frames = scene

    def body(h: _Harness) -> None:
        for fr in frames[:4]:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin(4)
        assert h.order == [fr.stamp_ns for fr in frames[:4]]

    run_node(41, ForegroundMaskingNode, _Harness, {"learn": "median"}, body)


def test_parameter_validation(tmp_path: Path) -> None:
    with private_context(41) as ctx:
        with pytest.raises(ValueError, match="background_file"):
            ForegroundMaskingNode(
                context=ctx,
                parameter_overrides=[Parameter("background_file", value=str(tmp_path / "missing.png"))],
            )
        with pytest.raises(ValueError, match="learn"):
            ForegroundMaskingNode(context=ctx, parameter_overrides=[Parameter("learn", value="magic")])
        with pytest.raises(ValueError, match="mode"):
            ForegroundMaskingNode(context=ctx, parameter_overrides=[Parameter("mode", value="magic")])
        with pytest.raises(ValueError, match="threshold_sigmas"):
            ForegroundMaskingNode(
                context=ctx, parameter_overrides=[Parameter("threshold_sigmas", value=-1.0)]
            )
