"""motion_optimizer: sliding-window least-squares fit of the PCA motion model to each frame.

Subscribes (contract topics): /camera/image_raw, /camera/camera_info, /camera/background (its horizon
gives the camera's tilt, :mod:`golf_tracking.core.geometry.horizon`), /golf/foreground_mask,
/golf/joints_2d, /golf/club, /golf/mu_init, /golf/body_landmarks. Inputs of one frame are joined by
exact header stamp (:mod:`golf_tracking.core.streams.joiner`); a frame waits at most ``sync_wait_s``
for those inputs named in ``wait_for`` that have a publisher, and is then fitted with what arrived (a
missing mask drops the silhouette terms, missing joints the joint term).

With ``use_landmarks`` (the default) and a publisher of /golf/body_landmarks when the first frame is
fitted (the real-video graph, :func:`golf_tracking.graph.video_graph`), the landmarks are joint-projection
rows of the fit next to the appearance tracker's and the club tracker's, weighted by their confidence
(rows and sigmas: :mod:`golf_tracking.core.fit.landmark_terms`); without one the observation table is
the default one, so runs without the landmarks node are unchanged.

Publishes per input image, stamped with its stamp: /golf/joint_states (exactly one per image, NaN when the
frame could not be fitted -- no usable camera_info, whose rejection is then the named cause, an unusable
image, a stamp older than a frame already fitted -- and reported on /diagnostics), /golf/root_pose,
/golf/joints_3d (camera_optical, skeleton joint order), /golf/markers (skeleton, ellipsoids, club;
camera_optical), /golf/model_state (alpha_i, mu, scale, focal_px), /golf/residuals (weighted residual
norm per term), /golf/camera_placement (the camera's azimuth, height, tilt and distance relative to the
golfer, from the fitted golfer frame), and /diagnostics.

The fit itself is :class:`golf_tracking.core.fit.fitter.MotionFitter`; this node only converts.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    end_of_stream_values,
    joint_angles_to_msg,
    markers_from_body,
    msg_to_intrinsics,
    msg_to_keypoints,
    msg_to_phase,
    msg_to_scalars,
    points3d_to_msg,
    pose_to_msg,
    rotation_to_quaternion,
    scalars_to_msg,
    stamp_to_ns,
)
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import JointAngles, NamedScalars, Points3D, Pose
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.fit import (
    FitConfig,
    FrameInput,
    FrameResult,
    ModelPoser,
    MotionFitter,
    ObservationTable,
    default_table,
)
from golf_tracking.core.fit.choice import ModelChooser
from golf_tracking.core.fit.correspondences import MatchConfig
from golf_tracking.core.fit.landmark_terms import LANDMARK_PREFIX, with_landmarks
from golf_tracking.core.fit.objective import TERMS, ObjectiveWeights
from golf_tracking.core.fit.solver import SolverConfig
from golf_tracking.core.geometry.camera import CameraPose, PinholeCamera, placement_of
from golf_tracking.core.geometry.horizon import horizon_row, tilt_from_horizon
from golf_tracking.core.model.motion_model import MotionModel, load_default_model
from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame
from golf_tracking.graph import DECISION_FRAMES
from golf_tracking.nodes.base import STRING_ARRAY, GolfNode, declare_param, run_node
from golf_tracking.nodes.live import LiveGate

#: Named scalars of /golf/camera_placement, in the order of core.geometry.camera.placement_of.
PLACEMENT_NAMES = ("azimuth_deg", "height_m", "tilt_deg", "distance_m")
INPUT_KEYS = ("mask", "joints_2d", "club", "mu_init", "landmarks")
#: What the club tracker's club_head is (FitConfig defaults for its /golf/club): the far end of the thin
#: shaft bar it follows, 0.81-0.85 of the way from the grip to the head's end at address on the
#: renders (the head, 10 % of a club, is no bar); so placed out along the shaft, it measures the
#: club's image length -- the one length in the image that sizes the golfer -- to 10 px.
CLUB_TRACKER: dict[str, float] = {"club_head_reach": 0.83, "club_head_sigma_px": 10.0}
_TOPIC_OF = {
    "image": contract.IMAGE,
    "mask": contract.FOREGROUND_MASK,
    "joints_2d": contract.JOINTS_2D_TOPIC,
    "club": contract.CLUB,
    "mu_init": contract.MU_INIT,
    "landmarks": contract.BODY_LANDMARKS,
}


def plate_horizon(msg: Any) -> float | None:
    """Image row (px) of the horizon in a /camera/background message, None when it shows none or the
    message is not an image (:func:`golf_tracking.core.geometry.horizon.horizon_row`)."""
    try:
        return horizon_row(bgr_from_image(msg))
    except ValueError:
        return None


def with_scene_tilt(config: FitConfig, camera: PinholeCamera, row: float | None) -> FitConfig:
    """``config`` with the camera's tilt from the plate's horizon at image row ``row`` (px; None = no
    horizon seen) unless it sets one already (:mod:`golf_tracking.core.geometry.horizon`)."""
    if row is None or config.camera_tilt is not None:
        return config
    tilt = tilt_from_horizon(camera, row)
    return replace(config, camera_tilt=tilt) if abs(tilt) < 1.2 else config


def _declare_parameters(node: GolfNode) -> dict[str, Any]:
    """Declare the motion optimizer's parameters on ``node``; returns their validated values by name."""
    d = declare_param
    offline = d(
        node, "offline", False, "Reliable QoS on the image topic (lossless offline runs)", read_only=True
    )
    handedness = d(
        node,
        "handedness",
        "auto",
        "The golfer's handedness: 'left' fits the mirror image of the right-handed motion model; 'auto' "
        "chooses by the models' costs at the key postures (core.fit.choice)",
        choices=("auto", "right", "left"),
        read_only=True,
    )
    stroke = d(
        node,
        "stroke",
        "auto",
        "The stroke: 'swing' (full-swing model), 'putt' (putt model) or 'auto' (chosen like handedness)",
        choices=("auto", "swing", "putt"),
        read_only=True,
    )
    decision_frames = d(
        node,
        "decision_frames",
        DECISION_FRAMES,
        "With handedness or stroke 'auto': most frames held back until the address and top postures "
        "are known (then the choice is made on what arrived)",
        int_range=(1, 1000, 1),
        read_only=True,
    )
    wait_for = d(
        node,
        "wait_for",
        ["mask", "joints_2d", "club", "mu_init", "landmarks"],
        "Inputs a frame waits for (subset of mask, joints_2d, club, mu_init, landmarks; only those "
        "with a publisher are waited for)",
        param_type=STRING_ARRAY,
    )
    sync_wait = d(
        node, "sync_wait_s", 2.0, "Longest wait for a frame's inputs, s", float_range=(0.0, 60.0, 0.0)
    )
    offline_wait = d(
        node,
        "offline_wait_s",
        30.0,
        "Longest wait for a frame's inputs when offline, s",
        float_range=(0.0, 600.0, 0.0),
    )
    max_pending = d(node, "max_pending", 30, "Most frames waiting for inputs", int_range=(1, 1000, 1))
    model_file = d(node, "model_file", "", "Motion model file (.npz of `golf-swing model build`) fitted "
                   "instead of the shipped full-swing model; empty = the shipped one", read_only=True)
    if model_file and not Path(model_file).is_file():
        raise ValueError(f"parameter 'model_file': {model_file} does not exist")
    landmarks = d(node, "use_landmarks", True, "Fit the learned body landmarks (/golf/body_landmarks, "
                  "when published) as joint-projection terms", read_only=True)
    bad = [k for k in wait_for if k not in INPUT_KEYS]
    if bad:
        raise ValueError(f"parameter 'wait_for': unknown inputs {bad}; allowed {INPUT_KEYS}")
    # root_override: empty (the node's default) = automatic (None in FitConfig)
    values = node.declare_settings(FitConfig, defaults={"root_override": (), **CLUB_TRACKER},
                                   types={"root_override": ParameterType.PARAMETER_DOUBLE_ARRAY})
    root = values.pop("root_override")
    if len(root) not in (0, 6):
        raise ValueError(f"parameter 'root_override' must have 0 or 6 values, got {len(root)}")
    base = FitConfig()
    fit = FitConfig(
        **values,
        root_override=tuple(float(v) for v in root) if root else None,
        weights=node.declare_config(ObjectiveWeights),
        solver=node.declare_config(SolverConfig, base=base.solver, descriptions={
            "max_njev": "Jacobians (Levenberg-Marquardt steps) per window in steady state"}),
        matching=node.declare_config(MatchConfig, base=base.matching),
    )
    return {
        "offline": offline,
        "handedness": handedness,
        "stroke": stroke,
        "decision_frames": decision_frames,
        "fit": fit,
        "wait_for": wait_for,
        "sync_wait_s": sync_wait,
        "offline_wait_s": offline_wait,
        "max_pending": max_pending,
        "use_landmarks": landmarks,
        "model_file": model_file,
    }


