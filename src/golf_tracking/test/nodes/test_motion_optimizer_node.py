"""motion_optimizer node: exact-stamp join, one JointState per image, fitted 3-D joints, bad parameters."""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from node_harness import NodeHarness, private_context, run_node
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, Image, JointState, TimeReference
from visualization_msgs.msg import MarkerArray

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    intrinsics_to_msg,
    keypoints_to_msg,
    msg_to_joint_angles,
    msg_to_points3d,
    msg_to_scalars,
    phase_to_msg,
    scalars_to_msg,
)
from golf_msgs_py.image import array_to_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import CameraIntrinsics, Keypoints, NamedScalars, PhaseEvent
from golf_tracking.core.metrics import pose3d as m3
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer
from golf_tracking.nodes.motion_optimizer import MotionOptimizerNode

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
pytestmark = pytest.mark.dds
CAM = contract.CAMERA_FRAME
MOCAP = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def video() -> tuple[Synthesizer, list]:
    syn = Synthesizer(MOCAP, SynthConfig(width=320, height=240, seed=2, body_scale=1.0, focal_error=0.0))
    return syn, list(itertools.islice(syn.frames(), 12, 20))


class _Harness(NodeHarness[MotionOptimizerNode]):
    def __init__(self, ctx: Context, node: MotionOptimizerNode) -> None:
        super().__init__(ctx, node, "mo_test_io")
        pub = self.io.create_publisher
        self.pub_info = pub(CameraInfo, contract.CAMERA_INFO.name, qos_for(contract.CAMERA_INFO))
        self.pub_img = pub(Image, contract.IMAGE.name, qos_for(contract.IMAGE, offline=True))
        self.pub_mask = pub(Image, contract.FOREGROUND_MASK.name, qos_for(contract.FOREGROUND_MASK))
        self.pub_joints = pub(JointState, contract.JOINTS_2D_TOPIC.name, qos_for(contract.JOINTS_2D_TOPIC))
        self.pub_club = pub(JointState, contract.CLUB.name, qos_for(contract.CLUB))
        self.pub_mu = pub(JointState, contract.MU_INIT.name, qos_for(contract.MU_INIT))
        self.got: dict[str, list[Any]] = {"js": [], "j3": [], "state": [], "res": [], "markers": []}
        outputs: tuple[tuple[str, type, contract.Topic, Callable[[Any], Any]], ...] = (
            ("js", JointState, contract.JOINT_STATES, msg_to_joint_angles),
            ("j3", PoseArray, contract.JOINTS_3D, msg_to_points3d),
            ("state", JointState, contract.MODEL_STATE, msg_to_scalars),
            ("res", JointState, contract.RESIDUALS, msg_to_scalars),
            ("markers", MarkerArray, contract.MARKERS, lambda m: m),
        )
        for key, msg_type, topic, convert in outputs:
            self.io.create_subscription(msg_type, topic.name, self._collector(key, convert), qos_for(topic))
        self.start(
            lambda: self.pub_img.get_subscription_count() >= 1
            and self.io.count_publishers(contract.JOINT_STATES.name) >= 1
        )

    def _collector(self, key: str, convert: Callable[[Any], Any]) -> Callable[[Any], None]:
        """Subscription callback appending ``convert(msg)`` to ``self.got[key]``."""
        return lambda m: self.got[key].append(convert(m))

    def spin_until(self, n: int, timeout: float = 30.0) -> None:
        self.spin_for_count(lambda: len(self.got["js"]), n, timeout, 0.02, "joint_states")


def _run(domain: int, params: dict[str, Any], body: Any) -> None:
    run_node(domain, MotionOptimizerNode, _Harness, params, body)


def _observations(f: Any) -> tuple[Keypoints, Keypoints]:
    names = contract.JOINTS_2D
    joints = Keypoints(
        f.stamp_ns, CAM, names, f.joints_px[[JOINT_INDEX[n] for n in names]], np.ones(len(names))
    )
    club = Keypoints(f.stamp_ns, CAM, contract.CLUB_KEYPOINTS, f.club_px, np.ones(2))
    return joints, club


def test_one_joint_state_per_image_and_accurate_joints(video: tuple[Synthesizer, list]) -> None:
    syn, frames = video
    cam = syn.nominal_camera

    def body(h: _Harness) -> None:
        h.pub_info.publish(
            intrinsics_to_msg(CameraIntrinsics(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, CAM))
        )
        for _ in range(5):
            h.ex.spin_once(timeout_sec=0.02)
        for k, f in enumerate(frames):
            joints, club = _observations(f)
            # inputs in scrambled order; the mask of frame 3 never comes (fitted after the bounded wait)
            h.pub_joints.publish(keypoints_to_msg(joints))
            h.pub_img.publish(array_to_image(f.image, "bgr8", f.stamp_ns, CAM))
            h.pub_mu.publish(scalars_to_msg(NamedScalars(f.stamp_ns, CAM, ("mu",), np.array([f.mu]))))
            if k != 3:
                h.pub_mask.publish(array_to_image((f.mask * 255).astype(np.uint8), "mono8", f.stamp_ns, CAM))
            h.pub_club.publish(keypoints_to_msg(club))
            h.spin_until(k + 1)
        for _ in range(10):
            h.ex.spin_once(timeout_sec=0.02)
        stamps = [f.stamp_ns for f in frames]
        assert [m.stamp_ns for m in h.got["js"]] == stamps
        assert [m.stamp_ns for m in h.got["j3"]] == stamps
        assert all(
            np.isfinite(m.positions).all() and m.frame_id == contract.GOLFER_FRAME for m in h.got["js"]
        )
        pred = np.array([m.positions for m in h.got["j3"]])
        truth = np.array([f.joints_cam for f in frames])
        assert pred.shape == truth.shape
        assert m3.mpjpe(pred, truth) < 0.06
        assert (
            m3.median_reprojection_error(syn.camera.project(pred), np.array([f.joints_px for f in frames]))
            < 6.0
        )
        st = h.got["state"][-1]
        assert st.names[-3:] == ("mu", "scale", "focal_px") and abs(st.as_dict()["mu"] - frames[-1].mu) < 0.1
        assert set(h.got["res"][-1].names) >= {"silhouette", "joints", "correspondences", "priors", "total"}
        assert len(h.got["markers"]) == len(frames) and len(h.got["markers"][0].markers) > 20
        assert h.node.joiner.stats.released_incomplete == 1

    # the golfer is given: this test is about the join and the per-image output, not the model choice;
    # the club heads fed are the true ones, not the club tracker's short ones (club_head_reach 1)
    _run(61, {"sync_wait_s": 0.3, "offline_wait_s": 0.3, "wait_for": ["mask", "joints_2d", "club"],
              "handedness": "right", "stroke": "swing", "club_head_reach": 1.0}, body)


