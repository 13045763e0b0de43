"""joint_tracker: 2-D head, knee and ankle tracks from the WSL appearance tracker.

Subscribes the camera images (``/camera/image_raw``), the foreground mask (``/golf/foreground_mask``
or ``mask_topic``, for automatic initialisation only), the background plate (``/camera/background``,
to keep static scene data out of the patches), the camera info (template focal length) and
``/golf/joints_2d_init`` (keypoints table of initial positions, the "mouse clicks"). Publishes
``/golf/joints_2d``: exactly one keypoints message per image, stamped with the image's stamp; a joint
that is lost or not initialised has NaN u/v and confidence 0; with ``report_hidden``, a joint hidden
behind another one (its patch shows the other joint, see below) has its tracked u/v and confidence 0.

Initialisation, first available wins: the ``initial_uv`` parameter, the ``init_file`` YAML file, an
init-topic message (applied to the next image; also re-initialises a running track), else the mean
address posture fitted to the mask of the same stamp
(:func:`golf_tracking.core.joints.address_init.fit_address`).
The fitted posture also says which joints are behind others at address
(:func:`golf_tracking.core.joints.address_init.hidden_at_address`, down the line: the far knee and ankle);
with ``report_hidden`` those are reported with confidence 0 while their patch still coincides with
the nearer joint's. Explicit positions carry no depth, so no joint is declared hidden then.
While waiting for a mask the node buffers up to ``max_pending`` images, each at most ``mask_wait_s``
(the node's clock); offline (``offline:=true``, lossless) an image waits for its own mask instead, so
the result never depends on timing. Images before the initialisation frame get an all-NaN message, so
the one-message-per-image rule holds; so does an image that cannot be used (unsupported encoding, size
different from the first image), reported on /diagnostics as an invalid frame.

The tracking itself is :class:`golf_tracking.core.joints.multi_joint.MultiJointTracker`; this node converts
messages, holds the initialisation logic and publishes diagnostics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import keypoints_to_msg, msg_to_intrinsics, msg_to_keypoints, stamp_to_ns
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_tracking.core.joints import address_init as joint_init
from golf_tracking.core.joints.filters import FilterBankConfig
from golf_tracking.core.joints.handed_init import fit_address_handed
from golf_tracking.core.joints.multi_joint import MultiJointTracker
from golf_tracking.core.joints.wsl_config import WSLConfig
from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame
from golf_tracking.nodes.base import STRING_ARRAY, GolfNode, declare_param, run_node
from golf_tracking.nodes.live import LiveGate


@dataclass(frozen=True)
class JointTrackerConfig:
    """Validated node settings."""

    joints: tuple[str, ...]
    initial_uv: tuple[float, ...]
    init_file: str
    auto_init: bool
    mask_topic: str
    init_min_iou: float
    offline: bool
    use_background: bool
    max_pending: int
    mask_wait_s: float
    scale_with_image: bool
    report_hidden: bool
    wsl: WSLConfig
    handedness: str = "auto"


def _read_parameters(node: GolfNode) -> JointTrackerConfig:
    """Declare the joint tracker's parameters on ``node``; returns the validated settings."""
    d = declare_param
    joints = tuple(d(node, "joints", list(contract.JOINTS_2D), "Joint names to track, in output "
                     "order (skeleton joint names)", param_type=STRING_ARRAY, read_only=True))
    if not joints or len(set(joints)) != len(joints):
        raise ValueError(f"parameter 'joints' must be unique non-empty names, got {list(joints)}")
    initial = d(node, "initial_uv", [], "Initial positions u0, v0, u1, v1, ... px in 'joints' "
                "order (empty = not given)", param_type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                read_only=True)
    initial_t = tuple(float(v) for v in initial)
    if initial_t and len(initial_t) != 2 * len(joints):
        raise ValueError(f"parameter 'initial_uv' needs {2 * len(joints)} values (u, v per joint "
                         f"of {list(joints)}), got {len(initial_t)}")
    init_file = d(node, "init_file", "", "YAML file {joints: {name: [u, v]}} of initial positions "
                  "px ('' = none)", read_only=True)
    auto = d(node, "auto_init", True, "Without explicit initial positions, fit the mean address "
             "posture to the foreground mask", read_only=True)
    mask_topic = d(node, "mask_topic", contract.FOREGROUND_MASK.name, "mono8 foreground mask "
                   "topic used by the automatic initialisation", read_only=True)
    min_iou = d(node, "init_min_iou", 0.6, "Smallest silhouette IoU accepted by the automatic "
                "initialisation", float_range=(0.0, 1.0, 0.0))
    offline = d(node, "offline", False, "Reliable image QoS (bag replay)", read_only=True)
    use_bg = d(node, "use_background", True, "Ignore patch data matching the background plate",
               read_only=True)
    pending = d(node, "max_pending", 2, "Images buffered while waiting for the mask of the "
                "initialisation frame (keep below the player's max_lead)",
                int_range=(1, 1000, 1), read_only=True)
    mask_wait = d(node, "mask_wait_s", 2.0, "Longest wait (wall time) for the mask of a buffered "
                  "image before it is published empty", float_range=(0.0, 60.0, 0.0), read_only=True)
    scale = d(node, "scale_with_image", True, "Pixel sizes below are for 480-line images; scale "
              "them by image height / 480 (patch, wavelength, margins)", read_only=True)
    # Off by default: end to end on bags/down_the_line the 3-D fit is better with the hidden
    # joints' near-leg positions than without them (MPJPE 39.7 mm vs 46.1 mm, BENCHMARKS.md).
    hidden = d(node, "report_hidden", False, "After an automatic initialisation, publish "
               "confidence 0 for joints hidden behind a nearer one at address while their patch "
               "still coincides with the nearer joint's", read_only=True)
    handedness = d(node, "handedness", "auto", "Golfer handedness of the automatic initialisation's "
                   "templates: right, left, or auto (both; core.joints.handed_init)",
                   choices=("auto", "right", "left"), read_only=True)
    wsl = node.declare_config(WSLConfig, filters=node.declare_config(FilterBankConfig))
    return JointTrackerConfig(joints, initial_t, init_file, auto, mask_topic, min_iou, offline,
                              use_bg, pending, mask_wait, scale, hidden, wsl, handedness)


