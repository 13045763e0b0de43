"""Settings of the motion fit (:class:`FitConfig`); those the motion_optimizer node exposes are
:func:`~golf_tracking.core.config.setting` fields (with the solver's ``max_jacobians``, the data-term
weights and the matcher's ``correspondence_points``)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.config import setting
from golf_tracking.core.fit.correspondences import MatchConfig
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.solver import SolverConfig
from golf_tracking.core.fit.weights import ObjectiveWeights
from golf_tracking.core.fit.window import StateLayout

__all__ = ["FitConfig"]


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
    club_head_reach: where along the club (fraction of grip -> head) the observed club head lies (1 =
    the head's end, as in the ground truth; the club tracker's point, the far end of the thin shaft bar,
    lies short of it): in the frames that refine the body scale (about address, where the club is still)
    the observation is moved out along the observed shaft to the head's end.
    club_head_sigma_px: the club head observation's sigma, px, in the windows that refine the body scale
    (0 = the observation table's; later windows use the table's).
    height: the golfer's standing height, m, when known (0 = unknown): the body scale's prior is then
    height / the model skeleton's standing height with ``height_sigma`` (log scale) instead of
    scale_guess with ``ObjectiveWeights.log_scale_sigma``.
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
    rotation vector rad) instead of the silhouette guess, or None. view_prior: keep G's rotation near
    the camera placement fitted at initialisation: about the vertical (any azimuth, found from the
    ``init_yaws`` guesses) and in tilt (``ObjectiveWeights.view_yaw_sigma_rad``, ``view_tilt_sigma_rad``).
    camera_tilt: the camera's pitch (rad, positive = looking up) when the scene tells it (the plate's
    horizon, :mod:`golf_tracking.core.geometry.horizon`), or None: the orientation guesses start level
    and the tilt fitted at initialisation is kept. x scales: typical per-iteration changes used for
    finite-difference steps and trust-region scaling.
    """

    window: int = setting(3, "Frames per sliding window (f)", lo=1, hi=10)
    silhouette_samples: int = setting(
        80, "Foreground samples per frame for the silhouette term", lo=0, hi=2000, read_only=False
    )
    silhouette_candidates: int = 2
    outside_step: int = 2
    sample_stride: int = 4
    club_exclusion_px: float = 8.0
    min_blob_fraction: float = 0.15
    thin_opening_px: int = 3
    refine_scale: bool = setting(
        True, "Estimate a global body scale over the first windows", read_only=False
    )
    refine_focal: bool = setting(
        False, "Estimate a focal-length factor over the first windows", read_only=False
    )
    refine_windows: int = setting(
        12, "Windows over which scale/focal are refined", lo=0, hi=10000, read_only=False
    )
    scale_guess: float = setting(
        1.0, "Body size relative to the model skeleton (1.52 m standing)", lo=0.5, hi=2.0, read_only=False
    )
    height: float = setting(
        0.0, "Golfer's standing height, m: a strong prior on the body scale (0 = unknown)",
        lo=0.0, hi=2.5, read_only=False,
    )
    height_sigma: float = 0.015
    club_head_reach: float = setting(
        1.0, "Fraction of the club's length (grip to head) at which the observed club head lies",
        lo=0.5, hi=1.0, read_only=False,
    )
    club_head_sigma_px: float = setting(
        0.0, "Club head observation sigma while the body scale is refined, px (0 = the table's)",
        lo=0.0, hi=100.0,
        read_only=False,
    )
    init_yaws: int = setting(
        8,
        "Orientations about the vertical tried at initialisation "
        "(8 = every 45 deg from face-on: the textbook views, their opposites and the views between)",
        lo=1,
        hi=72,
        read_only=False,
    )
    default_mu: float = setting(
        0.0, "Normalised time of the first frame when no mu_init arrived", lo=0.0, hi=1.0, read_only=False
    )
    mu_init_gate: float = 0.1
    mu_init_tol: float = 0.05
    mu_init_fractions: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)
    stall_px: float = 12.0
    retry_cost_ratio: float = 2.0
    mu_search_steps: tuple[float, ...] = (0.03, 0.06, 0.1, 0.15, 0.2, 0.3)
    max_mu_step: float = 0.05
    mu_search_gain: float = 0.7
    root_override: tuple[float, ...] | None = setting(
        None,
        "Initial pose of the model's golfer frame in camera_optical [x, y, z (m), rx, ry, rz (rad, "
        "rotation vector)] instead of the silhouette guess; empty = automatic",
        read_only=False,
    )
    view_prior: bool = True
    camera_tilt: float | None = None
    init_yaw_snap: float = 0.0873  # a fitted azimuth within this (rad, 5 deg) of its guess is the guess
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
            raise FitError(f"FitConfig.window must be >= 1, got {self.window}")
        if self.silhouette_samples < 0 or self.sample_stride < 1:
            raise FitError("FitConfig: silhouette_samples must be >= 0 and sample_stride >= 1")
        if self.init_yaws < 1 or self.refine_windows < 0:
            raise FitError("FitConfig: init_yaws must be >= 1 and refine_windows >= 0")
        if self.height != 0.0 and not (1.0 <= self.height <= 2.5) or not self.height_sigma > 0:
            raise FitError(f"FitConfig.height must be 0 (unknown) or in [1, 2.5] m, got {self.height}")
        if not (0.3 < self.scale_guess < 3.0):
            raise FitError(f"FitConfig.scale_guess must be in (0.3, 3), got {self.scale_guess}")
        if not (0.0 <= self.mu_init_tol <= self.mu_init_gate):
            raise FitError(
                f"FitConfig: need 0 <= mu_init_tol <= mu_init_gate, got {self.mu_init_tol}, "
                f"{self.mu_init_gate}"
            )
        if not all(0.0 < f <= 1.0 for f in self.mu_init_fractions) or not self.stall_px > 0:
            raise FitError(
                f"FitConfig: mu_init_fractions must be in (0, 1] and stall_px > 0, got "
                f"{self.mu_init_fractions}, {self.stall_px}"
            )
        if not (0.0 <= self.default_mu <= 1.0):
            raise FitError(f"FitConfig.default_mu must be in [0, 1], got {self.default_mu}")
        tilt = self.camera_tilt
        if tilt is not None and not (np.isfinite(tilt) and abs(tilt) < 1.2):
            raise FitError(f"FitConfig.camera_tilt must be finite and within +-1.2 rad, got {tilt}")
        if self.root_override is not None and len(self.root_override) != 6:
            raise FitError(f"FitConfig.root_override must have 6 values, got {len(self.root_override)}")

    def with_matching(self, max_points: int) -> FitConfig:
        """Same config with at most ``max_points`` correspondences per frame pair."""
        return replace(self, matching=replace(self.matching, max_points=int(max_points)))

    def x_scale(self, layout: StateLayout) -> FloatArray:
        """(n,) typical per-iteration change of each state entry (alpha, mu, m, rad, log globals)."""
        c = self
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

    def bounds(self, layout: StateLayout) -> tuple[FloatArray, FloatArray]:
        """(n,) lower and upper bounds of the state (+-inf = none)."""
        lo = np.full(layout.n, -np.inf)
        hi = np.full(layout.n, np.inf)
        lo[layout.alpha], hi[layout.alpha] = -self.alpha_bound, self.alpha_bound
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