def _model_source(model_file: str) -> Callable[[str, str], MotionModel]:
    """The motion models the choice draws on: the shipped ones, or for the full swing the model in
    ``model_file`` (mirrored for the other hand; leave-one-out benchmarks through the product graph)."""
    if not model_file:
        return load_default_model
    swing = MotionModel.load(model_file)

    def model_of(kind: str, handedness: str) -> MotionModel:
        if kind != swing.kind:
            return load_default_model(kind, handedness)
        return swing if swing.handedness == handedness else swing.mirrored()
    return model_of


class _ModelChoice:
    """The motion optimizer's part of the model choice (:class:`ModelChooser`): key postures and the
    end of the stream in, the choice out on /golf/stroke, the held frames fitted with its model."""

    chooser: ModelChooser
    camera: PinholeCamera | None
    fit_config: FitConfig
    poser: ModelPoser
    table: ObservationTable
    fitter: MotionFitter | None
    _stroke_published: bool
    _pub_stroke: Any

    def _info(self, text: str) -> None:  # the node's
        raise NotImplementedError

    def _frame_input(self, frame: JoinedFrame, camera: PinholeCamera) -> FrameInput:  # the node's
        raise NotImplementedError

    def _fit(self, frame: JoinedFrame) -> None:  # the node's
        raise NotImplementedError

    def _phase_cb(self, msg: Any) -> None:
        ev = msg_to_phase(msg)
        self.chooser.phase(ev.phase, ev.event_stamp_ns)
        self._decide_if_ready()

    def _diagnostics_cb(self, msg: Any) -> None:
        values = end_of_stream_values(msg)
        if values is None:
            return
        try:
            self.chooser.end_of_stream(int(values.get("last_image_stamp_ns", "")))
        except ValueError:
            return
        self._decide_if_ready()

    def _decide_if_ready(self, force: bool = False) -> None:
        """Choose the model once the chooser can (or ``force``: now), then fit the frames held back."""
        if not self.chooser.ready(force):
            return
        held = self.chooser.take_held()
        inputs: list[FrameInput] = []
        if self.camera is not None:
            for frame in held:
                try:
                    inputs.append(self._frame_input(frame, self.camera))
                except ValueError:
                    continue
        choice = self.chooser.decide(inputs, self.camera, self.fit_config, self.table)
        self.poser = self.chooser.poser
        self.table = default_table(self.poser)
        self.fitter = None
        self._publish_stroke(held[-1].stamp_ns if held else 0)
        self._info(f"stroke {choice.stroke}, {choice.handedness}-handed (costs {self.chooser.costs_text()})")
        for frame in held:
            self._fit(frame)

    def _publish_stroke(self, stamp: int) -> None:
        """The model choice on /golf/stroke (contract.STROKE), once."""
        if self._stroke_published:
            return
        self._stroke_published = True
        names, values = self.chooser.evidence()
        self._pub_stroke.publish(scalars_to_msg(NamedScalars(stamp, contract.CAMERA_FRAME, names, values)))


