"""The sliding-window motion fit: frame in, fitted pose out (core of the motion_optimizer node).

For each new frame t the window holds frames t-f+1..t. The window state (see
:mod:`golf_tracking.core.window`) is warm-started from the previous fits (the new frame by constant-velocity
extrapolation, mu_t from the club tracker's mu_init when there is one), the objective of
:mod:`golf_tracking.core.objective` is built and minimised (:mod:`golf_tracking.core.solver`), and the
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

from golf_tracking.core.body import body_model, club_points, ellipsoids
from golf_tracking.core.camera import PinholeCamera
from golf_tracking.core.correspondences import MatchConfig, match_points, to_gray
from golf_tracking.core.motion_model import MotionModel, load_default_model
from golf_tracking.core.objective import (
    TERMS,
    BodyBatch,
    ObjectiveWeights,
    ObservationTable,
    Poser,
    PriorContext,
    WindowObjective,
)
from golf_tracking.core.skeleton import BONES, JOINT_INDEX, forward_kinematics
from golf_tracking.core.solver import SolverConfig, solve
from golf_tracking.core.urdf import URDF_JOINT_NAMES, rotations_to_joint_angles
from golf_tracking.core.window import (
    FrameEstimate,
    FrameObservation,
    History,
    StateLayout,
    matrix_to_rotvec,
    rotvec_to_matrix,
)

Array = NDArray[np.float64]

#: Camera-from-golfer rotation of a level face-on camera (looking along golfer +y); a camera at azimuth
#: theta (see core.camera: 90 deg = down-the-line) is ``_LEVEL_FACE_ON @ Rz(theta)``.
_LEVEL_FACE_ON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _main_silhouette(mask: NDArray[np.bool_], min_fraction: float, opening_px: int) -> NDArray[np.bool_]:
    """The body part of a foreground mask: thin structures (the club shaft, whether the club tracker
    found it or not) removed by a morphological opening with an ``opening_px`` square, then connected
    components smaller than ``min_fraction`` of the largest (distractors, the club head) dropped."""
    m8 = np.asarray(mask, dtype=np.uint8)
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


def _rot_z(yaw: float) -> Array:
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

    def joint_state(self, alpha: Array, mu: float) -> tuple[tuple[str, ...], Array]:
        """URDF joint names and angles (rad, intrinsic XYZ per ball joint) of the model pose at (alpha, mu);
        the root's pose is published separately (root_pose)."""
        a = np.asarray(alpha, dtype=np.float64) * self.alpha_std
        _, _, j = self.model.full_pose(a, np.asarray(mu, dtype=np.float64))
        return URDF_JOINT_NAMES, np.asarray(rotations_to_joint_angles(j), dtype=np.float64)

    @property
    def angle_names(self) -> tuple[str, ...]:
        """Names of :meth:`joint_state`'s angles (the URDF's revolute joints)."""
        return URDF_JOINT_NAMES

    def world_pose(self, alpha: Array, mu: Array) -> tuple[Array, Array]:
        """Joint positions (N, J, 3) m and frames (N, J, 3, 3) in the model's world frame, unit scale."""
        a = np.asarray(alpha, dtype=np.float64) * self.alpha_std
        p, r, j = self.model.full_pose(a, np.asarray(mu, dtype=np.float64))
        return forward_kinematics(self.skeleton, p, r, j)

    def __call__(
        self, alpha: Array, mu: Array, g_position: Array, g_rotation: Array, scale: Array
    ) -> BodyBatch:
        pos, frames = self.world_pose(alpha, mu)
        cen, rot, rad = ellipsoids(self.body, pos, frames)
        s = np.asarray(scale, dtype=np.float64)[:, None, None]
        club = club_points(self.club, pos, np.asarray(mu, dtype=np.float64))
        # A club's length does not grow with the golfer: the head stays club.length from the scaled grip.
        club[..., 1, :] = club[..., 0, :] + (club[..., 1, :] - club[..., 0, :]) / s[:, 0]
        pts = np.concatenate([pos, club], axis=-2)
        gr = np.asarray(g_rotation, dtype=np.float64)
        gp = np.asarray(g_position, dtype=np.float64)[:, None, :]
        return BodyBatch(
            joints=(s * pts) @ np.swapaxes(gr, -1, -2) + gp,
            centers=(s * cen) @ np.swapaxes(gr, -1, -2) + gp,
            rotations=gr[:, None] @ rot,
            radii=s * rad,
            frames=gr[:, None] @ frames,
        )


