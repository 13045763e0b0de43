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
The time hypotheses at the downswing are :mod:`golf_tracking.core.fit.hypotheses`, the start of the track
:mod:`golf_tracking.core.fit.initialise`, the observations :mod:`golf_tracking.core.fit.observations`.
The window minimiser is injectable (``minimiser``, ``init_minimiser``: anything with the signature of
:func:`golf_tracking.core.fit.solver.solve`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.hypotheses import TimeHypotheses, pick
from golf_tracking.core.fit.initialise import root_guesses, view_reference
from golf_tracking.core.fit.objective import TERMS, WindowFit, WindowObjective
from golf_tracking.core.fit.observations import FrameInput, ObservationBuilder
from golf_tracking.core.fit.poser import BodyBatch, ModelPoser, ObservationTable, Poser
from golf_tracking.core.fit.priors import PriorContext, size_prior
from golf_tracking.core.fit.solver import Minimiser, SolverConfig, solve
from golf_tracking.core.fit.window import FrameEstimate, FrameObservation, History, StateLayout
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.so3 import exp_so3, log_so3
from golf_tracking.core.mocap.proportions import standing_height
from golf_tracking.core.mocap.skeleton import Skeleton

__all__ = ["FrameResult", "MotionFitter", "sizing_table"]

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

def _frame_result(
    est: FrameEstimate, body: BodyBatch, fit: WindowFit, camera: PinholeCamera
) -> dict[str, Any]:
    """The newest frame's :class:`FrameResult` fields (all but cpu_s and initialised) from its estimate
    and the window's posed bodies at the fitted state (leading (1, f))."""
    assert body.frames is not None
    frames_last = body.frames[0, -1]
    last = BodyBatch(
        body.joints[0, -1], body.centers[0, -1], body.rotations[0, -1], body.radii[0, -1], frames_last
    )
    terms = fit.objective.term_norms(fit.residuals)
    nj = body.frames.shape[-3]
    return {
        "stamp_ns": est.stamp_ns,
        "joints": last.joints[:nj],
        "joint_frames": last.frames,
        "root_position": last.joints[0],
        "root_rotation": frames_last[0],
        "g_position": est.root_position,
        "g_rotation": est.root_rotation,
        "club": last.joints[nj : nj + 2] if last.joints.shape[0] >= nj + 2 else np.full((2, 3), np.nan),
        "alpha": est.alpha,
        "mu": est.mu,
        "scale": float(np.exp(est.log_scale)),
        "focal_px": float(camera.fx * np.exp(est.log_focal)),
        "body": last,
        "terms": {k: terms.get(k, 0.0) for k in TERMS + ("total",)},
        "cost": fit.cost,
        "nfev": fit.nfev,
    }


def sizing_table(table: ObservationTable, club_head_sigma_px: float) -> ObservationTable:
    """The observation table of the windows that refine the body scale: the club head (the image's one
    length) with sigma ``club_head_sigma_px`` (0: the table as it is)."""
    if club_head_sigma_px <= 0 or "club_head" not in table.names:
        return table
    sigmas = [club_head_sigma_px if n == "club_head" else s
              for n, s in zip(table.names, table.sigma_px, strict=True)]
    return replace(table, sigma_px=tuple(sigmas))


class MotionFitter:
    """Sequential sliding-window fitter; feed frames in stamp order with :meth:`process`.

    poser: the body model; camera: the (guessed) intrinsics of the images; table: what each row of
    ``FrameInput.joint_uv`` measures; minimiser: minimises each tracking window, init_minimiser the
    first frame's (both :func:`~golf_tracking.core.fit.solver.solve` by default).
    """

    def __init__(
        self,
        poser: Poser,
        camera: PinholeCamera,
        table: ObservationTable,
        config: FitConfig,
        *,
        minimiser: Minimiser = solve,
        init_minimiser: Minimiser = solve,
    ) -> None:
        self.poser = poser
        self.camera = camera
        self.table = table
        self._sizing_table = sizing_table(table, config.club_head_sigma_px)
        self.config = config
        self.minimiser = minimiser
        self.init_minimiser = init_minimiser
        self.history = History(keep=config.window + 2)
        rows = [table.names.index(n) if n in table.names else None for n in ("club_head", "hands")]
        self.observations = ObservationBuilder(camera, config, *rows)
        self.hypotheses = TimeHypotheses(config, table)
        self._obs: list[FrameObservation] = []  # observations of the history frames still in a window
        self._windows = 0
        model_height = standing_height(poser.skeleton if isinstance(poser, ModelPoser) else Skeleton())
        self._size = size_prior(config.scale_guess, config.height, model_height, config.height_sigma)
        self.log_scale = self._size[0]
        self.log_focal = 0.0
        self._last_body: BodyBatch | None = None
        self._view: FloatArray | None = None  # G's rotation as fitted at initialisation (the view prior)
        self._recent_costs: list[float] = []

    @property
    def window_frames(self) -> tuple[FrameObservation, ...]:
        """Observations of the fitted frames that the next window keeps (oldest first)."""
        return tuple(self._obs)

    def reset(self) -> None:
        """Forget the track (the next frame re-initialises)."""
        self.history.clear()
        self._obs.clear()
        self.observations.reset()
        self._windows = 0
        self._recent_costs = []

    def process(self, fin: FrameInput) -> FrameResult:
        """Fit the window ending at this frame; returns this frame's result."""
        t0 = time.process_time()
        if len(self.history) and fin.stamp_ns <= self.history.frames[-1].stamp_ns:
            raise FitError(
                f"MotionFitter.process: stamp {fin.stamp_ns} is not after the previous "
                f"frame's {self.history.frames[-1].stamp_ns}"
            )
        q = len(self.table.names)
        if np.shape(fin.joint_uv)[0] != q:
            raise FitError(
                f"MotionFitter.process: joint_uv has {np.shape(fin.joint_uv)[0]} rows, the observation "
                f"table {q} ({', '.join(self.table.names)})"
            )
        prev_body = self._last_body if len(self.history) else None
        sizing = self.config.refine_scale and self._windows < self.config.refine_windows
        obs = self.observations.observe(fin, prev_body, self.log_focal, sizing)
        initialised = not len(self.history)
        result = self._initialise(obs) if initialised else self._fit_window(obs)
        return FrameResult(**{**result, "cpu_s": time.process_time() - t0, "initialised": initialised})

    # -- one window -------------------------------------------------------------------------------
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
        minimiser: Minimiser,
    ) -> WindowFit:
        """Build the window's objective from the warm start (alpha0 (m,), mu0 (f,), G as pos0 (f, 3) m and
        rot0 (f, 3, 3), reference rotation r_ref (3, 3)) and the pre-window history, and minimise it."""
        f = len(obs)
        c = self.config
        live = self._windows < c.refine_windows
        layout = StateLayout(self.poser.n_alpha, f, c.refine_scale and live, c.refine_focal and live)
        with_view = self._view is not None and c.view_prior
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
            alpha_prev, mu_h, g_h, log_scale_prior=self._size[0], log_focal_prior=0.0,
            view=view, log_scale_sigma=self._size[1],
        )
        x0 = layout.pack(alpha0, mu0, g0, self.log_scale, self.log_focal)
        if hist:  # a mu_init far from the warm start is a wrong phase detection, not evidence
            obs = [
                o
                if not np.isfinite(o.mu_init) or abs(o.mu_init - m) <= c.mu_init_gate
                else replace(o, mu_init=float("nan"))
                for o, m in zip(obs, mu0)
            ]
        table = self._sizing_table if layout.scale_index is not None else self.table
        objective = WindowObjective(
            self.poser, self.camera, table, c.weights, layout, obs, r_ref, priors,
            self.log_scale, self.log_focal, x0=x0, candidates=c.silhouette_candidates,
        )
        lo, hi = c.bounds(layout)
        if hist:
            # normalised swing time never runs backwards (the back- and downswing look alike in 2-D)
            lo[layout.mu] = min(hist[-1].mu, float(np.min(mu0)))
        res = minimiser(objective.problem(c.x_scale(layout), lo, hi), x0, solver)
        return WindowFit(res.x, objective, res.cost, res.residuals, res.nfev)

    def _commit(self, fit: WindowFit, n_new: int) -> dict[str, Any]:
        """Store the window's estimates in the history and build the newest frame's result."""
        x, objective = fit.x, fit.objective
        lay = objective.layout
        alpha, mu, g, ls, lf = lay.unpack(x[None], self.log_scale, self.log_focal)
        self.log_scale, self.log_focal = float(ls[0]), float(lf[0])
        rot = objective.root_rotations(g[0])
        ests = [
            FrameEstimate(
                o.stamp_ns, alpha[0].copy(), float(mu[0, t]), g[0, t, :3].copy(), rot[t],
                self.log_scale, self.log_focal,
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
        out = _frame_result(ests[-1], body, fit, self.camera)
        self._last_body = out["body"]
        return out

    def _fit_window(self, obs: FrameObservation) -> dict[str, Any]:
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
        # mu keeps its pace; a mu_init within ``mu_init_tol`` ahead replaces the prediction, one further
        # away (either way) is a hypothesis on the track's time (core.fit.hypotheses): the window is then
        # also fitted with its mu and the pre-window history's shifted (the history too, so that the pace
        # prior does not fight the hypothesis; it keeps the shift if that fit wins), and the images decide.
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
        alpha = last.alpha
        fits = [self._solve(window_obs, alpha, mu0, pos0, rot0, r_ref, before, alpha, solver, self.minimiser)]
        starts = [(mu0, before, 0.0)]  # (window mu, pre-window history, shift of the track's time)
        shifts, judged = self.hypotheses.shifts(fits[0], d)
        for ds in shifts:
            shifted = [replace(h, mu=float(np.clip(h.mu + ds, 0.0, 1.0))) for h in before]
            m0 = np.clip(mu0 + ds, shifted[-1].mu if shifted else 0.0, 1.0)
            starts.append((m0, shifted, ds))
            fits.append(
                self._solve(window_obs, alpha, m0, pos0, rot0, r_ref, shifted, alpha, solver, self.minimiser)
            )
        k = pick(fits)
        x, objective, cost, r, nfev = fits[k]
        mu0, before, d = starts[k]
        nfev += sum(f[4] for i, f in enumerate(fits) if i != k) + (1 if judged else 0)  # the batch once
        if d:  # the track's time was off: the next windows' priors follow
            for i in range(len(self.history) - n_keep):
                h = self.history.frames[i]
                self.history.frames[i] = replace(h, mu=float(np.clip(h.mu + d, 0.0, 1.0)))
        # A window that ends far worse than the recent ones (fast motion: the downswing) gets more
        # iterations from where it stopped, instead of being left to lag behind.
        recent = self._recent_costs[-10:]
        if len(recent) >= 3 and cost > c.retry_cost_ratio * float(np.median(recent)):
            lay = objective.layout
            lo, hi = c.bounds(lay)
            if before:
                lo[lay.mu] = min(before[-1].mu, float(np.min(mu0)))
            x = self.hypotheses.mu_search(objective, x, hi[lay.mu])
            res = self.minimiser(objective.problem(c.x_scale(lay), lo, hi), x, c.retry_solver)
            x, cost, r = res.x, res.cost, res.residuals
            nfev += res.nfev + len(c.mu_search_steps)
        self._recent_costs = self._recent_costs[-19:] + [cost]
        return self._commit(WindowFit(x, objective, cost, r, nfev), 1)

    def _initialise(self, obs: FrameObservation) -> dict[str, Any]:
        """Start the track at this frame: every orientation guess gets a few iterations, the best is
        then fitted properly."""
        c = self.config
        mu = obs.mu_init if np.isfinite(obs.mu_init) else c.default_mu
        alpha0 = np.zeros(self.poser.n_alpha)
        best: WindowFit | None = None
        self._view = None
        guesses = root_guesses(self.poser, self.camera, c, obs, mu, self.log_scale)
        for pos, rot in guesses:
            sol = self._solve(
                [obs], alpha0, np.array([mu]), pos[None], rot[None], rot, [], None, c.init_probe_solver,
                self.init_minimiser,
            )
            if best is None or sol.cost < best.cost:
                best, view = sol, rot
        assert best is not None
        # the chosen guess (its azimuth, the scene's tilt or level) is the view prior of the first fit
        self._view = view if c.root_override is None else None
        x, objective = best.x, best.objective
        _, mu1, g1, ls1, _ = objective.layout.unpack(x[None], self.log_scale, self.log_focal)
        self.log_scale = float(ls1[0])
        rot1 = objective.root_rotations(g1[0])
        best = self._solve(
            [obs], objective.layout.unpack(x[None])[0][0], mu1[0], g1[0, :, :3], rot1, rot1[0], [], None,
            c.init_solver, self.init_minimiser,
        )
        self._windows = 0
        out = self._commit(best, 1)
        ref = view_reference(self.history.frames[-1].root_rotation, view, c)
        self._view = ref if c.root_override is None else None
        return out