def _templates(cfg: JointTrackerConfig, width: int, height: int, focal: float | None
               ) -> dict[str, list[joint_init.AddressTemplate]]:
    """The address templates of the handedness setting ('auto': both golfers'), for images of this size
    px and focal length (None = the default guess)."""
    hands = ("right", "left") if cfg.handedness == "auto" else (cfg.handedness,)
    return {hd: joint_init.address_templates(cfg.joints, width=width, height=height, focal_px=focal,
                                             handedness=hd) for hd in hands}


class JointTrackerNode(GolfNode):
    """See the module docstring."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("joint_tracker", context=context, parameter_overrides=parameter_overrides)
        c = self.cfg = _read_parameters(self)
        self.live = LiveGate(self, offline=c.offline)
        self.tracker: MultiJointTracker | None = None
        self._explicit: np.ndarray | None = None
        self._init_source = ""
        if c.initial_uv:
            self._explicit = joint_init.parse_flat(c.initial_uv, c.joints)
            self._init_source = "parameter"
        elif c.init_file:
            self._explicit = joint_init.load_yaml(c.init_file, c.joints)
            self._init_source = "file"
        else:
            self._init_source = ""
        self._templates: dict[str, list[joint_init.AddressTemplate]] | None = None
        self._focal: float | None = None
        # Image + mask by stamp until the automatic initialisation: a frame whose mask came releases
        # the older ones (overtake). Live, each waits for at most max_pending newer images / mask_wait_s;
        # offline (lossless: the foreground node answers every image) it waits for its mask, so the
        # result does not depend on machine load or on how the nodes share processes.
        self._join = FrameJoiner(JoinConfig("image", ("mask",),
                                            max_behind=None if c.offline else c.max_pending,
                                            wait_ns=None if c.offline else int(c.mask_wait_s * 1e9),
                                            max_orphans=2 * c.max_pending, overtake=True))
        self._shape: tuple[int, int] | None = None
        self._bg_pending: np.ndarray | None = None
        self._bg_applied: np.ndarray | None = None
        self.frames_published = 0
        self._pub = self.create_publisher(JointState, contract.JOINTS_2D_TOPIC.name,
                                          qos_for(contract.JOINTS_2D_TOPIC))
        self.diag.set("init_source", self._init_source or "waiting")
        self.create_subscription(Image, contract.IMAGE.name, self._on_image,
                                 qos_for(contract.IMAGE, offline=c.offline))
        self.create_subscription(JointState, contract.JOINTS_2D_INIT.name, self._on_init,
                                 qos_for(contract.JOINTS_2D_INIT))
        self.create_subscription(CameraInfo, contract.CAMERA_INFO.name, self._on_info,
                                 qos_for(contract.CAMERA_INFO))
        if c.auto_init:
            self.create_subscription(Image, c.mask_topic, self._on_mask, qos_for(contract.FOREGROUND_MASK))
            self.create_timer(0.25, self._expire_pending)
        if c.use_background:
            self.create_subscription(Image, contract.BACKGROUND.name, self._on_background,
                                     qos_for(contract.BACKGROUND))

    # -- callbacks ---------------------------------------------------------------------------------------
    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._focal = float(msg_to_intrinsics(msg).fx)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring camera info: {exc}")

    def _on_background(self, msg: Image) -> None:
        try:
            bg = bgr_from_image(msg)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring background plate: {exc}")
            return
        self._bg_pending = bg
        self._apply_background()

    def _apply_background(self) -> None:
        bg = self._bg_pending
        if bg is None or self._shape is None or self.tracker is None:
            return
        if bg.shape[:2] != self._shape:
            self.get_logger().warning(f"background {bg.shape[:2]} does not match images {self._shape}; "
                                      "not used")
        else:
            self.tracker.tracker.set_background(bg)
            self._bg_applied = bg
        self._bg_pending = None

    def _on_init(self, msg: JointState) -> None:
        try:
            kp = msg_to_keypoints(msg)
            table = {n: kp.uv[i].tolist() for i, n in enumerate(kp.names) if np.all(np.isfinite(kp.uv[i]))}
            self._explicit = joint_init.from_mapping(table, self.cfg.joints)
        except ValueError as exc:
            self.get_logger().error(f"ignoring {contract.JOINTS_2D_INIT.name} message: {exc}")
            return
        self._init_source = "topic"

    @property
    def tracking(self) -> bool:
        """True once the joints have been initialised."""
        return self.tracker is not None and self.tracker.initialized

    def _on_mask(self, msg: Image) -> None:
        if self.tracking:
            return
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            mask = image_to_array(msg)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring mask: {exc}")
            return
        if self._join.add("mask", stamp, mask, self.now_ns()):
            self._release(self._join.poll(self.now_ns()))

    def _on_image(self, msg: Image) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        stamp = stamp_to_ns(msg.header.stamp)
        if not self.live.admit(stamp):
            return  # live and behind: dropped (counted)
        frame_id = msg.header.frame_id or contract.CAMERA_FRAME
        try:
            image = bgr_from_image(msg)
        except ValueError as exc:
            self.get_logger().error(f"image {stamp}: {exc}")
            self._publish_empty(stamp, frame_id)
            self.diag.invalid(stamp, str(exc))
            return
        if self._shape is None:
            self._shape = image.shape[:2]
            self.tracker = MultiJointTracker(self.cfg.joints, self._wsl_for(self._shape[0]))
            self._apply_background()
        elif image.shape[:2] != self._shape:
            reason = f"size {image.shape[1]}x{image.shape[0]} differs from {self._shape[1]}x{self._shape[0]}"
            self.get_logger().error(f"image {stamp}: {reason}")
            self._publish_empty(stamp, frame_id)
            self.diag.invalid(stamp, reason)
            return
        if self._explicit is not None:
            self._initialize(image, self._explicit, stamp, frame_id, self._init_source, 1.0)
            self._explicit = None
        elif self.tracking:
            self._track(image, stamp, frame_id)
        elif self.cfg.auto_init and self.count_publishers(self.cfg.mask_topic) == 0:
            self._publish_empty(stamp, frame_id)  # nobody makes masks: waiting would stall the graph
        elif self.cfg.auto_init:
            if self._join.add("image", stamp, (image, frame_id), self.now_ns()):
                self._release(self._join.poll(self.now_ns()))
            else:  # older than a frame already settled
                self._publish_empty(stamp, frame_id)
        else:
            self._publish_empty(stamp, frame_id)
        self.diag.record(time.perf_counter() - t0, stamp)

    def _wsl_for(self, height: int) -> WSLConfig:
        """The tracker settings for images ``height`` px tall (see ``scale_with_image``)."""
        w = self.cfg.wsl
        if not self.cfg.scale_with_image or height == 480:
            return w
        s = height / 480.0
        r = max(int(round(w.patch_radius_px * s)), 2 << (w.n_levels - 1), 4)
        lam = min(max(w.filters.wavelength_px * s, 4.0), 64.0)
        return replace(w, patch_radius_px=r, filters=replace(w.filters, wavelength_px=lam),
                       search_margin_px=int(round(w.search_margin_px * s)),
                       reacquire_radius_px=max(int(round(w.reacquire_radius_px * s)), 1))

    def _expire_pending(self) -> None:
        """Images whose mask has not come within ``mask_wait_s`` get their empty message."""
        self._release(self._join.poll(self.now_ns()))

    def _release(self, frames: list[JoinedFrame]) -> None:
        """Settle released frames in stamp order: one with its mask tries the automatic
        initialisation, the others get their empty message; once initialised, every later image
        (released or still waiting) is tracked."""
        for i, f in enumerate(frames):
            image, frame_id = f.get("image")
            if f.get("mask") is None or self.tracking:
                self._publish_empty(f.stamp_ns, frame_id)
                continue
            self._try_auto_init(image, f.get("mask"), f.stamp_ns, frame_id)
            if self.tracking:
                for later in frames[i + 1:] + self._join.flush():
                    later_image, later_id = later.get("image")
                    self._track(later_image, later.stamp_ns, later_id)
                return

    # -- work --------------------------------------------------------------------------------------------
    def _publish(self, stamp: int, frame_id: str, uv: np.ndarray, conf: np.ndarray) -> None:
        kp = Keypoints(stamp, frame_id, self.cfg.joints, uv, conf)
        self._pub.publish(keypoints_to_msg(kp))
        self.frames_published += 1

    def _publish_empty(self, stamp: int, frame_id: str) -> None:
        n = len(self.cfg.joints)
        self._publish(stamp, frame_id, np.full((n, 2), np.nan), np.zeros(n))

    def _initialize(self, image: np.ndarray, uv: np.ndarray, stamp: int, frame_id: str, source: str,
                    confidence: float, hidden: np.ndarray | None = None) -> None:
        assert self.tracker is not None  # created with the first image
        try:
            self.tracker.initialize(image, uv, hidden)
        except ValueError as exc:
            self.get_logger().error(f"initialisation ({source}) rejected: {exc}")
            # a rejected start may have written part of the patch state: start the next one afresh
            self.tracker = MultiJointTracker(self.cfg.joints, self.tracker.config)
            if self._bg_applied is not None:
                self._bg_pending = self._bg_applied
                self._apply_background()
            self._publish_empty(stamp, frame_id)
            return
        given = np.all(np.isfinite(uv), axis=1)
        seen = given & ~self.tracker.occluded(uv)
        self._publish(stamp, frame_id, np.where(given[:, None], uv, np.nan),
                      np.where(seen, confidence, 0.0))
        self.diag.set("init_source", source)
        self.diag.set("init_stamp_ns", str(stamp))
        self.get_logger().info(f"joints initialised from {source} at stamp {stamp}")

    def _track(self, image: np.ndarray, stamp: int, frame_id: str) -> None:
        """Track one image; a tracker that cannot (not initialised, a bad frame) gives an invalid
        (all-NaN, confidence 0) message for this image instead of stopping the node."""
        if self.tracker is None or not self.tracking:
            self._publish_empty(stamp, frame_id)
            return
        try:
            obs = self.tracker.step(image)
        except (ValueError, RuntimeError) as exc:
            self.get_logger().error(f"image {stamp} not tracked: {exc}")
            self.diag.status(2, f"image not tracked: {exc}")
            self._publish_empty(stamp, frame_id)
            return
        self._publish(stamp, frame_id, obs.uv, obs.confidence)
        self.diag.set("lost_joints", float(obs.lost.sum()))
        self.diag.set("occluded_joints", float(obs.occluded.sum()))
        self.diag.set("mean_confidence", float(obs.confidence.mean()))

    def _try_auto_init(self, image: np.ndarray, mask: np.ndarray, stamp: int, frame_id: str) -> None:
        try:
            if self._templates is None:
                self._templates = _templates(self.cfg, image.shape[1], image.shape[0], self._focal)
            handed = fit_address_handed(mask, self._templates)
            fit = handed.fit
            self.diag.set("init_handedness", handed.handedness)
        except (ValueError, FileNotFoundError) as exc:
            self.get_logger().warning(f"automatic initialisation at {stamp} failed: {exc}")
            fit = None
        if fit is None or fit.iou < self.cfg.init_min_iou:
            if fit is not None:
                self.get_logger().warning(f"address fit at {stamp} too poor (IoU {fit.iou:.2f})")
            self._publish_empty(stamp, frame_id)
            return
        assert self.tracker is not None
        hidden = joint_init.hidden_at_address(fit.uv, fit.depth, self.tracker.shared_radius_px)
        self._initialize(image, fit.uv, stamp, frame_id, f"address fit (azimuth {fit.azimuth_deg:g} deg)",
                         fit.iou, hidden if self.cfg.report_hidden else None)
        self.diag.set("hidden_at_init", ",".join(n for n, h in zip(self.cfg.joints, hidden) if h) or "none")
        self.diag.set("init_iou", fit.iou)

    def flush(self) -> None:
        """Whatever is still waiting for a mask gets its (empty) message: one per image, always."""
        for f in self._join.flush():
            self._publish_empty(f.stamp_ns, f.get("image")[1])


def main(args: list[str] | None = None) -> int:
    return run_node(JointTrackerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