def test_image_without_camera_info_gives_nan_joint_state(video: tuple[Synthesizer, list]) -> None:
    _, frames = video

    def body(h: _Harness) -> None:
        f = frames[0]
        h.pub_img.publish(array_to_image(f.image, "bgr8", f.stamp_ns, CAM))
        h.spin_until(1)
        assert h.got["js"][0].stamp_ns == f.stamp_ns and np.isnan(h.got["js"][0].positions).all()
        assert h.node.failures == 1

    _run(62, {"wait_for": ["club"], "sync_wait_s": 0.2, "offline_wait_s": 0.2, "handedness": "right",
              "stroke": "swing"}, body)


def test_bad_parameters_are_named() -> None:
    with private_context(63) as ctx:
        with pytest.raises(ValueError, match="wait_for"):
            MotionOptimizerNode(context=ctx, parameter_overrides=[Parameter("wait_for", value=["masks"])])
        with pytest.raises(ValueError, match="root_override"):
            MotionOptimizerNode(
                context=ctx, parameter_overrides=[Parameter("root_override", value=[1.0, 2.0])]
            )
        with pytest.raises(ValueError, match="window"):
            MotionOptimizerNode(context=ctx, parameter_overrides=[Parameter("window", value=0)])
        with pytest.raises(ValueError, match="handedness"):
            MotionOptimizerNode(context=ctx, parameter_overrides=[Parameter("handedness", value="both")])
        node = MotionOptimizerNode(context=ctx, parameter_overrides=[Parameter("handedness", value="left")])
        try:  # a left-handed golfer gets the mirrored model: the club in the right (lead) hand
            assert node.poser.model.handedness == "left" and node.poser.club.handedness == "left"
        finally:
            node.destroy_node()


def test_auto_holds_frames_until_the_choice_then_fits_the_left_handed_model() -> None:
    """handedness auto: frames wait (no joint_states) until decision_frames are held, then the choice is
    published on /golf/stroke and every held frame is fitted with the chosen model; a left-handed
    golfer at address (the address event given) gets the mirrored full-swing model."""
    syn = Synthesizer(MOCAP, SynthConfig(width=320, height=240, seed=2, focal_error=0.0, handedness="left"))
    frames = list(itertools.islice(syn.frames(), 8, 14))
    address = syn.phase_frames["address"]
    cam = syn.nominal_camera
    strokes: list[NamedScalars] = []

    def body(h: _Harness) -> None:
        h.io.create_subscription(JointState, contract.STROKE.name,
                                 lambda m: strokes.append(msg_to_scalars(m)), qos_for(contract.STROKE))
        pub_phase = h.io.create_publisher(TimeReference, contract.SWING_PHASE.name,
                                          qos_for(contract.SWING_PHASE))
        h.pub_info.publish(
            intrinsics_to_msg(CameraIntrinsics(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, CAM))
        )
        for _ in range(5):
            h.ex.spin_once(timeout_sec=0.02)
        a = next(f for f in frames if f.index == address)
        pub_phase.publish(phase_to_msg(PhaseEvent(a.stamp_ns, "address", a.stamp_ns)))
        for k, f in enumerate(frames):
            joints, club = _observations(f)
            h.pub_joints.publish(keypoints_to_msg(joints))
            h.pub_img.publish(array_to_image(f.image, "bgr8", f.stamp_ns, CAM))
            h.pub_mask.publish(array_to_image((f.mask * 255).astype(np.uint8), "mono8", f.stamp_ns, CAM))
            h.pub_club.publish(keypoints_to_msg(club))
            if k < 3:  # held back
                for _ in range(20):
                    h.ex.spin_once(timeout_sec=0.02)
                assert not h.got["js"] and not strokes
            else:
                h.spin_until(k + 1)
        assert [m.stamp_ns for m in h.got["js"]] == [f.stamp_ns for f in frames]
        h.spin_for_count(lambda: len(h.got["j3"]), len(frames), 10.0, 0.02, "joints_3d")
        assert len(strokes) == 1
        v = strokes[0].as_dict()
        assert v["left_handed"] == 1.0 and v["putt"] == 0.0 and v["forced"] == 0.0
        assert v["cost/full_swing/right"] > 3 * v["cost/full_swing/left"]  # measured 14 vs 1.9
        assert h.node.poser.model.handedness == "left" and h.node.poser.model.kind == "full_swing"
        pred = np.array([m.positions for m in h.got["j3"]])
        assert m3.mpjpe(pred, np.array([f.joints_cam for f in frames])) < 0.06

    _run(63, {"wait_for": ["mask", "joints_2d", "club"], "decision_frames": 4, "stroke": "swing"}, body)