def default_poser() -> ModelPoser:
    """The shipped right-handed full-swing model with all its components."""
    return ModelPoser(load_default_model("full_swing", "right"))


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
    ignored (a wrong or stale phase detection). retry_cost_ratio: a window whose cost ends above this
    multiple of the recent median gets ``retry_solver``'s iterations more, after a search of the
    window's mu ``mu_search_steps`` ahead (kept when its data cost is below ``mu_search_gain`` times the
    current one). max_mu_step: the most mu advances per frame in the constant-velocity prediction.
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
    joint_uv: Array
    joint_conf: Array
    club_px: Array | None = None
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
    joints: Array
    joint_frames: Array
    root_position: Array
    root_rotation: Array
    g_position: Array
    g_rotation: Array
    club: Array
    alpha: Array
    mu: float
    scale: float
    focal_px: float
    body: BodyBatch
    terms: dict[str, float]
    cost: float
    nfev: int
    cpu_s: float
    initialised: bool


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
        self._view: Array | None = None  # the standard view (G rotation) chosen at initialisation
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
    def _silhouette_samples(self, mask: NDArray[np.bool_], club_px: Array | None, step: int = 1) -> Array:
        """Foreground sample pixels (S, 2), full-resolution px, from a body mask sampled every ``step`` px."""
        c = self.config
        st = max(1, c.sample_stride // step)
        vv, uu = np.nonzero(mask[::st, ::st])
        px = np.stack([uu * st * step, vv * st * step], axis=-1).astype(np.float64)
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
            mask = _main_silhouette(full, self.config.min_blob_fraction, self.config.thin_opening_px)
            sil = self._silhouette_samples(mask, fin.club_px)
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

    def _x_scale(self, layout: StateLayout) -> Array:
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

    def _bounds(self, layout: StateLayout) -> tuple[Array, Array]:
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
        alpha0: Array,
        mu0: Array,
        pos0: Array,
        rot0: Array,
        r_ref: Array,
        hist: list[FrameEstimate],
        alpha_prev: Array | None,
        solver: SolverConfig,
    ) -> tuple[Array, WindowObjective, float, Array, int]:
        f = len(obs)
        free_s, free_f = self._globals_free()
        layout = StateLayout(self.poser.n_alpha, f, free_s, free_f)
        w_ref = matrix_to_rotvec(rot0 @ r_ref.T)
        g0 = np.concatenate([pos0, w_ref], axis=-1)
        mu_h = np.array([h.mu for h in hist])
        g_h = np.array(
            [np.concatenate([h.root_position, matrix_to_rotvec(h.root_rotation @ r_ref.T)]) for h in hist]
        ).reshape(-1, 6)
        view = None
        if self._view is not None and self.config.view_prior:
            view = (matrix_to_rotvec(self._view @ r_ref.T), r_ref[:, 2])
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
        x0: Array,
        x_scale: Array,
        lo: Array,
        hi: Array,
        solver: SolverConfig,
    ) -> tuple[Array, float, Array, int]:
        """Minimise the window objective from x0: (x, cost, residuals, evaluations). The deterministic
        damped least squares here; benchmarks/particle_filter.py swaps in an annealed particle filter."""
        res = solve(objective.problem(x_scale, lo, hi), x0, solver)
        return res.x, res.cost, res.residuals, res.nfev

    def _commit(
        self, x: Array, objective: WindowObjective, cost: float, r: Array, nfev: int, n_new: int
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
        w = matrix_to_rotvec(last.root_rotation @ prev.root_rotation.T)
        rot_new = rotvec_to_matrix(w) @ last.root_rotation
        # mu keeps its pace. The club tracker's mu_init can lag by many frames (it holds at a key posture
        # until the next one is detected) or jump on a wrong detection: it replaces the prediction only
        # when it is a little ahead of it (a lagging prediction at the start of a phase).
        pace = float(np.clip(last.mu - prev.mu, 0.0, c.max_mu_step)) if len(self.history) >= 2 else 0.0
        mu_new = float(min(last.mu + pace, 1.0))
        if np.isfinite(obs.mu_init) and 0.0 <= obs.mu_init - mu_new <= c.mu_init_gate:
            mu_new = float(obs.mu_init)
        mu0 = np.array([h.mu for h in win_hist] + [mu_new])
        pos0 = np.array([h.root_position for h in win_hist] + [pos_new])
        rot0 = np.array([h.root_rotation for h in win_hist] + [rot_new])
        r_ref = last.root_rotation
        x, objective, cost, r, nfev = self._solve(
            self._obs[len(self._obs) - n_keep :] + [obs],
            last.alpha,
            mu0,
            pos0,
            rot0,
            r_ref,
            before,
            last.alpha,
            c.early_solver if self._windows < c.refine_windows else c.solver,
        )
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

    def _mu_search(self, objective: WindowObjective, x: Array, mu_hi: Array) -> Array:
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
    def _root_guesses(self, obs: FrameObservation, mu: float) -> list[tuple[Array, Array]]:
        c = self.config
        if c.root_override is not None:
            g = np.asarray(c.root_override, dtype=np.float64)
            return [(g[:3], rotvec_to_matrix(g[3:]))]
        out = []
        cam = self.camera
        for k in range(c.init_yaws):
            rot = _LEVEL_FACE_ON @ _rot_z(2 * np.pi * k / c.init_yaws)
            out.append((self._place_root(obs, mu, rot, cam), rot))
        return out

    def _place_root(self, obs: FrameObservation, mu: float, rot: Array, cam: PinholeCamera) -> Array:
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
