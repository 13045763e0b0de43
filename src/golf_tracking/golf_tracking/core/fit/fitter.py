"""The sliding-window motion fit: frame in, fitted pose out (core of the motion_optimizer node).

For each new frame t the window holds frames t-f+1..t. The window state (see
:mod:`golf_tracking.core.fit.window`) is warm-started from the previous fits (the new frame by
constant-velocity extrapolation, mu_t from the club tracker's mu_init when there is one), the objective of
:mod:`golf_tracking.core.fit.objective` is built and minimised (:mod:`golf_tracking.core.fit.solver`), and the
newest frame's fit is returned; older frames of the window are refined too, which improves the warm start
and the priors of the next window (their published results are not revised).

Initialisation without clicks: alpha = 0, mu from mu_init (else ``default_mu``), the root distance from
the silhouette's height and the camera focal length, its image position from the silhouette's centre,
and its orientation chosen among ``init_yaws`` candidates about the vertical by the lowest fitted cost of
the first frame. ``root_override`` replaces the silhouette guess (and the yaw search) when given.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.correspondences import MatchConfig, match_points, to_gray
from golf_tracking.core.fit.objective import (
    TERMS,
    BodyBatch,
    ObjectiveWeights,
    ObservationTable,
    Poser,
    PriorContext,
    WindowObjective,
)
from golf_tracking.core.fit.solver import SolverConfig, solve
from golf_tracking.core.fit.window import (
    FrameEstimate,
    FrameObservation,
    History,
    StateLayout,
    cross,
)
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.so3 import exp_so3, log_so3
from golf_tracking.core.mocap.skeleton import ARTICULATED_INDEX, BONES, JOINT_INDEX
from golf_tracking.core.model.body import body_model
from golf_tracking.core.model.motion_model import (
    ROOT_POSITION_SCALE,
    SAMPLE_DIM,
    MotionModel,
    load_default_model,
)
from golf_tracking.core.model.urdf import URDF_JOINT_NAMES, rotations_to_joint_angles

#: Camera-from-golfer rotation of a level face-on camera (looking along golfer +y); a camera at azimuth
#: theta (see core.geometry.camera: 90 deg = down-the-line) is ``_LEVEL_FACE_ON @ Rz(theta)``.
_LEVEL_FACE_ON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _main_silhouette(
    mask: NDArray[np.bool_], min_fraction: float, opening_px: int
) -> tuple[NDArray[np.bool_], tuple[int, int]]:
    """The body part of a foreground mask: thin structures (the club shaft, whether the club tracker
    found it or not) removed by a morphological opening with an ``opening_px`` square, then connected
    components smaller than ``min_fraction`` of the largest (distractors, the club head) dropped.

    Returns the body mask over a region of the image (everything outside it is background) and the
    region's top-left pixel (row, column)."""
    full = np.asarray(mask, dtype=np.uint8)
    # Work on the foreground's bounding box plus a margin wider than the opening: the opening and the
    # component labelling are then exactly those of the whole image, at a fraction of the pixels.
    x, y, w, h = cv2.boundingRect(full)
    if w == 0 or h == 0:
        return np.zeros((0, 0), dtype=bool), (0, 0)
    pad = max(opening_px, 1) + 1
    v0, v1 = max(y - pad, 0), min(y + h + pad, full.shape[0])
    u0, u1 = max(x - pad, 0), min(x + w + pad, full.shape[1])
    roi = np.ascontiguousarray(full[v0:v1, u0:u1])
    return _main_silhouette_roi(roi, min_fraction, opening_px), (v0, u0)


def _main_silhouette_roi(m8: NDArray[np.uint8], min_fraction: float, opening_px: int) -> NDArray[np.bool_]:
    if opening_px > 1:
        m8 = np.asarray(
            cv2.morphologyEx(m8, cv2.MORPH_OPEN, np.ones((opening_px, opening_px), np.uint8)), dtype=np.uint8
        )
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m8, connectivity=8)
    mask = m8.astype(bool)
    if n <= 2 or min_fraction <= 0:
        return mask
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.concatenate([[False], areas >= min_fraction * areas.max()])
    return np.asarray(keep[labels])