class MotionOptimizerNode(GolfNode, _ModelChoice):
    """Thin ROS wrapper around :class:`MotionFitter`; see the module docstring."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__("motion_optimizer", context=context, parameter_overrides=parameter_overrides,
                         diagnostics_period_s=0.5)
        p = _declare_parameters(self)
        self.fit_config = p["fit"]
        self.offline: bool = p["offline"]
        self.chooser = ModelChooser(p["handedness"], p["stroke"], p["decision_frames"],
                                    model_of=_model_source(p["model_file"]))
        self.poser = self.chooser.poser
        self.table = default_table(self.poser)
        self.use_landmarks: bool = p["use_landmarks"]
        self.fitter: MotionFitter | None = None
        self.camera: PinholeCamera | None = None
        self.camera_error = ""  # why the last camera_info was rejected ("" = none was)
        self.horizon_row: float | None = None  # the background plate's horizon, px (None = not seen)
        wait_for = tuple(p["wait_for"])
        # Offline (bag) runs are lossless: every input comes, however loaded the machine, so a frame waits
        # for all its inputs (max_pending newer frames release it); offline_wait_s is only a backstop for
        # an input that was lost (the run fails then anyway). Live, at most sync_wait_s.
        wait_s = max(p["sync_wait_s"], p["offline_wait_s"]) if self.offline else p["sync_wait_s"]
        self.live = LiveGate(self, offline=self.offline)
        if self.live.enabled and self.live.max_age_ns > 0:  # a frame older than max_age_s is not fitted
            wait_s = min(wait_s, self.live.max_age_ns / 1e9)
        wait_ns = int(wait_s * 1e9)
        # Live, a complete frame overtakes older incomplete ones, and only the newest frame released is
        # fitted (the others are dropped and counted: nodes/live.py).
        self.joiner = FrameJoiner(JoinConfig("image", wait_for, wait_ns=wait_ns, max_behind=p["max_pending"],
                                             overtake=not self.offline))
        self._seen_inputs: set[str] = set()  # inputs whose publisher was seen (offline: then expected)
        self._mu_cache: dict[int, float] = {}
        self._wall_first: float | None = None
        self.frames_out = 0
        self.failures = 0

        self._pub_js = self._pub(contract.JOINT_STATES)
        self._pub_root = self._pub(contract.ROOT_POSE)
        self._pub_j3 = self._pub(contract.JOINTS_3D)
        self._pub_markers = self._pub(contract.MARKERS)
        self._pub_state = self._pub(contract.MODEL_STATE)
        self._pub_res = self._pub(contract.RESIDUALS)
        self._pub_stroke, self._stroke_published = self._pub(contract.STROKE), False
        self.create_subscription(msg_class(contract.SWING_PHASE.msgtype), contract.SWING_PHASE.name,
                                 self._phase_cb, qos_for(contract.SWING_PHASE))
        if self.offline:
            self.create_subscription(msg_class(contract.DIAGNOSTICS.msgtype), contract.DIAGNOSTICS.name,
                                     self._diagnostics_cb, qos_for(contract.DIAGNOSTICS))
        self._pub_place = self._pub(contract.CAMERA_PLACEMENT)
        for key, topic in _TOPIC_OF.items():
            self.create_subscription(
                msg_class(topic.msgtype),
                topic.name,
                self._input_cb(key),
                qos_for(topic, offline=self.offline),
            )
        self.create_subscription(
            msg_class(contract.CAMERA_INFO.msgtype),
            contract.CAMERA_INFO.name,
            self._camera_cb,
            qos_for(contract.CAMERA_INFO),
        )
        self.create_subscription(
            msg_class(contract.BACKGROUND.msgtype),
            contract.BACKGROUND.name,
            self._background_cb,
            qos_for(contract.BACKGROUND),
        )
        self.create_timer(0.02, self._poll)

    def _info(self, text: str) -> None:
        self.get_logger().info(text)

    def _pub(self, topic: contract.Topic) -> Any:
        return self.create_publisher(msg_class(topic.msgtype), topic.name, qos_for(topic))

    # -- inputs -----------------------------------------------------------------------------------
    def _camera_cb(self, msg: Any) -> None:
        try:
            k = msg_to_intrinsics(msg)
            cam = PinholeCamera(k.fx, k.fy, k.cx, k.cy, k.width, k.height)
        except ValueError as exc:
            self.camera_error = f"{contract.CAMERA_INFO.name} rejected: {exc}"
            self.diag.status(2, self.camera_error)
            self.get_logger().error(self.camera_error)
            return
        self.camera_error = ""
        if self.camera is None or cam != self.camera:
            self.camera = cam
            self.fitter = None  # made for the next frame, with the inputs published then

    def _background_cb(self, msg: Any) -> None:
        # used when the fitter is next made (a latched plate comes before the images)
        self.horizon_row = plate_horizon(msg)

    def _make_fitter(self, camera: PinholeCamera) -> MotionFitter:
        """The fitter, with the landmark rows when they are used and published (module docstring) and
        the camera's tilt when the plate shows the horizon."""
        if self.use_landmarks and "landmarks" in self.joiner.expected:
            self.table = with_landmarks(default_table(self.poser))
            self.get_logger().info("body landmarks are fitted as joint-projection terms")
        config = with_scene_tilt(self.fit_config, camera, self.horizon_row)
        if config.camera_tilt is not None:
            self.get_logger().info(f"camera tilt {np.degrees(config.camera_tilt):+.1f} deg (plate's horizon)")
        return MotionFitter(self.poser, camera, self.table, config)

    def _input_cb(self, key: str) -> Any:
        def cb(msg: Any) -> None:
            stamp = stamp_to_ns(msg.header.stamp)
            if key == "mu_init":
                self._store_mu(stamp, msg)
                if "mu_init" not in self.joiner.config.inputs:
                    return
            if key == "image":
                # Wait only for inputs someone publishes: a graph without, say, the club tracker must
                # not cost the bounded wait on every frame.
                seen = {k for k in self.joiner.config.inputs if self.count_publishers(_TOPIC_OF[k].name) > 0}
                if self.offline:  # a publisher once seen is waited for: discovery jitter changes nothing
                    seen |= self._seen_inputs
                    self._seen_inputs = seen
                self.joiner.set_expected([k for k in self.joiner.config.inputs if k in seen])
            now = self.now_ns()
            if not self.joiner.add(key, stamp, msg, now) and key == "image":
                # Not after a frame already fitted (out-of-order stamp): answered, never dropped.
                self.failures += 1
                self.diag.invalid(stamp, "stamp not after the last frame fitted (out of order)")
                self._publish(stamp, None)
            self._fit_due(self.joiner.poll(now))

        return cb

    def _store_mu(self, stamp: int, msg: Any) -> None:
        try:
            mu = msg_to_scalars(msg).as_dict().get("mu", float("nan"))
        except ValueError:
            mu = float("nan")
        self._mu_cache[stamp] = float(mu)
        if len(self._mu_cache) > 256:
            for s in sorted(self._mu_cache)[:-128]:
                del self._mu_cache[s]

    def _poll(self) -> None:
        self._fit_due(self.joiner.poll(self.now_ns()))

    def _fit_due(self, frames: list[JoinedFrame]) -> None:
        """Fit the released ``frames``: every one offline; live only the newest, if not too old."""
        if self.live.enabled and len(frames) > 1:
            self.live.supersede([f.stamp_ns for f in frames[:-1]])
            frames = frames[-1:]
        for frame in frames:
            if self.live.admit(frame.stamp_ns):
                self._process(frame)

    def flush(self) -> None:
        """Fit every frame still waiting (end of stream, shutdown)."""
        for frame in self.joiner.flush():
            self._process(frame)
        self._decide_if_ready(force=True)

    # -- per frame --------------------------------------------------------------------------------
    def _frame_input(self, frame: JoinedFrame, camera: PinholeCamera) -> FrameInput:
        stamp = frame.stamp_ns
        image = bgr_from_image(frame.get("image"))
        if image.shape[:2] != (camera.height, camera.width):
            raise ValueError(
                f"image is {image.shape[1]}x{image.shape[0]} but camera_info says "
                f"{camera.width}x{camera.height}"
            )
        mask = None
        if frame.get("mask") is not None:
            m = image_to_array(frame.get("mask"))
            if m.shape[:2] != image.shape[:2]:
                raise ValueError(
                    f"mask is {m.shape[1]}x{m.shape[0]}, image {image.shape[1]}x{image.shape[0]}"
                )
            mask = np.greater(m if m.ndim == 2 else m[..., 0], 127)
        q = len(self.table.names)
        uv = np.full((q, 2), np.nan)
        conf = np.zeros(q)
        club_px = None
        for key in ("joints_2d", "club", "landmarks"):
            if frame.get(key) is None:
                continue
            kp = msg_to_keypoints(frame.get(key))
            prefix = LANDMARK_PREFIX if key == "landmarks" else ""
            for i, name in enumerate(kp.names):
                if prefix + name in self.table.names:
                    j = self.table.names.index(prefix + name)
                    uv[j], conf[j] = kp.uv[i], kp.confidence[i]
            if key == "club" and "hands" in kp.names and "club_head" in kp.names:
                club_px = np.stack([kp.get("hands")[0], kp.get("club_head")[0]])
        return FrameInput(stamp, image, mask, uv, conf, club_px, self._mu_cache.get(stamp, float("nan")))

    def _process(self, frame: JoinedFrame) -> None:
        # frames wait for the model choice only while they can be fitted at all (a camera_info came)
        if self.camera is not None and self.chooser.hold(frame):
            self._decide_if_ready()
            return
        if not self.chooser.pending:
            self._publish_stroke(frame.stamp_ns)  # fixed by parameter: said with the first frame
        self._fit(frame)

    def _fit(self, frame: JoinedFrame) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        stamp = frame.stamp_ns
        result: FrameResult | None = None
        try:
            if self.camera is None:
                raise ValueError(self.camera_error or f"no {contract.CAMERA_INFO.name} received yet")
            if self.fitter is None:
                self.fitter = self._make_fitter(self.camera)
            result = self.fitter.process(self._frame_input(frame, self.camera))
            if not np.isfinite(result.joints).all():
                raise ValueError("fit diverged (non-finite joints)")
            self.diag.status(0, "ok" if frame.complete else "fitted with missing inputs")
        except (ValueError, np.linalg.LinAlgError) as exc:
            self.failures += 1
            self.diag.invalid(stamp, f"not fitted: {exc}", level=1)
            self.get_logger().warning(f"frame {stamp} not fitted: {exc}")
            if self.fitter is not None:
                self.fitter.reset()
            result = None
        self._publish(stamp, result)
        now = time.monotonic()
        if self._wall_first is None:
            self._wall_first = now
        # the graph's throughput: the player paces on this node's output (see evaluation.pose3d)
        self.diag.set("frames_done", float(self.frames_out))
        self.diag.set("wall_span_s", now - self._wall_first)
        self.diag.set("failures", float(self.failures))
        self.diag.set("incomplete_frames", float(self.joiner.stats.released_incomplete))
        if result is not None:
            self.diag.set("cost", result.cost)
            self.diag.set("nfev", float(result.nfev))
            self.diag.set("scale", result.scale)
        self.diag.record(time.perf_counter() - t0, stamp)

    def _publish(self, stamp: int, r: FrameResult | None) -> None:
        names = self.poser.angle_names
        if r is None:
            self._pub_js.publish(
                joint_angles_to_msg(
                    JointAngles(stamp, contract.GOLFER_FRAME, names, np.full(len(names), np.nan))
                )
            )
            self.frames_out += 1
            return
        cam = contract.CAMERA_FRAME
        self._pub_js.publish(
            joint_angles_to_msg(
                JointAngles(stamp, contract.GOLFER_FRAME, names, self.poser.joint_state(r.alpha, r.mu)[1])
            )
        )
        self.frames_out += 1
        self._pub_root.publish(
            pose_to_msg(Pose(stamp, cam, r.root_position, rotation_to_quaternion(r.root_rotation)))
        )
        self._pub_j3.publish(
            points3d_to_msg(Points3D(stamp, cam, r.joints, rotation_to_quaternion(r.joint_frames)))
        )
        self._pub_markers.publish(
            markers_from_body(
                stamp, cam, r.joints, self.poser.bones, r.body.centers, r.body.rotations, r.body.radii, r.club
            )
        )
        state_names = tuple(f"alpha_{i}" for i in range(len(r.alpha))) + ("mu", "scale", "focal_px")
        self._pub_state.publish(
            scalars_to_msg(
                NamedScalars(stamp, cam, state_names, np.concatenate([r.alpha, [r.mu, r.scale, r.focal_px]]))
            )
        )
        placement = placement_of(CameraPose(r.g_rotation, r.g_position))
        self._pub_place.publish(
            scalars_to_msg(NamedScalars(stamp, cam, PLACEMENT_NAMES, np.array(placement, dtype=np.float64)))
        )
        res_names = TERMS + ("total",)
        self._pub_res.publish(
            scalars_to_msg(
                NamedScalars(stamp, cam, res_names, np.array([r.terms.get(k, 0.0) for k in res_names]))
            )
        )

def main(args: list[str] | None = None) -> int:
    return run_node(MotionOptimizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
