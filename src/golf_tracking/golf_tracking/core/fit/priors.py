"""The priors of the window objective: linear in the state, so exact and free Jacobian rows.

G_t near G_{t-1} (G is the pose of the model's world frame in the camera, which moves only with the
camera), mu at constant velocity (second differences over the previous fitted frames and the window),
alpha (whitened: unit variance over the training swings) near the previous window's alpha and near 0,
mu near the club tracker's mu_init, the rotation of G near the standard view, and the globals near their
priors. Each row is ``(a . x - b) / sigma``, grouped by :data:`PRIOR_TERMS` in that order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.weights import ObjectiveWeights
from golf_tracking.core.fit.window import FrameObservation, StateLayout, cross

__all__ = ["PRIOR_TERMS", "LinearPriors", "PriorContext", "size_prior"]

#: The prior terms, in the order of their rows.
PRIOR_TERMS: tuple[str, ...] = ("prior_alpha", "prior_mu", "prior_root", "prior_global")


@dataclass(frozen=True, eq=False)
class PriorContext:
    """What the priors compare against.

    alpha_prev: (m,) previous window's alpha, or None for the first window.
    mu_hist: (H,) mu of the fitted frames just before the window (oldest first, H <= 2).
    g_hist: (H, 6) their root poses in this window's local parameterisation (translation m, rotvec rad
        relative to ``r_ref``).
    log_scale_prior, log_focal_prior: means of the global priors. log_scale_sigma: the scale prior's
        sigma (log), 0 = ``ObjectiveWeights.log_scale_sigma`` (see :func:`size_prior`).
    view: optional (w_view (3,), axis (3,)): the camera placement found at initialisation as a
        rotation vector in this window's parameterisation, and the model's vertical axis in the camera;
        the prior pulls the rotation about that axis toward it (see ``view_yaw_sigma_rad``).
    """

    alpha_prev: FloatArray | None
    mu_hist: FloatArray
    g_hist: FloatArray
    log_scale_prior: float = 0.0
    log_focal_prior: float = 0.0
    view: tuple[FloatArray, FloatArray] | None = None
    log_scale_sigma: float = 0.0


def size_prior(scale_guess: float, height_m: float, model_height_m: float, height_sigma: float
               ) -> tuple[float, float]:
    """(mean, sigma) of the prior on the log body scale: a given standing height ``height_m`` (> 0) over
    the model skeleton's ``model_height_m`` with ``height_sigma`` (a measured height is known to a
    couple of cm), else ``scale_guess`` with the weights' sigma (returned as 0)."""
    if height_m > 0:
        return float(np.log(height_m / model_height_m)), float(height_sigma)
    return float(np.log(scale_guess)), 0.0

