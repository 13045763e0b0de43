"""foreground_masking node: camera image (+ background plate) -> foreground mask.

Subscribes ``/camera/image_raw`` (bgr8, rgb8 or mono8) and the latched ``/camera/background`` (or
loads the plate from the ``background_file`` parameter); publishes ``/golf/foreground_mask`` (mono8,
255 = golfer and club, header = the source image's stamp and frame) -- exactly one mask per image,
as the pipeline's pacing requires.

Which mask, once per run (``mode``, :mod:`golf_tracking.core.segmentation.choice`): ``plate``
(:class:`golf_tracking.core.segmentation.foreground.ForegroundModel`, against the plate or a background
learned from the frames), ``learned`` (:class:`golf_tracking.core.segmentation.learned.PersonSegmenter`,
no plate needed: real video), ``fused`` (both, :func:`golf_tracking.core.segmentation.learned.fuse`) or
``auto`` (the default: the plate when it is known before the first image or arrives while at most
``auto_wait_frames`` images are held, else learned). One info log line says which is used and why; the
diagnostics carry ``mask_source`` and, for the learned masks, the segmenter's ``person_confidence``
(mean person probability inside the mask) and ``person_found``.

Bad input never stalls the stream: an image with an unsupported encoding, a broken buffer or a size
that differs from the plate is reported (error log + diagnostics) and answered with an all-zero mask.
In ``plate`` mode, while no plate has arrived (and ``learn`` is ``none``) images are held, up to
``max_wait_frames``, and processed when it comes; beyond that the oldest get an all-zero mask and a
warning. ``fused`` waits the same way and then falls back to ``learned``. Latency: 0 frames once the
mode is chosen.

Parameters: ``offline`` (reliable image QoS), ``background_file``, ``mode``, ``auto_wait_frames``,
``learn`` (none | median | mog2), ``threshold_sigmas``, ``min_threshold``, ``gain_compensation``,
``open_radius``, ``close_radius``, ``min_blob_area``, ``min_blob_fraction``, ``max_wait_frames``. The
segmenter runs with its defaults (:class:`golf_tracking.core.segmentation.learned.SegmenterConfig`).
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
from golf_msgs_py.convert import end_of_stream_values, stamp_to_ns
from golf_msgs_py.image import array_to_image, bgr_from_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.segmentation.choice import MASK_MODES, choose_mode
from golf_tracking.core.segmentation.foreground import ForegroundConfig, ForegroundModel
from golf_tracking.core.segmentation.learned import PersonSegmenter, SegmenterConfig, fuse
from golf_tracking.nodes.base import GolfNode, declare_param, run_node
from golf_tracking.nodes.live import LiveGate


def _pixels(msg: Any) -> np.ndarray:
    """(H, W, 3) uint8 BGR pixels of a bgr8 / rgb8 / mono8 image; ValueError naming what is wrong."""
    return bgr_from_image(msg)


class ForegroundMaskingNode(GolfNode):
    """Thin ROS wrapper around the plate and learned segmentations (see the module docstring)."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("foreground_masking", context=context, parameter_overrides=parameter_overrides)
        d = declare_param
        self.offline: bool = d(self, "offline", False, "Reliable QoS on the image topic (lossless offline "
                               "runs)", read_only=True)
        self.live = LiveGate(self, offline=self.offline)
        bg_file: str = d(self, "background_file", "", "Background plate image file (any format OpenCV "
                         "reads); empty = use the latched /camera/background topic", read_only=True)
        self.requested: str = d(self, "mode", "auto", "Mask source: auto (plate if one comes, else "
                                "learned) | plate | learned (person segmentation, no plate) | fused",
                                choices=MASK_MODES, read_only=True)
        self.auto_wait: int = d(self, "auto_wait_frames", 3, "mode auto: images held for a plate before "
                                "the learned mask is chosen (keep below the player's max_lead)",
                                int_range=(0, 1000, 1), read_only=True)
        self.config = self.declare_config(ForegroundConfig)
        self.max_wait: int = d(self, "max_wait_frames", 30, "Images held while waiting for the "
                               "background plate", int_range=(0, 10000, 1), read_only=True)
        self.model = ForegroundModel(self.config)
        self._segmenter: PersonSegmenter | None = None  # loaded only when a learned mask is used
        self._plate = False
        if bg_file:
            plate = cv2.imread(bg_file, cv2.IMREAD_COLOR)
            if plate is None:
                raise ValueError(f"parameter 'background_file': cannot read an image from {bg_file!r}")
            self.model.set_background(plate)
            self._plate = True
        self.mode: str | None = None  # the mode in use, once chosen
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
        self._images = 0
        self._eos_images: int | None = None
        if self.offline:  # bag_player's end-of-stream marker settles what is still held
            diag_t = contract.DIAGNOSTICS
            self.create_subscription(msg_class(diag_t.msgtype), diag_t.name, self._on_diagnostics,
                                     qos_for(diag_t))

    # -- callbacks ----------------------------------------------------------------------------------
    def _on_background(self, msg: Any) -> None:
        try:
            plate = _pixels(msg)
        except ValueError as exc:
            self.get_logger().error(f"background plate rejected: {exc}")
            self.diag.status(2, f"bad background plate: {exc}")
            return
        self.model.set_background(plate)
        self._plate = True
        self.get_logger().info(f"background plate received ({plate.shape[1]}x{plate.shape[0]})")
        self.diag.status(0, "ok")
        if self.mode is None and self._held:
            self._use("plate", f"plate arrived after {len(self._held)} image(s)")
        self._drain()

    def _on_diagnostics(self, msg: Any) -> None:
        values = end_of_stream_values(msg)
        if values is not None:
            self._eos_images = int(values.get("images", "0")) if values.get("images", "").isdigit() else 0
            self._check_end_of_stream()

    def _check_end_of_stream(self) -> None:
        """Offline, once the player's last image is in: nothing more will come, so what is held is
        settled now (the end of a clip shorter than the waits)."""
        if self._eos_images is not None and self._images >= self._eos_images and self._held:
            self._eos_images = None
            self.flush()

    def _on_image(self, msg: Any) -> None:
        if not self.live.admit(stamp_to_ns(msg.header.stamp)):
            return  # live and behind: dropped (counted), no mask for it
        self._images += 1
        self._held.append(msg)
        self._settle()
        self._check_end_of_stream()

    def _settle(self) -> None:
        """Choose the mode if it is due, then process what it can."""
        if self.mode is None:
            chosen = choose_mode(self.requested, self._plate, self.config.learn != "none", len(self._held),
                                 self.auto_wait)
            if chosen is None:
                self.diag.status(1, "waiting for a background plate (mode auto)")
                return
            self._use(chosen, self._reason(chosen))
        self._drain()

    # -- work ---------------------------------------------------------------------------------------
    def _reason(self, chosen: str) -> str:
        if self.requested != "auto":
            return "mode parameter"
        if chosen == "learned":
            return f"no background plate within {self.auto_wait} image(s)"
        if self._plate:
            return "background plate"
        return f"background learned from the frames ({self.config.learn})"

    def _use(self, mode: str, reason: str) -> None:
        """Settle the mode for the rest of the run (one log line)."""
        self.mode = mode
        self.get_logger().info(f"foreground mask: {mode} ({reason})")
        self.diag.set("mask_source", mode)

    def _drain(self) -> None:
        """Process the held images the chosen mode can process; a missing plate holds them (bounded)."""
        while self.mode in ("plate", "fused") and not self.model.has_background:
            if not self._warned_wait:
                self.get_logger().warning(
                    f"no background plate yet on {contract.BACKGROUND.name} (and learn=none): holding "
                    f"images (up to {self.max_wait})")
                self._warned_wait = True
            self.diag.status(1, "waiting for the background plate")
            if len(self._held) <= self.max_wait:
                return
            if self.mode == "fused":
                self._use("learned", f"no background plate within {self.max_wait} image(s) for fused")
                break
            self.get_logger().warning("background plate still missing: empty mask published")
            self._publish_empty(self._held.popleft())
        while self._held:
            self._process(self._held.popleft())

    def _segment(self, frame: np.ndarray) -> np.ndarray:
        """The mask of ``frame`` in the chosen mode, (H, W) uint8 255 = foreground."""
        if self.mode == "plate":
            return self.model.apply(frame)
        if self._segmenter is None:
            self._segmenter = PersonSegmenter(SegmenterConfig())
        res = self._segmenter.segment(frame)
        self.diag.set("person_confidence", res.confidence)
        self.diag.set("person_found", float(res.box is not None))
        if self.mode == "learned":
            return res.mask
        return fuse(self.model.apply(frame), res.prob)

    def _process(self, msg: Any) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            frame = _pixels(msg)
            mask = self._segment(frame)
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
        """Nothing computed is dropped: held images get masks before the node goes (the mode still
        undecided: the learned one in auto; fused without a plate: learned)."""
        if self.mode is None and self._held:
            self._use(choose_mode(self.requested, self._plate, self.config.learn != "none",
                                  self.auto_wait + 1, self.auto_wait) or "learned", "end of stream")
        if self.mode == "fused" and not self.model.has_background and self._held:
            self._use("learned", "end of stream without a background plate for fused")
        self._drain()
        while self._held:
            self._publish_empty(self._held.popleft())


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ForegroundMaskingNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