def _rot_z(yaw: float) -> FloatArray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class ModelPoser:
    """The PCA motion model dressed in the ellipsoid body, placed in the camera by G (a :class:`Poser`).

    alpha is *whitened*: ``alpha_i`` weighs component i by its standard deviation over the training
    swings, so alpha ~ N(0, 1) for swings like the training ones. Model points: the J skeleton joints,
    then the club's grip (the 'hands' keypoint) and head (``GRIP``, ``CLUB_HEAD``). The body size factor
    scales the model's world frame about its origin (skeleton, root motion, body), but not the club's
    length: a standard club in the image is what makes the golfer's size observable at all.
    """

    def __init__(self, model: MotionModel, n_alpha: int | None = None, girth: float = 1.0) -> None:
        k = model.num_components
        self.model = model
        self.n_alpha = k if n_alpha is None else max(0, min(int(n_alpha), k))
        self.alpha_std = np.sqrt(np.maximum(model.explained_variance[: self.n_alpha], 1e-12))
        self.skeleton = model.skeleton
        self.num_joints = self.skeleton.num_joints
        self.body = body_model(self.skeleton, girth)
        self.club = model.club()  # the measured per-phase shaft direction when the model has one
        self.bones = BONES
        self.GRIP = self.num_joints
        self.CLUB_HEAD = self.num_joints + 1
        # Posing is called a few times per window on small batches, so its cost is mostly per numpy
        # call: the constants below let one pose take few, fused calls (same model, same FK).
        n, m = model.n_samples, self.n_alpha
        mean = model.mean.reshape(n, SAMPLE_DIM)
        comps = model.components[:m].reshape(m, n, SAMPLE_DIM) * self.alpha_std[:, None, None]
        #: (N, 1 + m, 66) per time sample: the mean motion vector, then the whitened components.
        self._basis = np.ascontiguousarray(np.concatenate([mean[:, None], np.moveaxis(comps, 0, 1)], axis=1))
        self._rot_joints = np.concatenate([[0], ARTICULATED_INDEX]).astype(np.intp)
        j = self.num_joints
        tf0 = np.zeros((j, 1, 4, 4))  # local transforms [R_j | offset_j] at rest, joint axis first
        tf0[:, 0, :3, :3] = np.eye(3)
        tf0[:, 0, :3, 3] = self.skeleton.offsets
        tf0[:, 0, 3, 3] = 1.0
        self._tf0 = tf0
        lead, trail = ("left", "right") if self.club.handedness == "right" else ("right", "left")
        self._club_joints = tuple(
            JOINT_INDEX[nm] for nm in (f"{lead}_hand", f"{lead}_elbow", f"{lead}_wrist", f"{trail}_wrist")
        )
        tab = self.club.direction_table
        self._club_dirs = self.club.direction()[None] if tab is None else np.asarray(tab, dtype=np.float64)

    def joint_state(self, alpha: FloatArray, mu: float) -> tuple[tuple[str, ...], FloatArray]:
        """URDF joint names and angles (rad, intrinsic XYZ per ball joint) of the model pose at (alpha, mu);
        the root's pose is published separately (root_pose)."""
        a = np.asarray(alpha, dtype=np.float64) * self.alpha_std
        _, _, j = self.model.full_pose(a, np.asarray(mu, dtype=np.float64))
        return URDF_JOINT_NAMES, np.asarray(rotations_to_joint_angles(j), dtype=np.float64)

    @property
    def angle_names(self) -> tuple[str, ...]:
        """Names of :meth:`joint_state`'s angles (the URDF's revolute joints)."""
        return URDF_JOINT_NAMES

    def _transforms(self, alpha: FloatArray, mu: FloatArray) -> FloatArray:
        """(J, N, 4, 4) world transforms of the joints (model world frame, unit scale), joint axis first:
        the motion model interpolated at mu (``MotionModel.full_pose``) and forward kinematics
        (``skeleton.forward_kinematics``), fused."""
        u = np.clip(np.asarray(mu, dtype=np.float64).reshape(-1), 0.0, 1.0) * (self.model.n_samples - 1)
        b = u.shape[0]
        a = np.asarray(alpha, dtype=np.float64).reshape(b, self.n_alpha)
        i0 = np.minimum(u.astype(np.int64), self.model.n_samples - 2)
        w = (u - i0)[:, None]
        coef = np.empty((b, 2, 1 + self.n_alpha))
        coef[:, 0, :1], coef[:, 1, :1] = 1.0 - w, w
        coef[:, 0, 1:], coef[:, 1, 1:] = (1.0 - w) * a, w * a
        basis = self._basis[np.stack([i0, i0 + 1], axis=1)].reshape(b, -1, SAMPLE_DIM)
        s = np.matmul(coef.reshape(b, 1, -1), basis)[:, 0]  # (N, 66) interpolated motion vector
        v = s[:, 3:].reshape(b, -1, 3).transpose(1, 0, 2)  # (R, N, 3) rotation vectors, rad
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        xx, yy, zz = x * x, y * y, z * z
        th2 = xx + yy + zz
        small = th2 < 1e-16
        th = np.sqrt(np.where(small, 1.0, th2))
        sa = np.where(small, 1.0 - th2 / 6.0, np.sin(th) / th)
        sb = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(th)) / (th * th))
        # Rodrigues, R = I + a [v]x + b [v]x^2 with [v]x^2 = v v^T - |v|^2 I
        bxy, bxz, byz = sb * x * y, sb * x * z, sb * y * z
        ax, ay, az = sa * x, sa * y, sa * z
        rot = np.empty(v.shape + (3,))
        rot[..., 0, 0], rot[..., 0, 1], rot[..., 0, 2] = 1.0 - sb * (yy + zz), bxy - az, bxz + ay
        rot[..., 1, 0], rot[..., 1, 1], rot[..., 1, 2] = bxy + az, 1.0 - sb * (xx + zz), byz - ax
        rot[..., 2, 0], rot[..., 2, 1], rot[..., 2, 2] = bxz - ay, byz + ax, 1.0 - sb * (xx + yy)
        tf = np.repeat(self._tf0, b, axis=1)
        # the root rotation (rot 0) is the root's world frame; the leaves keep identity
        tf[self._rot_joints, :, :3, :3] = self.model.reference[:, None] @ rot
        tf[0, :, :3, 3] = s[:, :3] * ROOT_POSITION_SCALE
        for idx, par in self.skeleton.levels:
            tf[idx] = tf[par] @ tf[idx]
        return tf

    def world_pose(self, alpha: FloatArray, mu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint positions (N, J, 3) m and frames (N, J, 3, 3) in the model's world frame, unit scale."""
        tf = self._transforms(alpha, mu)
        return np.moveaxis(tf[:, :, :3, 3], 0, 1).copy(), np.moveaxis(tf[:, :, :3, :3], 0, 1).copy()

    def _club(self, tf: FloatArray, mu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Grip and head (N, 3) m in the model world frame from the joint transforms (J, N, 4, 4):
        ``body.club_points`` written on components."""
        hand, elbow, wrist, trail = (tf[i, :, :3, 3] for i in self._club_joints)
        z = wrist - elbow
        z = z / np.maximum(np.sqrt((z * z).sum(axis=-1, keepdims=True)), 1e-12)
        t = trail - wrist
        x = t - (t * z).sum(axis=-1, keepdims=True) * z
        x = x / np.maximum(np.sqrt((x * x).sum(axis=-1, keepdims=True)), 1e-12)
        y = cross(z, x)
        tab = self._club_dirs
        if tab.shape[0] == 1:
            d = np.broadcast_to(tab, x.shape)
        else:
            u = np.clip(np.asarray(mu, dtype=np.float64).reshape(-1), 0.0, 1.0) * (tab.shape[0] - 1)
            i0 = np.minimum(u.astype(np.int64), tab.shape[0] - 2)
            w = (u - i0)[:, None]
            d = (1.0 - w) * tab[i0] + w * tab[i0 + 1]
            d = d / np.sqrt((d * d).sum(axis=-1, keepdims=True))
        g = self.club.grip_local
        grip = hand + x * g[0] + y * g[1] + z * g[2]
        head = grip + self.club.length * (x * d[:, :1] + y * d[:, 1:2] + z * d[:, 2:])
        return grip, head

    def __call__(
        self, alpha: FloatArray, mu: FloatArray,
        g_position: FloatArray, g_rotation: FloatArray, scale: FloatArray
    ) -> BodyBatch:
        tf = self._transforms(alpha, mu)
        j, b = tf.shape[:2]
        bm = self.body
        k = bm.a.shape[0]
        s = np.asarray(scale, dtype=np.float64).reshape(b, 1, 1)
        grip, head = self._club(tf, mu)
        # model points (joints, grip, head) and ellipsoid centres, placed in the camera in one product
        pts = np.empty((b, j + 2 + k, 3))
        pos = tf[:, :, :3, 3]
        pts[:, :j] = pos.transpose(1, 0, 2)
        pts[:, j] = grip
        # A club's length does not grow with the golfer: the head stays club.length from the scaled grip.
        pts[:, j + 1] = grip + (head - grip) / s[:, 0]
        pts[:, j + 2 :] = (0.5 * (pos[bm.a] + pos[bm.b])).transpose(1, 0, 2)
        gr = np.asarray(g_rotation, dtype=np.float64)
        cam = (s * pts) @ np.swapaxes(gr, -1, -2) + np.asarray(g_position, dtype=np.float64)[:, None, :]
        frames = gr[:, None] @ tf[:, :, :3, :3].transpose(1, 0, 2, 3)
        return BodyBatch(
            joints=cam[:, : j + 2],
            centers=cam[:, j + 2 :],
            rotations=frames[:, bm.frame] @ bm.local_rotation,
            radii=s * bm.radii,
            frames=frames,
        )


def default_poser(handedness: str = "right") -> ModelPoser:
    """The shipped full-swing model with all its components, for a right- or left-handed golfer (the
    left-handed model is the mirror image of the right-handed one, ``MotionModel.mirrored``)."""
    return ModelPoser(load_default_model("full_swing", handedness))


#: 2-D observations the fit uses: the joint tracker's keypoints, then the club tracker's.
OBSERVATIONS: tuple[tuple[str, str, float], ...] = (
    ("head", "head", 5.0),
    ("left_knee", "left_knee", 5.0),
    ("right_knee", "right_knee", 5.0),
    ("left_ankle", "left_ankle", 5.0),
    ("right_ankle", "right_ankle", 5.0),
    ("hands", "grip", 6.0),
    ("club_head", "club_head", 25.0),
)


def default_table(poser: ModelPoser) -> ObservationTable:
    """Observation table for :data:`OBSERVATIONS` on the poser's model points."""
    idx = {"grip": poser.GRIP, "club_head": poser.CLUB_HEAD}
    return ObservationTable(
        tuple(o[0] for o in OBSERVATIONS),
        tuple((idx[o[1]] if o[1] in idx else JOINT_INDEX[o[1]],) for o in OBSERVATIONS),
        tuple(o[2] for o in OBSERVATIONS),
    )


@dataclass(frozen=True)
class FitConfig:
    """Motion fit settings.

    window: frames per window (f). silhouette_samples: foreground samples per frame (S).
    sample_stride: stride (px) of the grid the samples are drawn from. thin_opening_px: side of the
    opening that removes thin structures (the shaft) before sampling. min_blob_fraction: mask
    components smaller than this fraction of the largest are ignored. club_exclusion_px: foreground
    pixels closer than this to the observed club shaft are not silhouette samples (the body model has
    no club). refine_scale / refine_focal: estimate a global body scale / focal factor over the first
    ``refine_windows`` windows, then freeze them. scale_guess: body size relative to the model skeleton.
    init_yaws: number of orientations of the model's world frame tried about the vertical at
    initialisation (0 = face-on first). default_mu: mu used when no mu_init arrived for the first frame.
    mu_init_gate: after initialisation, a mu_init further than this from the window's warm start is
    not a prior term of that start (a wrong or stale phase detection, or the truth while the fit lags).
    mu_init_tol: a mu_init up to this far ahead of the pace prediction replaces it; one further away
    (either way) is the hypothesis that the track's time is off: the window shifted toward mu_init by
    each fraction of the way in ``mu_init_fractions`` is judged on the images, and if one beats no shift
    the window and its history are also fitted shifted by it and by the whole way; the fit that
    explains the images best is kept. stall_px: a fit whose hands are this far from the observed ones
    and moved less than half as far as them over the window has stalled: the shifts
    ``mu_search_steps`` ahead are judged the same way, and mu_init's own (if beyond the tolerance) is
    fitted even if no shift looks better.
    retry_cost_ratio: a window whose cost ends above this multiple of the recent median gets
    ``retry_solver``'s iterations more, after a search of the window's mu ``mu_search_steps`` ahead
    (kept when its data cost is below ``mu_search_gain`` times the current one). max_mu_step: the most
    mu advances per frame in the constant-velocity prediction.
    Solvers: ``solver`` per window, ``early_solver`` for the first ``refine_windows``,
    ``init_probe_solver`` / ``init_solver`` for the orientation candidates / the chosen one.
    root_override: (6,) G to start from (the model world frame's pose in the camera: translation m,
    rotation vector rad) instead of the silhouette guess, or None. view_prior: keep G's rotation about
    the vertical near the standard view (multiple of 360/init_yaws degrees) chosen at initialisation
    (``ObjectiveWeights.view_yaw_sigma_rad``). x scales: typical per-iteration changes used for
    finite-difference steps and trust-region scaling.
    """

    window: int = 3
    silhouette_samples: int = 80
    silhouette_candidates: int = 2
    outside_step: int = 2
    sample_stride: int = 4
    club_exclusion_px: float = 8.0
    min_blob_fraction: float = 0.15
    thin_opening_px: int = 3
    refine_scale: bool = True
    refine_focal: bool = False
    refine_windows: int = 12
    scale_guess: float = 1.0
    init_yaws: int = 4
    default_mu: float = 0.0
    mu_init_gate: float = 0.1
    mu_init_tol: float = 0.05
    mu_init_fractions: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)
    stall_px: float = 12.0
    retry_cost_ratio: float = 2.0
    mu_search_steps: tuple[float, ...] = (0.03, 0.06, 0.1, 0.15, 0.2, 0.3)
    max_mu_step: float = 0.05
    mu_search_gain: float = 0.7
    root_override: tuple[float, ...] | None = None
    view_prior: bool = True
    alpha_bound: float = 3.0
    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    solver: SolverConfig = field(default_factory=lambda: SolverConfig(max_njev=1))
    init_probe_solver: SolverConfig = field(default_factory=lambda: SolverConfig(max_njev=3))
    init_solver: SolverConfig = field(default_factory=lambda: SolverConfig(max_njev=15))
    early_solver: SolverConfig = field(default_factory=lambda: SolverConfig(max_njev=2))
    retry_solver: SolverConfig = field(default_factory=lambda: SolverConfig(max_njev=2))
    matching: MatchConfig = field(default_factory=MatchConfig)
    xscale_alpha: float = 0.3
    xscale_mu: float = 0.02
    xscale_trans_m: float = 0.03
    xscale_rot_rad: float = 0.05

    def __post_init__(self) -> None:
        if self.window < 1:
            raise ValueError(f"FitConfig.window must be >= 1, got {self.window}")
        if self.silhouette_samples < 0 or self.sample_stride < 1:
            raise ValueError("FitConfig: silhouette_samples must be >= 0 and sample_stride >= 1")
        if self.init_yaws < 1 or self.refine_windows < 0:
            raise ValueError("FitConfig: init_yaws must be >= 1 and refine_windows >= 0")
        if not (0.3 < self.scale_guess < 3.0):
            raise ValueError(f"FitConfig.scale_guess must be in (0.3, 3), got {self.scale_guess}")
        if not (0.0 <= self.mu_init_tol <= self.mu_init_gate):
            raise ValueError(
                f"FitConfig: need 0 <= mu_init_tol <= mu_init_gate, got {self.mu_init_tol}, "
                f"{self.mu_init_gate}"
            )
        if not all(0.0 < f <= 1.0 for f in self.mu_init_fractions) or not self.stall_px > 0:
            raise ValueError(
                f"FitConfig: mu_init_fractions must be in (0, 1] and stall_px > 0, got "
                f"{self.mu_init_fractions}, {self.stall_px}"
            )
        if not (0.0 <= self.default_mu <= 1.0):
            raise ValueError(f"FitConfig.default_mu must be in [0, 1], got {self.default_mu}")
        if self.root_override is not None and len(self.root_override) != 6:
            raise ValueError(f"FitConfig.root_override must have 6 values, got {len(self.root_override)}")

    def with_matching(self, max_points: int) -> FitConfig:
        """Same config with at most ``max_points`` correspondences per frame pair."""
        return replace(self, matching=replace(self.matching, max_points=int(max_points)))


@dataclass(frozen=True, eq=False)
class FrameInput:
    """One synchronised frame as arrays.

    stamp_ns: image stamp, ns. image: (H, W, 3) BGR or (H, W) uint8, or None. mask: (H, W) bool
    foreground, or None. joint_uv: (Q, 2) px in the observation table's order (NaN = not observed);
    joint_conf: (Q,). club_px: (2, 2) px hands and club head (NaN if unknown), or None. mu_init: float
    (NaN if none).
    """

    stamp_ns: int
    image: NDArray[np.uint8] | None
    mask: NDArray[np.bool_] | None
    joint_uv: FloatArray
    joint_conf: FloatArray
    club_px: FloatArray | None = None
    mu_init: float = float("nan")


@dataclass(frozen=True, eq=False)
class FrameResult:
    """The fit of one frame (camera_optical frame, m).

    joints: (J, 3) joint positions; joint_frames: (J, 3, 3) bone frames (columns = axes); root_position
    (3,) and root_rotation (3, 3): the pelvis; g_position (3,), g_rotation (3, 3): G, the model world
    frame's pose; club: (2, 3) grip and head; alpha (m,) whitened PCA weights; mu; scale (body size
    factor); focal_px (fitted fx); body: the posed ellipsoids (leading dims ()); terms: weighted
    residual norm per term of the window; cost: 0.5 |r|^2 of the window; nfev: residual evaluations;
    cpu_s: process CPU time of the fit; initialised: True when this frame (re)started the track.
    """

    stamp_ns: int
    joints: FloatArray
    joint_frames: FloatArray
    root_position: FloatArray
    root_rotation: FloatArray
    g_position: FloatArray
    g_rotation: FloatArray
    club: FloatArray
    alpha: FloatArray
    mu: float
    scale: float
    focal_px: float
    body: BodyBatch
    terms: dict[str, float]
    cost: float
    nfev: int
    cpu_s: float
    initialised: bool


def _image_costs(objective: WindowObjective, xs: FloatArray) -> FloatArray:
    """(B,) squared data residuals of states xs (B, n) without the correspondences, which are matched
    on the previous fit's body and so favour that fit's time."""
    f = objective.data_residuals(xs)
    keep = np.ones(f.shape[1], dtype=bool)
    keep[objective.term_rows["correspondences"]] = False
    return np.asarray((f[:, keep] ** 2).sum(axis=1), dtype=np.float64)


def _pick(fits: list[tuple[FloatArray, WindowObjective, float, FloatArray, int]]) -> int:
    """Index of the window fit (from :meth:`MotionFitter._solve`) that explains the images best: its
    cost without the mu prior -- whose mu_init rows differ between the starts (each gates mu_init
    against its own warm start) and whose pace rows favour the start that keeps a stalled pace, the
    very things being judged -- and without the correspondences (see _image_costs)."""
    best, best_e = 0, np.inf
    for i, (_, obj, _, r, _) in enumerate(fits):
        pm = obj.prior_rows["prior_mu"]
        mu_rows = r[obj.n_data + pm.start : obj.n_data + pm.stop]
        corr = r[obj.term_rows["correspondences"]]
        e = float(r @ r - mu_rows @ mu_rows - corr @ corr)
        if e < best_e:
            best, best_e = i, e
    return best


class MotionFitter:
    """Sequential sliding-window fitter; feed frames in stamp order with :meth:`process`."""

    def __init__(
        self, poser: Poser, camera: PinholeCamera, table: ObservationTable, config: FitConfig
    ) -> None:
        self.poser = poser
        self.camera = camera
        self.table = table
        self.config = config
        self.history = History(keep=config.window + 2)
        self._obs: list[FrameObservation] = []  # observations of the history frames still in a window
        self._prev_gray: NDArray[np.uint8] | None = None
        self._prev_mask: NDArray[np.bool_] | None = None
        self._windows = 0
        self.log_scale = float(np.log(config.scale_guess))
        self.log_focal = 0.0
        self._last_body: BodyBatch | None = None
        self._view: FloatArray | None = None  # the standard view (G rotation) chosen at initialisation
        self._recent_costs: list[float] = []

    def reset(self) -> None:
        """Forget the track (the next frame re-initialises)."""
        self.history.clear()
        self._obs.clear()
        self._prev_gray = None
        self._prev_mask = None
        self._windows = 0
        self._recent_costs = []

    # -- observations -----------------------------------------------------------------------------
    def _silhouette_samples(
        self, mask: NDArray[np.bool_], origin: tuple[int, int], club_px: FloatArray | None
    ) -> FloatArray:
        """Foreground sample pixels (S, 2), full-resolution px, on the image's grid of stride
        ``sample_stride``, from a body mask over the region whose top-left pixel is ``origin``."""
        c = self.config
        st = max(1, c.sample_stride)
        v0, u0 = origin
        i0, j0 = (-v0) % st, (-u0) % st  # first region row / column on the image's grid
        vv, uu = np.nonzero(mask[i0::st, j0::st])
        px = np.stack([u0 + j0 + uu * st, v0 + i0 + vv * st], axis=-1).astype(np.float64)
        if club_px is not None and np.isfinite(club_px).all() and len(px):
            a, b = club_px[0], club_px[1]
            ab = b - a
            den = float(ab @ ab)
            if den > 1.0:
                s = np.clip((px - a) @ ab / den, 0.0, 1.3)  # past the head too: motion blur
                dist = np.linalg.norm(px - (a + s[:, None] * ab), axis=1)
                px = px[(dist > c.club_exclusion_px) | (s <= 0.0)]
        if len(px) > c.silhouette_samples:
            idx = np.linspace(0, len(px) - 1, c.silhouette_samples).round().astype(np.int64)
            px = px[idx]
        return px

    def _observation(self, fin: FrameInput, corr_body: BodyBatch | None) -> FrameObservation:
        sil = np.zeros((0, 2))
        outside = None
        if fin.mask is not None and fin.mask.any():
            full = fin.mask.astype(bool)
            body, origin = _main_silhouette(full, self.config.min_blob_fraction, self.config.thin_opening_px)
            sil = self._silhouette_samples(body, origin, fin.club_px)
            st = self.config.outside_step
            small = full[::st, ::st]
            outside = np.asarray(cv2.distanceTransform((~small).astype(np.uint8), cv2.DIST_L2, 3), np.float32)
        corr = None
        gray = to_gray(fin.image) if fin.image is not None else None
        if (
            corr_body is not None
            and gray is not None
            and self._prev_gray is not None
            and self._prev_mask is not None
            and self.config.weights.correspondences > 0
        ):
            corr = match_points(
                self._prev_gray,
                gray,
                self._prev_mask,
                self._camera(self.log_focal),
                corr_body.centers,
                corr_body.rotations,
                corr_body.radii,
                self.config.matching,
            )
        self._prev_gray = gray
        self._prev_mask = fin.mask.astype(bool) if fin.mask is not None else None
        kwargs = {} if corr is None else {"corr": corr}
        return FrameObservation(
            fin.stamp_ns,
            fin.joint_uv,
            fin.joint_conf,
            sil,
            outside,
            self.config.outside_step,
            mu_init=float(fin.mu_init),
            **kwargs,
        )

    def _camera(self, log_focal: float) -> PinholeCamera:
        return self.camera.scaled_focal(float(np.exp(log_focal)))

    # -- main entry -------------------------------------------------------------------------------
    def process(self, fin: FrameInput) -> FrameResult:
        """Fit the window ending at this frame; returns this frame's result."""
        t0 = time.process_time()
        if len(self.history) and fin.stamp_ns <= self.history.frames[-1].stamp_ns:
            raise ValueError(
                f"MotionFitter.process: stamp {fin.stamp_ns} is not after the previous "
                f"frame's {self.history.frames[-1].stamp_ns}"
            )
        prev_body = self._last_body if len(self.history) else None
        obs = self._observation(fin, prev_body)
        initialised = not len(self.history)
        if initialised:
            est, result = self._initialise(obs)
        else:
            est, result = self._fit_window(obs)
        return FrameResult(**{**result, "cpu_s": time.process_time() - t0, "initialised": initialised})

    # -- window fit -------------------------------------------------------------------------------
    def _globals_free(self) -> tuple[bool, bool]:
        c = self.config
        live = self._windows < c.refine_windows
        return c.refine_scale and live, c.refine_focal and live

    def _x_scale(self, layout: StateLayout) -> FloatArray:
        c = self.config
        xs = np.empty(layout.n)
        xs[layout.alpha] = c.xscale_alpha
        xs[layout.mu] = c.xscale_mu
        for t in range(layout.n_frames):
            g = layout.g(t)
            xs[g.start : g.start + 3] = c.xscale_trans_m
            xs[g.start + 3 : g.stop] = c.xscale_rot_rad
        if layout.scale_index is not None:
            xs[layout.scale_index] = 0.02
        if layout.focal_index is not None:
            xs[layout.focal_index] = 0.02
        return xs

    def _bounds(self, layout: StateLayout) -> tuple[FloatArray, FloatArray]:
        lo = np.full(layout.n, -np.inf)
        hi = np.full(layout.n, np.inf)
        lo[layout.alpha], hi[layout.alpha] = -self.config.alpha_bound, self.config.alpha_bound
        lo[layout.mu], hi[layout.mu] = 0.0, 1.0
        for t in range(layout.n_frames):
            g = layout.g(t)
            lo[g.start + 2] = 0.3  # in front of the camera
            lo[g.start + 3 : g.stop], hi[g.start + 3 : g.stop] = -1.0, 1.0  # local rotation stays local
        if layout.scale_index is not None:
            lo[layout.scale_index], hi[layout.scale_index] = np.log(0.6), np.log(1.6)
        if layout.focal_index is not None:
            lo[layout.focal_index], hi[layout.focal_index] = np.log(0.5), np.log(2.0)
        return lo, hi

    def _solve(
        self,
        obs: list[FrameObservation],
        alpha0: FloatArray,
        mu0: FloatArray,
        pos0: FloatArray,
        rot0: FloatArray,
        r_ref: FloatArray,
        hist: list[FrameEstimate],
        alpha_prev: FloatArray | None,
        solver: SolverConfig,
    ) -> tuple[FloatArray, WindowObjective, float, FloatArray, int]:
        f = len(obs)
        free_s, free_f = self._globals_free()
        layout = StateLayout(self.poser.n_alpha, f, free_s, free_f)
        with_view = self._view is not None and self.config.view_prior
        # the window's, the history's and the view's rotations relative to r_ref, in one call
        rots = [rot0.reshape(-1, 3, 3)] + [h.root_rotation[None] for h in hist]
        if with_view:
            rots.append(np.asarray(self._view)[None])
        w_all = log_so3(np.concatenate(rots) @ r_ref.T)
        g0 = np.concatenate([pos0, w_all[:f]], axis=-1)
        mu_h = np.array([h.mu for h in hist])
        g_h = np.array(
            [np.concatenate([h.root_position, w]) for h, w in zip(hist, w_all[f : f + len(hist)])]
        ).reshape(-1, 6)
        view = (w_all[-1], r_ref[:, 2]) if with_view else None
        priors = PriorContext(
            alpha_prev,
            mu_h,
            g_h,
            log_scale_prior=float(np.log(self.config.scale_guess)),
            log_focal_prior=0.0,
            view=view,
        )
        x0 = layout.pack(alpha0, mu0, g0, self.log_scale, self.log_focal)
        if hist:  # a mu_init far from the warm start is a wrong phase detection, not evidence
            obs = [
                o
                if not np.isfinite(o.mu_init) or abs(o.mu_init - m) <= self.config.mu_init_gate
                else replace(o, mu_init=float("nan"))
                for o, m in zip(obs, mu0)
            ]
        objective = WindowObjective(
            self.poser,
            self.camera,
            self.table,
            self.config.weights,
            layout,
            obs,
            r_ref,
            priors,
            self.log_scale,
            self.log_focal,
            x0=x0,
            candidates=self.config.silhouette_candidates,
        )
        lo, hi = self._bounds(layout)
        if hist:
            # normalised swing time never runs backwards (the back- and downswing look alike in 2-D)
            lo[layout.mu] = min(hist[-1].mu, float(np.min(mu0)))
        x, cost, r, nfev = self._minimise(objective, x0, self._x_scale(layout), lo, hi, solver)
        return x, objective, cost, r, nfev

    def _minimise(
        self,
        objective: WindowObjective,
        x0: FloatArray,
        x_scale: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        solver: SolverConfig,
    ) -> tuple[FloatArray, float, FloatArray, int]:
        """Minimise the window objective from x0: (x, cost, residuals, evaluations). The deterministic
        damped least squares here; benchmarks/particle_filter.py swaps in an annealed particle filter."""
        res = solve(objective.problem(x_scale, lo, hi), x0, solver)
        return res.x, res.cost, res.residuals, res.nfev

    def _commit(
        self, x: FloatArray, objective: WindowObjective, cost: float, r: FloatArray, nfev: int, n_new: int
    ) -> tuple[FrameEstimate, dict[str, Any]]:
        """Store the window's estimates in the history and build the newest frame's result."""
        lay = objective.layout
        alpha, mu, g, ls, lf = lay.unpack(x[None], self.log_scale, self.log_focal)
        self.log_scale, self.log_focal = float(ls[0]), float(lf[0])
        rot = objective.root_rotations(g[0])
        ests = [
            FrameEstimate(
                o.stamp_ns,
                alpha[0].copy(),
                float(mu[0, t]),
                g[0, t, :3].copy(),
                rot[t],
                self.log_scale,
                self.log_focal,
            )
            for t, o in enumerate(objective.frames)
        ]
        refined = len(ests) - n_new
        if refined:
            self.history.replace_tail(ests[:refined])
        for e in ests[refined:]:
            self.history.push(e)
        self._obs = (
            (self._obs + list(objective.frames[refined:]))[-(self.config.window - 1) :]
            if self.config.window > 1
            else []
        )
        self._windows += 1
        body, _ = objective.body(x[None])
        assert body.frames is not None
        frames_last = body.frames[0, -1]
        last = BodyBatch(
            body.joints[0, -1],
            body.centers[0, -1],
            body.rotations[0, -1],
            body.radii[0, -1],
            frames_last,
        )
        self._last_body = last
        terms = objective.term_norms(r)
        e = ests[-1]
        nj = body.frames.shape[-3]
        return e, {
            "stamp_ns": e.stamp_ns,
            "joints": last.joints[:nj],
            "joint_frames": last.frames,
            "root_position": last.joints[0],
            "root_rotation": frames_last[0],
            "g_position": e.root_position,
            "g_rotation": e.root_rotation,
            "club": last.joints[nj : nj + 2] if last.joints.shape[0] >= nj + 2 else np.full((2, 3), np.nan),
            "alpha": e.alpha,
            "mu": e.mu,
            "scale": float(np.exp(self.log_scale)),
            "focal_px": float(self.camera.fx * np.exp(self.log_focal)),
            "body": last,
            "terms": {k: terms.get(k, 0.0) for k in TERMS + ("total",)},
            "cost": cost,
            "nfev": nfev,
        }

    def _fit_window(self, obs: FrameObservation) -> tuple[FrameEstimate, dict[str, Any]]:
        c = self.config
        n_keep = min(c.window - 1, len(self._obs), len(self.history))
        win_hist = self.history.frames[len(self.history) - n_keep :] if n_keep else []
        before = self.history.frames[: len(self.history) - n_keep][-2:]
        last = self.history.frames[-1]
        prev = self.history.frames[-2] if len(self.history) >= 2 else last
        # Constant-velocity extrapolation of the new frame.
        pos_new = 2 * last.root_position - prev.root_position
        w = log_so3(last.root_rotation @ prev.root_rotation.T)
        rot_new = exp_so3(w) @ last.root_rotation
        # mu keeps its pace. The club tracker's mu_init can lag by many frames (it holds at a key posture
        # until the next one is detected), run ahead (a phase detected early) or jump on a wrong
        # detection, and the images alone do not always tell (the downswing passes near the backswing's
        # poses): a mu_init within ``mu_init_tol`` ahead replaces the prediction; one further away, in
        # either direction, is the hypothesis that the track's time is off. The window is then also
        # fitted with its mu and the pre-window history's shifted toward mu_init (the history too, so
        # that the pace prior does not fight the hypothesis; it keeps the shift if that fit wins), and
        # the images decide (_pick).
        pace = float(np.clip(last.mu - prev.mu, 0.0, c.max_mu_step)) if len(self.history) >= 2 else 0.0
        mu_new = float(min(last.mu + pace, 1.0))
        d = float(obs.mu_init - mu_new) if np.isfinite(obs.mu_init) else 0.0
        if 0.0 < d <= c.mu_init_tol:
            mu_new, d = float(obs.mu_init), 0.0
        mu0 = np.array([h.mu for h in win_hist] + [mu_new])
        pos0 = np.array([h.root_position for h in win_hist] + [pos_new])
        rot0 = np.array([h.root_rotation for h in win_hist] + [rot_new])
        r_ref = last.root_rotation
        solver = c.early_solver if self._windows < c.refine_windows else c.solver
        window_obs = self._obs[len(self._obs) - n_keep :] + [obs]
        fits = [self._solve(window_obs, last.alpha, mu0, pos0, rot0, r_ref, before, last.alpha, solver)]
        starts = [(mu0, before, 0.0)]  # (window mu, pre-window history, shift of the track's time)
        # Shifts of the track's time to try: toward a mu_init beyond the tolerance, or ahead when the
        # fit has stalled (its hands stand still while the observed ones move on).
        shifts = np.zeros(0)
        stalled = self._stalled(fits[0][1], fits[0][0])
        if abs(d) > c.mu_init_tol:
            shifts = d * np.asarray((0.0,) + c.mu_init_fractions, dtype=np.float64)
        elif stalled:
            shifts = np.asarray((0.0,) + c.mu_search_steps, dtype=np.float64)
        if shifts.size:
            # The images judge the fit's window shifted by each (and unshifted) in one batch; the best
            # shift is fitted from the warm start on the shifted history, and so is mu_init's own
            # unless the images prefer no shift of a fit that has not stalled (most frames: a merely
            # lagging or early mu_init costs one batched evaluation).
            x1, obj1 = fits[0][0], fits[0][1]
            cand = np.repeat(x1[None], shifts.size, axis=0)
            cand[:, obj1.layout.mu] = np.clip(cand[:, obj1.layout.mu] + shifts[:, None], 0.0, 1.0)
            best = float(shifts[int(np.argmin(_image_costs(obj1, cand)))])
            tried = {best} - {0.0}
            if abs(d) > c.mu_init_tol and (best or stalled):
                tried.add(d)
            for ds in sorted(tried):
                shifted = [replace(h, mu=float(np.clip(h.mu + ds, 0.0, 1.0))) for h in before]
                m0 = np.clip(mu0 + ds, shifted[-1].mu if shifted else 0.0, 1.0)
                starts.append((m0, shifted, ds))
                fits.append(
                    self._solve(window_obs, last.alpha, m0, pos0, rot0, r_ref, shifted, last.alpha, solver)
                )
        k = _pick(fits)
        x, objective, cost, r, nfev = fits[k]
        mu0, before, d = starts[k]
        nfev += sum(f[4] for i, f in enumerate(fits) if i != k) + (1 if shifts.size else 0)  # the batch once
        if d:  # the track's time was off: the next windows' priors follow
            for i in range(len(self.history) - n_keep):
                h = self.history.frames[i]
                self.history.frames[i] = replace(h, mu=float(np.clip(h.mu + d, 0.0, 1.0)))
        # A window that ends far worse than the recent ones (fast motion: the downswing) gets more
        # iterations from where it stopped, instead of being left to lag behind.
        recent = self._recent_costs[-10:]
        if len(recent) >= 3 and cost > c.retry_cost_ratio * float(np.median(recent)):
            lay = objective.layout
            lo, hi = self._bounds(lay)
            if before:
                lo[lay.mu] = min(before[-1].mu, float(np.min(mu0)))
            x = self._mu_search(objective, x, hi[lay.mu])
            x, cost, r, more = self._minimise(objective, x, self._x_scale(lay), lo, hi, c.retry_solver)
            nfev += more + len(c.mu_search_steps)
        self._recent_costs = self._recent_costs[-19:] + [cost]
        return self._commit(x, objective, cost, r, nfev, 1)

    def _stalled(self, objective: WindowObjective, x: FloatArray) -> bool:
        """Whether a window fit has lost the swing's pace: the model's hands are ``stall_px`` or more
        from the observed ones in the newest frame, and moved less than half as far as them across the
        window while they moved at least half that (the observed hands move through a swing; a stalled
        fit's stay put)."""
        if "hands" not in self.table.names or len(objective.frames) < 2:
            return False
        q = self.table.names.index("hands")
        first, newest = objective.frames[0], objective.frames[-1]
        if first.joint_conf[q] <= 0 or newest.joint_conf[q] <= 0:
            return False
        body, focal = objective.body(x[None])
        grip = body.joints[0][[0, -1]][:, list(self.table.joint_sets[q])].mean(axis=1)
        uv = objective.project(grip[None], focal)[0]
        seen = float(np.linalg.norm(newest.joint_uv[q] - first.joint_uv[q]))
        off = float(np.linalg.norm(uv[1] - newest.joint_uv[q]))
        moved = float(np.linalg.norm(uv[1] - uv[0]))
        return off >= self.config.stall_px and seen >= 0.5 * self.config.stall_px and moved < 0.5 * seen

    def _mu_search(self, objective: WindowObjective, x: FloatArray, mu_hi: FloatArray) -> FloatArray:
        """Re-anchor a window that lost the swing's pace: the window's mu shifted ahead by each of
        ``mu_search_steps`` (time only runs forward), judged on the data terms alone in one batched
        evaluation; the best shift is kept if it explains the images better. The back- and downswing
        look alike in 2-D, so a fit that stalled at the top is otherwise stuck there."""
        steps = np.asarray(self.config.mu_search_steps, dtype=np.float64)
        if steps.size == 0:
            return x
        lay = objective.layout
        cand = np.repeat(x[None], steps.size + 1, axis=0)
        cand[1:, lay.mu] = np.minimum(cand[1:, lay.mu] + steps[:, None], mu_hi)
        f = objective.data_residuals(cand)
        e = (f * f).sum(axis=1)
        best = int(np.argmin(e))
        return cand[best] if e[best] < self.config.mu_search_gain * e[0] else x

    # -- initialisation ---------------------------------------------------------------------------
    def _root_guesses(self, obs: FrameObservation, mu: float) -> list[tuple[FloatArray, FloatArray]]:
        c = self.config
        if c.root_override is not None:
            g = np.asarray(c.root_override, dtype=np.float64)
            return [(g[:3], exp_so3(g[3:]))]
        out = []
        cam = self.camera
        for k in range(c.init_yaws):
            rot = _LEVEL_FACE_ON @ _rot_z(2 * np.pi * k / c.init_yaws)
            out.append((self._place_root(obs, mu, rot, cam), rot))
        return out

    def _place_root(
        self, obs: FrameObservation, mu: float, rot: FloatArray, cam: PinholeCamera,
    ) -> FloatArray:
        """G translation (3,) that puts the model's image over the silhouette (or the joints) at ``rot``:
        depth from the image height of the model vs the silhouette's, then image position re-centred."""
        body = self.poser(
            np.zeros((1, self.poser.n_alpha)),
            np.array([mu]),
            np.zeros((1, 3)),
            rot[None],
            np.array([np.exp(self.log_scale)]),
        )
        nj = body.frames.shape[-3] if body.frames is not None else body.joints.shape[-2]
        rel = body.joints[0, :nj]
        if obs.sil_px.shape[0] >= 10:
            pts = obs.sil_px
        elif (obs.joint_conf > 0).sum() >= 2:
            pts = obs.joint_uv[obs.joint_conf > 0]
        else:
            pts = np.array([[cam.cx, cam.cy - 0.3 * cam.height], [cam.cx, cam.cy + 0.3 * cam.height]])
        v_lo, v_hi = np.percentile(pts[:, 1], [1, 99])
        u_lo, u_hi = np.percentile(pts[:, 0], [1, 99])
        h_px = max(v_hi - v_lo, 10.0)
        h_m = float(np.ptp(rel[:, 1]))
        t = np.array([0.0, 0.0, cam.fy * h_m / h_px])
        for _ in range(4):  # perspective: re-centre and re-scale at the current depth
            uv = cam.project(rel + t)
            du = 0.5 * (u_lo + u_hi) - 0.5 * (uv[:, 0].max() + uv[:, 0].min())
            dv = 0.5 * (v_lo + v_hi) - 0.5 * (uv[:, 1].max() + uv[:, 1].min())
            t[0] += du * t[2] / cam.fx
            t[1] += dv * t[2] / cam.fy
            t[2] *= np.ptp(cam.project(rel + t)[:, 1]) / h_px
        return t

    def _initialise(self, obs: FrameObservation) -> tuple[FrameEstimate, dict[str, Any]]:
        c = self.config
        mu = obs.mu_init if np.isfinite(obs.mu_init) else c.default_mu
        alpha0 = np.zeros(self.poser.n_alpha)
        best = None
        # Every orientation gets a few iterations; the best is then fitted properly.
        self._view = None
        for pos, rot in self._root_guesses(obs, mu):
            sol = self._solve(
                [obs], alpha0, np.array([mu]), pos[None], rot[None], rot, [], None, c.init_probe_solver
            )
            if best is None or sol[2] < best[2]:
                best, view = sol, rot
        self._view = view if c.root_override is None else None
        assert best is not None
        x, objective = best[0], best[1]
        _, mu1, g1, ls1, _ = objective.layout.unpack(x[None], self.log_scale, self.log_focal)
        self.log_scale = float(ls1[0])
        rot1 = objective.root_rotations(g1[0])
        best = self._solve(
            [obs],
            objective.layout.unpack(x[None])[0][0],
            mu1[0],
            g1[0, :, :3],
            rot1,
            rot1[0],
            [],
            None,
            c.init_solver,
        )
        assert best is not None
        x, objective, cost, r, nfev = best
        self._windows = 0
        return self._commit(x, objective, cost, r, nfev, 1)