@dataclass(frozen=True, eq=False)
class LinearPriors:
    """The prior rows ``a x - b`` of one window: a (p, n), b (p,) (already divided by their sigmas) and
    the rows of each of :data:`PRIOR_TERMS`."""

    a: FloatArray
    b: FloatArray
    rows: dict[str, slice]

    @property
    def size(self) -> int:
        """Number of prior rows p."""
        return int(self.b.shape[0])

    def residuals(self, x: FloatArray) -> FloatArray:
        """(p,) prior residuals at a state x (n,)."""
        return np.asarray(self.a @ x - self.b)

    def jacobian(self) -> FloatArray:
        """(p, n) exact Jacobian (constant)."""
        return self.a

    @staticmethod
    def build(
        layout: StateLayout, weights: ObjectiveWeights, priors: PriorContext, frames: list[FrameObservation]
    ) -> LinearPriors:
        """The prior rows of a window of ``frames`` (their mu_init) against ``priors``."""
        lay, w, p = layout, weights, priors
        n = lay.n
        rows_a: list[FloatArray] = []
        rows_b: list[float] = []
        names: list[str] = []

        def add(coeffs: dict[int, float], rhs: float, sigma: float, name: str) -> None:
            row = np.zeros(n)
            for i, c in coeffs.items():
                row[i] += c / sigma
            rows_a.append(row)
            rows_b.append(rhs / sigma)
            names.append(name)

        for i in range(lay.n_alpha):
            add({i: 1.0}, 0.0, w.alpha_zero_sigma, "prior_alpha")
            if p.alpha_prev is not None:
                add({i: 1.0}, float(p.alpha_prev[i]), w.alpha_prev_sigma, "prior_alpha")
        # Sequence of (mu, G) over history + window: index -> either a constant or a state column.
        hist = len(p.mu_hist)
        f = lay.n_frames

        def mu_ref(s: int) -> tuple[int | None, float]:
            return (None, float(p.mu_hist[s])) if s < hist else (lay.mu.start + s - hist, 0.0)

        def g_ref(s: int, c: int) -> tuple[int | None, float]:
            return (None, float(p.g_hist[s, c])) if s < hist else (lay.g(s - hist).start + c, 0.0)

        def second_diff(refs: list[tuple[int | None, float]], sigma: float, name: str) -> None:
            coeffs: dict[int, float] = {}
            rhs = 0.0
            for (col, const), c in zip(refs, (1.0, -2.0, 1.0)):
                if col is None:
                    rhs -= c * const
                else:
                    coeffs[col] = coeffs.get(col, 0.0) + c
            if coeffs:
                add(coeffs, rhs, sigma, name)

        for s in range(max(2, hist), hist + f):
            second_diff([mu_ref(s), mu_ref(s - 1), mu_ref(s - 2)], w.mu_accel_sigma, "prior_mu")
        # G places the model's world frame in the camera: it moves only with the camera (dG = 0).
        for s in range(max(1, hist), hist + f):
            for c in range(6):
                sig = w.root_vel_sigma_m if c < 3 else w.root_vel_sigma_rad
                (c1, k1), (c0, k0) = g_ref(s, c), g_ref(s - 1, c)
                coeffs: dict[int, float] = {}
                rhs = 0.0
                for col, const, sign in ((c1, k1, 1.0), (c0, k0, -1.0)):
                    if col is None:
                        rhs -= sign * const
                    else:
                        coeffs[col] = sign
                add(coeffs, rhs, sig, "prior_root")
        for t, fr in enumerate(frames):
            if np.isfinite(fr.mu_init):
                add({lay.mu.start + t: 1.0}, fr.mu_init, w.mu_init_sigma, "prior_mu")
        if p.view is not None:
            # The rotation of the model's world frame stays near the camera's placement found at
            # initialisation -- about the vertical (the least observable direction face-on) and in tilt
            # (leaning toward / away from the camera, also depth; the scene's horizon fixes it).
            w_view, up = p.view
            u = up / np.linalg.norm(up)
            e1 = cross(u, np.array([1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0]))
            e1 /= np.linalg.norm(e1)
            e2 = cross(u, e1)
            tilt = w.view_tilt_sigma_rad
            for axis, sigma in ((u, w.view_yaw_sigma_rad), (e1, tilt), (e2, tilt)):
                for t in range(f):
                    g = lay.g(t).start + 3
                    add({g + c: float(axis[c]) for c in range(3)}, float(axis @ w_view), sigma, "prior_root")
        if lay.scale_index is not None:
            add({lay.scale_index: 1.0}, p.log_scale_prior, p.log_scale_sigma or w.log_scale_sigma,
                "prior_global")
        if lay.focal_index is not None:
            add({lay.focal_index: 1.0}, p.log_focal_prior, w.log_focal_sigma, "prior_global")
        a = np.array(rows_a) if rows_a else np.zeros((0, n))
        b = np.array(rows_b)
        order = {nm: i for i, nm in enumerate(PRIOR_TERMS)}
        idx = np.argsort([order[nm] for nm in names], kind="stable")
        a, b = a[idx], b[idx]
        names_sorted = [names[i] for i in idx]
        slices: dict[str, slice] = {}
        for nm in PRIOR_TERMS:
            pos = [i for i, x in enumerate(names_sorted) if x == nm]
            slices[nm] = slice(pos[0], pos[-1] + 1) if pos else slice(0, 0)
        return LinearPriors(a, b, slices)
