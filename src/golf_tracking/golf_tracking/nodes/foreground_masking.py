"""foreground_masking node: camera image + background plate -> foreground mask.

Subscribes ``/camera/image_raw`` (bgr8, rgb8 or mono8) and the latched ``/camera/background`` (or
loads the plate from the ``background_file`` parameter); publishes ``/golf/foreground_mask`` (mono8,
255 = golfer and club, header = the source image's stamp and frame) -- exactly one mask per image,
as the pipeline's pacing requires. The algorithm is
:class:`golf_tracking.core.segmentation.foreground.ForegroundModel`.

Bad input never stalls the stream: an image with an unsupported encoding, a broken buffer or a size
that differs from the plate is reported (error log + diagnostics) and answered with an all-zero mask.
While no plate has arrived (and ``learn`` is ``none``) images are held, up to ``max_wait_frames``, and
processed when it comes; beyond that the oldest get an all-zero mask and a warning. Latency: 0 frames
once the plate is known.

Parameters: ``offline`` (reliable image QoS), ``background_file``, ``learn`` (none | median | mog2),
``threshold_sigmas``, ``min_threshold``, ``gain_compensation``, ``open_radius``, ``close_radius``,
``min_blob_area``, ``min_blob_fraction``, ``max_wait_frames``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import stamp_to_ns
from golf_msgs_py.image import array_to_image, bgr_from_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.segmentation.foreground import ForegroundConfig, ForegroundModel
from golf_tracking.nodes.base import GolfNode, declare_param, run_node


def _pixels(msg: Any) -> np.ndarray:
    """(H, W, 3) uint8 BGR pixels of a bgr8 / rgb8 / mono8 image; ValueError naming what is wrong."""
    return bgr_from_image(msg)


class ForegroundMaskingNode(GolfNode):
    """Thin ROS wrapper around :class:`ForegroundModel` (see the module docstring)."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("foreground_masking", context=context, parameter_overrides=parameter_overrides)
        d = declare_param
        self.offline: bool = d(self, "offline", False, "Reliable QoS on the image topic (lossless offline "
                               "runs)", read_only=True)
        bg_file: str = d(self, "background_file", "", "Background plate image file (any format OpenCV "
                         "reads); empty = use the latched /camera/background topic", read_only=True)
        self.config = self.declare_config(ForegroundConfig)
        self.max_wait: int = d(self, "max_wait_frames", 30, "Images held while waiting for the "
                               "background plate", int_range=(0, 10000, 1), read_only=True)
        self.model = ForegroundModel(self.config)
        if bg_file:
            plate = cv2.imread(bg_file, cv2.IMREAD_COLOR)
            if plate is None:
                raise ValueError(f"parameter 'background_file': cannot read an image from {bg_file!r}")
            self.model.set_background(plate)
        self._held: deque[Any] = deque()
        self._warned_wait = False
        self.frames = 0
        self.errors = 0
        self.fg_fraction = 0.0
        image_t, bg_t, mask_t = contract.IMAGE, contract.BACKGROUND, contract.FOREGROUND_MASK
        self._pub = self.create_publisher(msg_class(mask_t.msgtype), mask_t.name, qos_for(mask_t))
        self.create_subscription(msg_class(image_t.msgtype), image_t.name, self._on_image,
                                 qos_for(image_t, offline=self.offline))
        if not bg_file:
            self.create_subscription(msg_class(bg_t.msgtype), bg_t.name, self._on_background,
                                     qos_for(bg_t))

    # -- callbacks ----------------------------------------------------------------------------------
    def _on_background(self, msg: Any) -> None:
        try:
            plate = _pixels(msg)
        except ValueError as exc:
            self.get_logger().error(f"background plate rejected: {exc}")
            self.diag.status(2, f"bad background plate: {exc}")
            return
        self.model.set_background(plate)
        self.get_logger().info(f"background plate received ({plate.shape[1]}x{plate.shape[0]})")
        self.diag.status(0, "ok")
        while self._held:
            self._process(self._held.popleft())

    def _on_image(self, msg: Any) -> None:
        if not self.model.has_background:
            if not self._warned_wait:
                self.get_logger().warning(
                    f"no background plate yet on {contract.BACKGROUND.name} (and learn=none): holding "
                    f"images (up to {self.max_wait})")
                self._warned_wait = True
            self.diag.status(1, "waiting for the background plate")
            self._held.append(msg)
            while len(self._held) > self.max_wait:
                old = self._held.popleft()
                self.get_logger().warning("background plate still missing: empty mask published")
                self._publish_empty(old)
            return
        self._process(msg)

    # -- work ---------------------------------------------------------------------------------------
    def _process(self, msg: Any) -> None:
        t0 = time.perf_counter()
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            frame = _pixels(msg)
            mask = self.model.apply(frame)
        except (ValueError, RuntimeError) as exc:
            self.errors += 1
            self.get_logger().error(f"image {stamp} skipped: {exc}")
            self.diag.invalid(stamp, f"image skipped: {exc}")
            self._publish_empty(msg)
            return
        self._pub.publish(array_to_image(mask, "mono8", stamp, msg.header.frame_id or contract.CAMERA_FRAME))
        self.frames += 1
        self.fg_fraction = float(np.count_nonzero(mask)) / mask.size
        self.diag.set("foreground_fraction", self.fg_fraction)
        self.diag.set("noise_sigma", self.model.last_sigma)
        self.diag.set("errors", self.errors)
        self.diag.record(time.perf_counter() - t0, stamp)

    def _publish_empty(self, msg: Any) -> None:
        h, w = max(int(msg.height), 0), max(int(msg.width), 0)
        stamp = stamp_to_ns(msg.header.stamp)
        empty = np.zeros((h, w), dtype=np.uint8)
        self._pub.publish(array_to_image(empty, "mono8", stamp, msg.header.frame_id or contract.CAMERA_FRAME))
        self.diag.record(0.0, stamp)

    def flush(self) -> None:
        """Nothing computed is dropped: held images get (empty) masks before the node goes."""
        while self._held:
            self._publish_empty(self._held.popleft())


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ForegroundMaskingNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
