"""Synthetic golf swing videos with exact ground truth, from any supported mocap file.

A mocap swing (:func:`golf_tracking.core.mocap.swings.load_swing`, golfer frame) is cropped around the swing
(address - ``margin`` to finish + ``margin`` by default), resampled to the video rate (root position
linearly, rotations by slerp), scaled to the requested body size, dressed in ellipsoids with a club in the
hands (:mod:`golf_tracking.core.model.body`), optionally re-timed between its key postures (``tempo``,
``downswing_s``: the same poses at another speed, e.g. tour speed, see
:class:`~golf_tracking.core.model.timewarp.TimeWarp`), and rendered through a pinhole camera
(:mod:`golf_tracking.core.geometry.render`) over a seeded outdoor scene
(:mod:`golf_tracking.core.synth.scene`).

What the tracker is told and what it is not: the camera's *true* focal length goes to the ground truth;
the nominal intrinsics (:attr:`Synthesizer.nominal_camera`, written to ``/camera/camera_info``) carry a
focal length off by ``focal_error`` (default +5 %), and the body scale is never written outside the
ground truth.

Frames, units: 3-D ground truth in ``camera_optical`` (m), joint angles in the ``golfer`` frame (rad),
pixels with the pixel-centre origin, stamps int ns from :data:`STAMP_BASE_NS`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.camera import CameraPose, PinholeCamera, standard_view, view_azimuth
from golf_tracking.core.geometry.render import ClubPose, Ellipsoids, Lighting, Renderer
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.keyposes import KEY_POSTURES
from golf_tracking.core.mocap.proportions import leg_length, standing_height, with_proportions
from golf_tracking.core.mocap.skeleton import (
    JOINT_INDEX,
    JOINT_NAMES,
    Skeleton,
    forward_kinematics,
    mirror_clip,
)
from golf_tracking.core.mocap.swings import Swing, load_swing
from golf_tracking.core.model.body import ClubModel, body_model, club_points, ellipsoids
from golf_tracking.core.model.motion_model import MotionModel, load_default_model
from golf_tracking.core.model.timewarp import SwingTiming, TimeWarp, mean_key_times, mu_of_frames
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.sampling import ClipSampler, fill_gaps, sample_clip
from golf_tracking.core.synth.scene import SUN_DIRECTION, Scene, SceneConfig, golfer_appearance

__all__ = [
    "STAMP_BASE_NS",
    "SWING_SPEEDS",
    "ClipSampler",
    "FrameGeometry",
    "SynthConfig",
    "SynthFrame",
    "SynthResult",
    "Synthesizer",
    "parse_range",
    "parse_size",
    "sample_clip",
    "synthesize",
]

#: Stamp of the first video frame, ns (a fixed date so that rebuilt bags hold identical messages).
STAMP_BASE_NS = 1_700_000_000_000_000_000

#: Named swing speeds as :class:`SynthConfig` re-timing fields: ``native`` (the mocap's own timing; CMU
#: subject 64 swings at practice speed, tempo 1.5-1.9, downswing 0.45-0.53 s) and ``real`` (tour speed:
#: tempo 3, downswing 0.28 s, 8-9 frames from top to impact at 30 fps).
SWING_SPEEDS: dict[str, dict[str, Any]] = {"native": {}, "real": {"tempo": 3.0, "downswing_s": 0.28}}


@dataclass(frozen=True)
class SynthConfig:
    """Everything that defines a synthetic video (all validated).

    view: 'face-on', 'down-the-line' or an azimuth in degrees (see :mod:`golf_tracking.core.geometry.camera`).
    fps: video rate, Hz. width, height: px. focal: TRUE focal length, px (None: 0.94 * width).
    focal_error: relative error of the nominal focal written to CameraInfo (true * (1 + focal_error)).
    body_scale: golfer size relative to the mocap performer (skeleton, body and root path scale
        together; the club keeps its length).
    golfer_height: standing height, m (:func:`~golf_tracking.core.mocap.proportions.standing_height`
        of the rendered skeleton), or None; when given it sets the body scale and ``body_scale`` is
        ignored.
    proportions: ((segment, length factor), ...) of the build (segments of
        :data:`~golf_tracking.core.mocap.proportions.SEGMENTS`; () = the performer's own). The root
        path scales with the legs and the feet stay on the ground at address.
    seed: scene, texture and noise seed. noise: sensor noise std, grey levels.
    distance: camera distance from the aim point, m (horizontal). camera_height: m.
    aim_height: height of the aim point above the ground, m (scaled with the golfer).
    tilt: pitch of the optical axis above the horizontal, degrees (positive = up), or None: the axis
        goes through the aim point (see :func:`~golf_tracking.core.geometry.camera.standard_view`).
    margin: s of video before address and after finish (default crop).
    frames_range: (start, stop) mocap frames to render instead of the default crop.
    exposure: shutter time, s (motion blur of the club; clamped to the frame interval). Bright
        daylight gives short shutters: 1/250 s (the default, a phone outdoors at 30 fps) blurs a driver
        head at impact over ~0.2 m at 50 m/s; indoors 1/60..1/30 s.
    tempo, downswing_s, follow_s: re-time the swing between its key postures (None: the source's own
        timing): backswing / downswing duration ratio, top -> impact duration (s), impact -> finish
        duration (s; None scales it like the backswing). Tour full swings: tempo ~3, downswing
        0.25..0.3 s. The margins before address and after finish keep the source's speed. Not with
        ``frames_range``.
    max_subframes: cap on club sub-frame samples per frame.
    drift, distractors: scene non-stationarity (see :class:`~golf_tracking.core.synth.scene.SceneConfig`).
    handedness: 'right' or 'left' (a right-handed capture is mirrored, and vice versa).
    """

    view: str | float = "face-on"
    fps: float = 30.0
    width: int = 640
    height: int = 480
    focal: float | None = None
    focal_error: float = 0.05
    body_scale: float = 1.0
    golfer_height: float | None = None
    proportions: tuple[tuple[str, float], ...] = ()
    seed: int = 0
    noise: float = 2.0
    distance: float = 4.0
    camera_height: float = 1.1
    aim_height: float = 1.1
    tilt: float | None = None
    margin: float = 0.3
    frames_range: tuple[int, int] | None = None
    exposure: float = 0.004
    max_subframes: int = 21
    drift: float = 0.04
    distractors: bool = True
    handedness: str = "right"
    tempo: float | None = None
    downswing_s: float | None = None
    follow_s: float | None = None

    def __post_init__(self) -> None:
        view_azimuth(self.view)  # raises for unknown views
        if self.handedness not in ("right", "left"):
            raise SynthError(f"handedness must be 'right' or 'left', got {self.handedness!r}")
        if not (math.isfinite(self.fps) and 1.0 <= self.fps <= 1000.0):
            raise SynthError(f"fps must be in [1, 1000], got {self.fps}")
        if not (16 <= self.width <= 8192 and 16 <= self.height <= 8192):
            raise SynthError(
                f"image size must be between 16 and 8192 px per side, got {self.width}x{self.height}"
            )
        if self.focal is not None and not (math.isfinite(self.focal) and self.focal > 0):
            raise SynthError(f"focal length must be positive, got {self.focal}")
        if not (math.isfinite(self.focal_error) and -0.5 < self.focal_error < 0.5):
            raise SynthError(f"focal_error must be in (-0.5, 0.5), got {self.focal_error}")
        if not (math.isfinite(self.body_scale) and 0.5 <= self.body_scale <= 1.5):
            raise SynthError(f"body scale must be in [0.5, 1.5], got {self.body_scale}")
        if self.golfer_height is not None and not (
            math.isfinite(self.golfer_height) and 1.0 <= self.golfer_height <= 2.3
        ):
            raise SynthError(f"golfer height must be in [1.0, 2.3] m, got {self.golfer_height}")
        try:
            with_proportions(Skeleton(), dict(self.proportions))
        except MocapError as exc:
            raise SynthError(str(exc)) from None
        if not (self.distance > 0.5 and math.isfinite(self.distance)):
            raise SynthError(f"camera distance must be > 0.5 m, got {self.distance}")
        if not (math.isfinite(self.camera_height) and 0.1 <= self.camera_height <= 5.0):
            raise SynthError(f"camera height must be in [0.1, 5] m, got {self.camera_height}")
        if self.tilt is not None and not (math.isfinite(self.tilt) and -45.0 <= self.tilt <= 45.0):
            raise SynthError(f"camera tilt must be in [-45, 45] degrees, got {self.tilt}")
        if not (0.0 <= self.margin <= 5.0):
            raise SynthError(f"margin must be in [0, 5] s, got {self.margin}")
        if self.frames_range is not None:
            a, b = self.frames_range
            if not (0 <= a < b):
                raise SynthError(f"frames range must be 0 <= start < stop, got {a}:{b}")
        if not (0.0 <= self.exposure <= 1.0):
            raise SynthError(f"exposure must be in [0, 1] s, got {self.exposure}")
        if not (1 <= self.max_subframes <= 101):
            raise SynthError(f"max_subframes must be in [1, 101], got {self.max_subframes}")
        SceneConfig(seed=self.seed, noise=self.noise, drift=self.drift)  # validates noise / drift
        if self.retimed and self.frames_range is not None:
            raise SynthError(
                "re-timing (tempo, downswing_s, follow_s) needs the default crop, not frames_range"
            )
        for name, lo, hi in (("tempo", 0.2, 10.0), ("downswing_s", 0.05, 5.0), ("follow_s", 0.05, 5.0)):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and lo <= v <= hi):
                raise SynthError(f"{name} must be in [{lo}, {hi}], got {v}")

    @property
    def retimed(self) -> bool:
        """True when the swing is played at another speed than the source's."""
        return self.tempo is not None or self.downswing_s is not None or self.follow_s is not None

    @property
    def true_focal(self) -> float:
        return float(self.focal) if self.focal is not None else 0.94 * self.width


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' -> (W, H); raises SynthError naming the bad string."""
    parts = text.lower().split("x")
    try:
        if len(parts) != 2:
            raise ValueError
        w, h = int(parts[0]), int(parts[1])
    except ValueError:
        raise SynthError(f"bad size {text!r}: expected WIDTHxHEIGHT, e.g. 640x480") from None
    if w < 16 or h < 16 or w > 8192 or h > 8192:
        raise SynthError(f"bad size {text!r}: each side must be 16..8192 px")
    return w, h


def parse_range(text: str) -> tuple[int, int]:
    """'START:STOP' (mocap frames, stop exclusive) -> (start, stop); raises SynthError."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = int(parts[0]), int(parts[1])
    except ValueError:
        raise SynthError(
            f"bad frames range {text!r}: expected START:STOP mocap frames, e.g. 60:320"
        ) from None
    if not 0 <= a < b:
        raise SynthError(f"bad frames range {text!r}: need 0 <= START < STOP")
    return a, b


def _shipped_model(kind: str, handedness: str) -> MotionModel | None:
    """The shipped motion model for ``kind`` (its key times define what the tracker's mu means, and it
    carries the measured per-phase club direction); None when it is not built."""
    try:
        return load_default_model(kind, handedness)
    except (OSError, ValueError, KeyError):
        return None


# -- body and appearance ---------------------------------------------------------------------------

# -- ground truth containers ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SynthFrame:
    """One rendered frame and its ground truth.

    index: frame number; stamp_ns: int ns; time: s since the first frame.
    image: (H, W, 3) uint8 BGR. mask: (H, W) bool silhouette (golfer + club).
    joints_cam: (J, 3) m camera frame; joint_frames_cam: (J, 3, 3) bone frames (columns = axes) in the
    camera frame; joints_px: (J, 2) px (NaN behind the camera); joints_visible: (J,) bool in front.
    joint_rotations: (J, 3, 3) local joint rotations (golfer-frame skeleton, row 0 identity).
    root_rotation_world: (3, 3) pelvis orientation in the golfer frame; root_position_world (3,) m.
    club_cam: (2, 3) m (grip = 'hands', head = 'club_head') camera frame; club_px: (2, 2) px.
    mu: normalised swing time in [0, 1] (piecewise linear between the key postures' model times).
    """

    index: int
    stamp_ns: int
    time: float
    image: NDArray[np.uint8]
    mask: NDArray[np.bool_]
    joints_cam: FloatArray
    joint_frames_cam: FloatArray
    joints_px: FloatArray
    joints_visible: NDArray[np.bool_]
    joint_rotations: FloatArray
    root_position_world: FloatArray
    root_rotation_world: FloatArray
    club_cam: FloatArray
    club_px: FloatArray
    mu: float


@dataclass(frozen=True, eq=False)
class FrameGeometry:
    """What is rendered at one instant: camera-frame ``ellipsoids`` and ``club`` (with its blur
    sub-frames), plus the golfer-frame pose (joints (J,3), frames (J,3,3), local joint rotations
    (J,3,3), root position (3,) and rotation (3,3)) and the frame-instant club (2,3) in the camera frame."""

    ellipsoids: Ellipsoids
    club: ClubPose
    joints_world: FloatArray
    frames_world: FloatArray
    joint_rotations: FloatArray
    root_position_world: FloatArray
    root_rotation_world: FloatArray
    club_cam: FloatArray


@dataclass(frozen=True, eq=False)
class SynthResult:
    """A whole synthetic video held in memory (:func:`synthesize`)."""

    config: SynthConfig
    camera: PinholeCamera
    nominal_camera: PinholeCamera
    pose: CameraPose
    background: NDArray[np.uint8]
    frames: list[SynthFrame]
    phase_frames: dict[str, int]
    phase_stamps_ns: dict[str, int]
    source: str
    joint_names: tuple[str, ...] = field(default=JOINT_NAMES)


class Synthesizer:
    """Streaming generator of a synthetic swing video (frames are rendered on demand).

    ``swing``: a :class:`~golf_tracking.core.mocap.swings.Swing` or a mocap file path.

    Video time (s from the first frame) maps to source (mocap) time through :meth:`source_time`: a shift
    by :attr:`t_start`, or the re-timing :attr:`warp` when the config asks for another tempo or
    downswing. :attr:`source_timing` and :attr:`timing` are the key postures' phase durations in the
    source and in the video.
    """

    def __init__(self, swing: Swing | str | Path, config: SynthConfig | None = None) -> None:
        self.config = cfg = config if config is not None else SynthConfig()
        if not isinstance(swing, Swing):
            path = Path(swing)
            if not path.is_file():
                raise FileNotFoundError(f"mocap file not found: {path}")
            swing = load_swing(path)
        if swing.clip.handedness != cfg.handedness:
            # the mirror-image golfer (world reflected x -> -x; still faces -y)
            swing = Swing(mirror_clip(swing.clip), swing.keys, swing.kind)
        self.swing = swing
        clip = swing.clip
        self.source = clip.source
        keys = swing.keys.as_array()
        self.source_timing = SwingTiming.of_keys(swing.keys, clip.frame_rate)
        self.timing = self.source_timing
        self.warp: TimeWarp | None = None
        if cfg.retimed:
            key_s = keys / clip.frame_rate
            before = min(cfg.margin, float(key_s[0]))
            after = max(0.0, min(cfg.margin, (clip.num_frames - 1) / clip.frame_rate - float(key_s[3])))
            try:
                self.timing = self.source_timing.retimed(cfg.tempo, cfg.downswing_s, cfg.follow_s)
            except ValueError as exc:
                raise SynthError(str(exc)) from None
            self.warp = TimeWarp.between_keys(key_s, self.timing, before, after)
            t_start = float(key_s[0]) - before
            span = float(self.warp.new_knots[-1])
            key_t = self.warp.new_knots[int(before > 0.0):][:4]
        elif cfg.frames_range is not None:
            a, b = cfg.frames_range
            if b > clip.num_frames:
                raise SynthError(f"frames range {a}:{b} is outside the mocap clip ({clip.num_frames} frames)")
            t_start, t_stop = a / clip.frame_rate, (b - 1) / clip.frame_rate
        else:
            t_start = max(0.0, keys[0] / clip.frame_rate - cfg.margin)
            t_stop = min((clip.num_frames - 1) / clip.frame_rate, keys[3] / clip.frame_rate + cfg.margin)
        if self.warp is None:
            span = t_stop - t_start
            key_t = keys / clip.frame_rate - t_start
        n = int(math.floor(span * cfg.fps + 1e-9)) + 1
        if n < 2:
            raise SynthError(f"the selected mocap span gives fewer than 2 video frames at {cfg.fps} fps")
        self.num_frames = n
        self.t_start = t_start
        self.times = np.arange(n) / cfg.fps  # video time, s from the first frame
        self.stamps_ns = STAMP_BASE_NS + np.round(self.times * 1e9).astype(np.int64)
        # key postures (video time key_t, s) -> nearest video frame (dropped when outside the span)
        self.phase_frames: dict[str, int] = {}
        for name, kt in zip(KEY_POSTURES, key_t, strict=True):
            k = int(round(kt * cfg.fps))
            if 0 <= k < n:
                self.phase_frames[name] = k
        self.phase_stamps_ns = {k: int(self.stamps_ns[v]) for k, v in self.phase_frames.items()}
        model = _shipped_model(swing.kind, clip.handedness)
        # without a built model: the swing's own key times and the default (address) club direction
        self.key_times = (
            np.asarray(model.key_times, dtype=np.float64)
            if model is not None
            else mean_key_times([swing.keys])
        )
        self._sampler = ClipSampler(clip)
        self._measured_club = fill_gaps(clip.club) if clip.club is not None else None
        # build: the performer's segments re-proportioned, then scaled about the golfer-frame origin
        # on the ground (to the standing height when given)
        build = with_proportions(clip.skeleton, dict(cfg.proportions))
        self.body_scale = (
            cfg.golfer_height / standing_height(build) if cfg.golfer_height is not None else cfg.body_scale
        )
        self.skeleton = build.scaled(self.body_scale)
        self.golfer_height = standing_height(self.skeleton)
        self._root_scale = self.body_scale * leg_length(build) / leg_length(clip.skeleton)
        self._root_shift = np.zeros(3)
        if cfg.proportions:
            self._root_shift = self._ground_shift(float(keys[0]) / clip.frame_rate)
        # cameras
        self.camera = PinholeCamera.centered(cfg.width, cfg.height, cfg.true_focal)
        self.nominal_camera = self.camera.scaled_focal(1.0 + cfg.focal_error)
        self.pose = standard_view(
            cfg.view,
            cfg.distance,
            cfg.camera_height,
            (0.0, 0.0, cfg.aim_height * self.body_scale),
            tilt_deg=cfg.tilt,
        )
        self.scene = Scene(
            self.camera,
            self.pose,
            SceneConfig(seed=cfg.seed, noise=cfg.noise, drift=cfg.drift, distractors=cfg.distractors),
        )
        self.renderer = Renderer(
            self.camera, Lighting(direction=tuple(self.pose.rotation @ SUN_DIRECTION)), seed=cfg.seed
        )
        self.body = body_model(self.skeleton)
        if model is not None:
            self.club = model.club()
        else:
            self.club = ClubModel() if clip.handedness == "right" else ClubModel().mirrored()
        self.part_names = self.body.names
        self.appearance = golfer_appearance(self.part_names, cfg.seed)

    @property
    def background(self) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 BGR clean plate."""
        return self.scene.plate

    def mu_at(self, video_time: FloatArray | float) -> FloatArray:
        """Normalised swing time in [0, 1] at video times: the inverse time warp
        (:func:`golf_tracking.core.model.timewarp.mu_of_frames`) with the shipped model's key times (the
        swing's own mean key times when no model is available); clamped outside address..finish."""
        frames = self.source_time(video_time) * self.swing.clip.frame_rate
        return mu_of_frames(self.swing.keys, self.key_times, frames)

    def source_time(self, video_time: FloatArray | float) -> FloatArray:
        """Source (mocap) time, s from the clip's first frame, of video times (...,) s."""
        if self.warp is None:
            return self.t_start + np.asarray(video_time, dtype=np.float64)
        return self.warp(video_time)

    def _club_at(self, video_times: FloatArray, positions: FloatArray) -> FloatArray:
        """(N, 2, 3) grip and head, golfer frame: the measured club of a C3D capture when the clip has
        one (linearly interpolated; the grip follows the body scale), else the club model on the hands."""
        measured = self._measured_club
        if measured is None:
            return club_points(self.club, positions, self.mu_at(video_times))
        clip = self.swing.clip
        f = np.clip(self.source_time(video_times) * clip.frame_rate, 0.0, clip.num_frames - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), max(clip.num_frames - 2, 0))
        i1 = np.minimum(i0 + 1, clip.num_frames - 1)
        a = (f - i0)[:, None, None]
        club = measured[i0] * (1 - a) + measured[i1] * a
        # the grip moves with the (scaled) body; the club keeps its length and direction
        if not self.config.proportions:
            shift = club[:, :1] * (self.body_scale - 1.0)
        else:  # the grip moves with the lead hand of the new build
            pos, rr, jr = self._sampler(self.source_time(video_times))
            hand = JOINT_INDEX["left_hand" if self.swing.clip.handedness == "right" else "right_hand"]
            orig = forward_kinematics(clip.skeleton, pos, rr, jr)[0][:, hand]
            shift = (positions[:, hand] - orig)[:, None]
        return np.asarray(club + shift)

    def _world_pose(
        self, video_times: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Scaled pose at video times: root pos (N,3), root rot (N,3,3), joint rots (N,J,3,3),
        joint positions (N,J,3), joint frames (N,J,3,3), golfer frame."""
        pos, rr, jr = self._sampler(self.source_time(video_times))
        pos = pos * self._root_scale + self._root_shift
        p, fr = forward_kinematics(self.skeleton, pos, rr, jr)
        return pos, rr, jr, p, fr

    def world_points(self) -> FloatArray:
        """(N, J + 2, 3) float64 m, golfer frame: every video frame's joints, then grip and club head."""
        _, _, _, pw, _ = self._world_pose(self.times)
        return np.concatenate([pw, self._club_at(self.times, pw)], axis=1)

    def framing_margin(self) -> float:
        """Smallest distance (px) from any joint, grip or club head of the video to the image border
        (negative: some point leaves the image or is behind the camera)."""
        uv = self.camera.project(self.pose.world_to_camera(self.world_points())).reshape(-1, 2)
        if not np.isfinite(uv).all():
            return -math.inf
        w, h = self.camera.size
        return float(min(uv.min(), w - 1 - uv[:, 0].max(), h - 1 - uv[:, 1].max()))

    def _ground_shift(self, address_s: float) -> FloatArray:
        """(3,) m root shift that keeps the golfer frame's definition for the new build: at address
        (source time ``address_s``) the ankles' midpoint over the origin and the lowest toe tip on the
        ground, where the scaled performer has them."""
        pos, rr, jr = self._sampler(np.array([address_s]))

        def anchor(skeleton: Skeleton, root: FloatArray) -> FloatArray:
            p = forward_kinematics(skeleton, root, rr, jr)[0][0]
            ankles = 0.5 * (p[JOINT_INDEX["left_ankle"]] + p[JOINT_INDEX["right_ankle"]])
            toes = min(p[JOINT_INDEX["left_toe_tip"], 2], p[JOINT_INDEX["right_toe_tip"], 2])
            return np.array([ankles[0], ankles[1], toes])

        target = anchor(self.swing.clip.skeleton, pos) * self.body_scale
        return np.asarray(target - anchor(self.skeleton, pos * self._root_scale))

    def geometry(self, t: float) -> FrameGeometry:
        """Camera-frame body and club of video time ``t`` (s), with the club's motion-blur sub-frames
        spread over the exposure (as many as keep the head's steps near 3 px, odd, capped)."""
        cfg = self.config
        cam, pose = self.camera, self.pose
        exposure = min(cfg.exposure, 1.0 / cfg.fps)
        probe = np.array([t - exposure / 2, t, t + exposure / 2])
        _, _, _, pp, _ = self._world_pose(probe)
        head_px = cam.project(pose.world_to_camera(self._club_at(probe, pp)[:, 1]))
        sweep = float(np.nan_to_num(np.linalg.norm(head_px[2] - head_px[0]), nan=0.0))
        s = int(min(cfg.max_subframes, max(1, math.ceil(sweep / 3.0))))
        s += 1 - s % 2  # odd, so that the middle sub-frame is the frame instant
        sub_t = t + (np.linspace(-0.5, 0.5, s) * exposure if s > 1 else np.zeros(1))
        all_t = np.concatenate([[t], sub_t])
        root_p, root_r, jrot, pw, fw = self._world_pose(all_t)
        club_c = pose.world_to_camera(self._club_at(all_t, pw))  # (1+S, 2, 3)
        centers, rots, radii = ellipsoids(self.body, pw[0], fw[0])
        return FrameGeometry(
            ellipsoids=Ellipsoids(pose.world_to_camera(centers), pose.rotate_to_camera(rots), radii),
            club=ClubPose(club_c[1:, 0], club_c[1:, 1], shaft_radius=0.007 * self.body_scale),
            joints_world=pw[0],
            frames_world=fw[0],
            joint_rotations=jrot[0],
            root_position_world=root_p[0],
            root_rotation_world=root_r[0],
            club_cam=club_c[0],
        )

    def frames(self) -> Iterator[SynthFrame]:
        """Render the frames in order."""
        cam, pose = self.camera, self.pose
        for k in range(self.num_frames):
            t = float(self.times[k])
            g = self.geometry(t)
            bg = self.scene.background(t)
            res = self.renderer.render(g.ellipsoids, self.appearance, bg, g.club)
            image = self.scene.finish(res.image, t)
            jc = pose.world_to_camera(g.joints_world)
            uv, _, vis = cam.project_with_depth(jc)
            yield SynthFrame(
                index=k,
                stamp_ns=int(self.stamps_ns[k]),
                time=t,
                image=image,
                mask=res.mask,
                joints_cam=jc,
                joint_frames_cam=pose.rotate_to_camera(g.frames_world),
                joints_px=uv,
                joints_visible=vis,
                joint_rotations=g.joint_rotations,
                root_position_world=g.root_position_world,
                root_rotation_world=g.root_rotation_world,
                club_cam=g.club_cam,
                club_px=cam.project(g.club_cam),
                mu=float(self.mu_at(t)),
            )


def synthesize(
    swing: Swing | str | Path, config: SynthConfig | None = None, **overrides: object
) -> SynthResult:
    """Render a whole synthetic video in memory. ``overrides`` replace fields of ``config``
    (e.g. ``synthesize(path, fps=60, width=320, height=240, body_scale=0.9)``)."""
    cfg = config if config is not None else SynthConfig()
    if overrides:
        cfg = replace(cfg, **overrides)  # type: ignore[arg-type]  # replace checks the field names
    syn = Synthesizer(swing, cfg)
    return SynthResult(
        cfg,
        syn.camera,
        syn.nominal_camera,
        syn.pose,
        syn.background,
        list(syn.frames()),
        dict(syn.phase_frames),
        dict(syn.phase_stamps_ns),
        syn.source,
    )
