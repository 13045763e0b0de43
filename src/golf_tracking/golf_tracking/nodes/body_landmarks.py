"""body_landmarks node: camera image + foreground mask -> the golfer's body landmarks (BlazePose).

Subscribes ``/camera/image_raw`` and ``/golf/foreground_mask`` (to place the crop when the previous
frame's pose is lost); publishes ``/golf/body_landmarks`` -- exactly one keypoints message per image,
stamped with its stamp: the skeleton joints of
:data:`golf_tracking.core.landmarks.mapping.MAPPED_JOINTS` (each the mean of its BlazePose landmarks,
confidence the lowest of theirs, :data:`~golf_tracking.core.landmarks.mapping.JOINT_LANDMARKS`), then
``hands`` (the grip: both wrists and index fingers). A joint below ``min_confidence`` has NaN u/v and
confidence 0; ``hands`` is published whenever the pose is tracked, with its confidence whatever it is
(the grip is often half hidden, which lowers a wrist's visibility more than it moves the point). When no
person is found every keypoint is NaN with confidence 0. Image px, pixel-centre origin.

An image waits for the mask of its stamp (the foreground node publishes one per image, so offline runs
wait for it: ``offline_wait_s``, and stay deterministic) at most ``max_pending`` newer images or
``mask_wait_s``, and is processed without one when no node publishes masks. The tracking is
:class:`golf_tracking.core.landmarks.tracker.LandmarkTracker`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import keypoints_to_msg, stamp_to_ns
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.landmarks.mapping import MAPPED_JOINTS, hands_point, joints_2d
from golf_tracking.core.landmarks.tracker import LandmarkConfig, LandmarkTracker, TrackedPose
from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame
from golf_tracking.nodes.base import GolfNode, declare_param, run_node

#: Keypoint names of /golf/body_landmarks, in message order.
LANDMARK_KEYPOINTS: tuple[str, ...] = (*MAPPED_JOINTS, "hands")


def pose_keypoints(pose: TrackedPose, min_confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """``(uv (K, 2) float64 px, confidence (K,) float64)`` of :data:`LANDMARK_KEYPOINTS` for one frame's
    tracked pose (all NaN / 0 when it was not tracked); see the module docstring for the rule."""
    k = len(LANDMARK_KEYPOINTS)
    uv, conf = np.full((k, 2), np.nan), np.zeros(k)
    if not pose.tracked or pose.landmarks is None:
        return uv, conf
    j_uv, j_conf = joints_2d(pose.landmarks, MAPPED_JOINTS)
    ok = j_conf >= min_confidence
    uv[:-1][ok], conf[:-1][ok] = j_uv[ok], j_conf[ok]
    uv[-1], conf[-1] = hands_point(pose.landmarks)
    return uv, conf


class BodyLandmarksNode(GolfNode):
    """Thin ROS wrapper around :class:`LandmarkTracker` (see the module docstring)."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("body_landmarks", context=context, parameter_overrides=parameter_overrides)
        d = declare_param
        self.offline: bool = d(self, "offline", False, "Reliable QoS on the image topic (lossless offline "
                               "runs)", read_only=True)
        self.min_confidence: float = d(self, "min_confidence", 0.3, "Joints less confident than this are "
                                       "published as not observed", float_range=(0.0, 1.0, 0.0))
        pending: int = d(self, "max_pending", 30, "Most images waiting for their mask",
                         int_range=(0, 1000, 1), read_only=True)
        wait_s: float = d(self, "mask_wait_s", 2.0, "Longest wait (node clock) for an image's mask, s",
                          float_range=(0.0, 60.0, 0.0), read_only=True)
        offline_wait: float = d(self, "offline_wait_s", 30.0, "Longest wait for an image's mask when "
                                "offline, s (every mask comes, however loaded the machine)",
                                float_range=(0.0, 600.0, 0.0), read_only=True)
        if self.offline:
            wait_s = max(wait_s, offline_wait)
        self.tracker = LandmarkTracker(self.declare_config(LandmarkConfig))
        self._join = FrameJoiner(JoinConfig("image", ("mask",), max_behind=pending,
                                            wait_ns=int(wait_s * 1e9)))
        self.frames = 0
        self.tracked = 0
        out = contract.BODY_LANDMARKS
        self._pub = self.create_publisher(msg_class(out.msgtype), out.name, qos_for(out))
        self.create_subscription(msg_class(contract.IMAGE.msgtype), contract.IMAGE.name, self._input("image"),
                                 qos_for(contract.IMAGE, offline=self.offline))
        mask_t = contract.FOREGROUND_MASK
        self.create_subscription(msg_class(mask_t.msgtype), mask_t.name, self._input("mask"), qos_for(mask_t))
        self.create_timer(0.05, self._poll)

    def _input(self, key: str) -> Any:
        def cb(msg: Any) -> None:
            if key == "image":  # wait for masks only when someone makes them
                has_masks = self.count_publishers(contract.FOREGROUND_MASK.name) > 0
                self._join.set_expected(["mask"] if has_masks else [])
            self._join.add(key, stamp_to_ns(msg.header.stamp), msg, self.now_ns())
            self._poll()
        return cb

    def _poll(self) -> None:
        for frame in self._join.poll(self.now_ns()):
            self._process(frame)

    def _process(self, frame: JoinedFrame) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        img_msg = frame.get("image")
        frame_id = img_msg.header.frame_id or contract.CAMERA_FRAME
        n = len(LANDMARK_KEYPOINTS)
        uv, conf = np.full((n, 2), np.nan), np.zeros(n)
        try:
            image = bgr_from_image(img_msg)
            mask = None
            if frame.get("mask") is not None:
                m = image_to_array(frame.get("mask"))
                mask = m if m.shape[:2] == image.shape[:2] else None
            pose = self.tracker.update(image, mask)
            uv, conf = pose_keypoints(pose, self.min_confidence)
            self.tracked += int(pose.tracked)
            self.diag.set("source", pose.source)
            self.diag.status(0 if pose.tracked else 1, "ok" if pose.tracked else "no person found")
        except ValueError as exc:
            self.get_logger().error(f"image {frame.stamp_ns}: {exc}")
            self.diag.status(2, f"image skipped: {exc}")
        self._pub.publish(keypoints_to_msg(Keypoints(frame.stamp_ns, frame_id, LANDMARK_KEYPOINTS, uv, conf)))
        self.frames += 1
        self.diag.set("tracked_fraction", self.tracked / self.frames)
        self.diag.set("mean_confidence", float(conf.mean()))
        self.diag.record(time.perf_counter() - t0, frame.stamp_ns)

    def flush(self) -> None:
        """Images still waiting for a mask are processed without it: one message per image, always."""
        for frame in self._join.flush():
            self._process(frame)


def main(args: Sequence[str] | None = None) -> int:
    return run_node(BodyLandmarksNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
