"""Motion of the WSL patches: EM-reweighted Gauss-Newton on the linearised phase constraints.

The warp of a patch ``theta = (tx, ty, a, b)`` (px, px, 1, 1) maps template offsets ``q`` to image
points ``p = t + A q``, ``A = [[1 + a, -b], [b, 1 + a]]``. Each datum constrains the displacement
through its phase gradient (rad/px); the data are weighted by their stable ownership over the stable
variance, under weak Gaussian priors (predicted motion, frame-to-frame similarity change, scale and
rotation relative to the initial patch) and a hard bound on the scale. Solved coarse to fine over the
pyramid, vectorised over the ``K`` patches.
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.joints.frames import Frame
from golf_tracking.core.joints.levels import PatchState, PyramidLevel
from golf_tracking.core.joints.mixture import LevelFit, densities, mixture_of
from golf_tracking.core.joints.observation import Observer
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["MotionSolver"]


class MotionSolver:
    """Coarse-to-fine warp estimation of the WSL tracker (see the module docstring)."""

    def __init__(self, config: WSLConfig, observer: Observer) -> None:
        self.config = config
        self.observer = observer
        c = config
        lam = [1.0 / c.prior_sigma_translation_px**2] * 2 + [1.0 / c.prior_sigma_similarity**2] * 2
        self.prior_precision: FloatArray = np.array(lam)  # (4,) of the motion prior

    def solve_level(self, src: Frame, lv: PyramidLevel, st: PatchState, theta: FloatArray,
                    prior: FloatArray) -> tuple[FloatArray, LevelFit]:
        """EM-reweighted Gauss-Newton on the linearised phase constraints of one level, from warps
        ``theta`` (K, 4) towards the data under the prior ``prior`` (K, 4)."""
        c = self.config
        region = self.observer.region(src, lv, theta[:, :2])
        lam = self.prior_precision
        max_step = 0.25 * c.filters.wavelength_px * lv.step
        sw2 = c.sigma_wander**2
        qx = lv.qx
        qy = lv.qy
        nk = len(theta)
        busy = np.ones(nk, bool)
        # The background test of the last update stands in for this frame's (it moves slowly).
        background = st.bg if self.observer.background is not None else None
        first = self.observer.observe(lv, region, theta, background)
        mx = mixture_of(st, c.sigma_wander)
        gx = first.gx
        gy = first.gy
        # Constraint rows: phase gradient times d p / d (tx, ty, a, b); (K, 4, F*N). The gradient of
        # the first iteration is kept: it only sets the step direction, the residuals are re-sampled.
        rows_t = np.stack([gx, gy, gx * qx + gy * qy, gy * qx - gx * qy], axis=1).reshape(nk, 4, -1)
        rows = np.swapaxes(rows_t, 1, 2)
        # Priors: predicted motion and small frame-to-frame similarity change (lam), and scale /
        # rotation relative to the initial patch (a joint keeps its size in the image), the latter
        # linearised once per level at the start: (H0, g0) with g(theta) ~ g0 - H0 (theta - theta0).
        theta0 = theta.copy()
        h_prior = np.broadcast_to(np.diag(lam), (nk, 4, 4)).copy()
        g_prior = np.zeros((nk, 4))
        self.shape_prior(theta0, h_prior, g_prior)
        h_shape = h_prior - np.diag(lam)
        for it in range(c.iterations):
            obs = first if it == 0 else self.observer.reobserve(lv, region, theta, first)
            n_s, n_w, tot, r_s, r_w = densities(st, mx, obs.phase, c.sigma_wander)
            w_s = n_s * mx.inv_var  # stable ownership / var on usable data
            w_s /= tot
            w_s *= obs.okf
            if c.wander_weight > 0.0:  # the default 0 needs no wander terms
                w_w = n_w / tot * obs.okf * (c.wander_weight / sw2)
                w = (w_s + w_w).reshape(nk, 1, -1)
                wr = (w_s * r_s + w_w * r_w).reshape(nk, -1, 1)
            else:
                w = w_s.reshape(nk, 1, -1)
                wr = (w_s * r_s).reshape(nk, -1, 1)
            hess = (rows_t * w) @ rows + h_prior
            rhs = (-(rows_t @ wr)[..., 0] + lam * (prior - theta) + g_prior
                   - (h_shape @ (theta - theta0)[..., None])[..., 0])
            try:
                delta = np.linalg.solve(hess, rhs[..., None])[..., 0]
            except np.linalg.LinAlgError:
                break
            n = np.hypot(delta[:, 0], delta[:, 1])
            delta *= np.minimum(1.0, max_step / np.maximum(n, 1e-12))[:, None]
            delta[~busy] = 0.0
            theta = self.limit_scale(theta + delta)
            busy &= n >= 0.05 * lv.step
            if not busy.any():
                break
        return theta, LevelFit(region, first, mx)

    def limit_scale(self, theta: FloatArray) -> FloatArray:
        """``theta`` (K, 4) with the scale of ``A`` projected into ``1 +- scale_limit`` (rotation kept;
        in place). Inside the Gauss-Newton loop, so the translation adapts to the bounded scale."""
        lim = self.config.scale_limit
        p = 1.0 + theta[:, 2]
        s = np.maximum(np.hypot(p, theta[:, 3]), 1e-12)
        f = np.clip(s, 1.0 - lim, 1.0 + lim) / s
        theta[:, 2] = p * f - 1.0
        theta[:, 3] *= f
        return theta

    def shape_prior(self, theta: FloatArray, hess: FloatArray, rhs: FloatArray) -> None:
        """Add the Gauss-Newton terms of ``(s - 1) / sigma_scale`` and ``angle / sigma_rotation``
        (s, angle of ``A``) to ``hess`` (K, 4, 4) and ``rhs`` (K, 4) in place."""
        c = self.config
        ws = 1.0 / c.prior_sigma_scale**2
        wa = 1.0 / c.prior_sigma_rotation**2
        p = 1.0 + theta[:, 2]
        q = theta[:, 3]
        s2 = p * p + q * q
        s = np.sqrt(s2)
        js = np.stack([p / s, q / s], axis=1)  # d s / d (a, b)
        ja = np.stack([-q / s2, p / s2], axis=1)  # d angle / d (a, b)
        hess[:, 2:, 2:] += (ws * js[:, :, None]) * js[:, None, :] + (wa * ja[:, :, None]) * ja[:, None, :]
        rhs[:, 2:] -= (ws * (s - 1.0))[:, None] * js + (wa * np.arctan2(q, p))[:, None] * ja

    def motion(self, src: Frame, levels: list[PyramidLevel], states: list[PatchState], start: FloatArray,
               prior: FloatArray) -> tuple[FloatArray, list[LevelFit]]:
        """Coarse-to-fine warp estimate (K, 4) from ``start`` (K, 4) and the fit of each level, finest
        first (reused for the update)."""
        theta = start.copy()
        fits: list[LevelFit] = [None] * len(levels)  # type: ignore[list-item]  # each filled below
        for lv in reversed(levels):
            theta, fits[lv.level] = self.solve_level(src, lv, states[lv.level], theta, prior)
        return theta, fits
