"""The W/S/L mixture of the WSL tracker: per-datum densities (E-step) and the online EM update.

Every datum ``d`` (one filter at one template point, a phase in rad) has its own mixture of a
wandering ``N(d; d_{t-1}, sigma_w^2)``, a stable ``N(d; mu_s, sigma_s^2)`` and a lost (uniform on
``[-pi, pi)``) component. Ownerships are computed per datum; the mixing weights and the stable mean
and variance follow them online with the forgetting factor ``alpha`` (Jepson, Fleet & El-Maraghi,
PAMI 2003). Arrays ``(K, F, N)`` = patches x filters x template points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.joints.filters import wrap_phase
from golf_tracking.core.joints.levels import PatchState, PyramidLevel
from golf_tracking.core.joints.observation import Observation, Observer, Region
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["LOG_UNIFORM", "LevelFit", "Mixture", "densities", "mixture_of", "update_model"]

#: Log density of the lost (uniform) component, log(1 / (2 pi)).
LOG_UNIFORM = -np.log(2.0 * np.pi)


@dataclass
class Mixture:
    """Per-datum constants ``(K, F, N)`` of the W/S/L densities while a state is fixed (one frame's
    motion solve and update): the S density is ``s_norm exp(s_coef r_s^2)``, the W density
    ``w_norm exp(-r_w^2 / (2 sigma_w^2)) + w_flat``, the L density ``l_flat`` (mixing weights in)."""

    s_coef: FloatArray  # -1 / (2 var)
    s_norm: FloatArray  # m_s / sqrt(2 pi var)
    inv_var: FloatArray  # 1 / var
    w_norm: FloatArray  # m_w / sqrt(2 pi sigma_w^2) where the previous datum is usable, else 0
    w_flat: FloatArray  # m_w / (2 pi) where the previous datum is unusable (uniform), else 0
    l_flat: FloatArray  # m_l / (2 pi)
    flat: FloatArray  # w_flat + l_flat


@dataclass
class LevelFit:
    """One level of a frame's motion solve, kept for the model update: the filtered region, the
    solve's first observation in it and the mixture constants of the state it was solved with."""

    region: Region
    first: Observation
    mixture: Mixture


def mixture_of(st: PatchState, sigma_wander: float) -> Mixture:
    """Density constants of state ``st`` (fixed during one frame's motion solve); ``sigma_wander``
    rad."""
    sw2 = sigma_wander**2
    inv_var = 1.0 / st.var
    w_norm = np.where(st.prev_ok, st.mix[0] / math.sqrt(2.0 * np.pi * sw2), 0.0)
    w_flat = np.where(st.prev_ok, 0.0, st.mix[0] * (1.0 / (2.0 * np.pi)))
    l_flat = st.mix[2] * (1.0 / (2.0 * np.pi))
    return Mixture(-0.5 * inv_var, st.mix[1] / np.sqrt(2.0 * np.pi * st.var), inv_var, w_norm,
                   w_flat, l_flat, w_flat + l_flat)


def densities(st: PatchState, mx: Mixture, phase: FloatArray, sigma_wander: float
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(n_s, n_w, tot, r_s, r_w)`` (K, F, N) of the observed ``phase`` (K, F, N) rad: the weighted
    S density, the Gaussian part of the weighted W density, the mixture density and the stable and
    wander residuals (rad)."""
    # In place on temporaries: at these sizes the allocations cost as much as the arithmetic.
    r_s = wrap_phase(phase - st.mu, inplace=True)
    r_w = wrap_phase(phase - st.prev, inplace=True)
    n_s = r_s * r_s
    n_s *= mx.s_coef
    np.exp(n_s, out=n_s)
    n_s *= mx.s_norm
    n_w = r_w * r_w
    n_w *= -0.5 / sigma_wander**2
    np.exp(n_w, out=n_w)
    n_w *= mx.w_norm
    tot = n_s + n_w
    tot += mx.flat
    return n_s, n_w, tot, r_s, r_w


def update_model(levels: list[PyramidLevel], states: list[PatchState], fits: list[LevelFit],
                 theta: FloatArray, observer: Observer, config: WSLConfig, learn: bool
                 ) -> tuple[FloatArray, FloatArray]:
    """E-step at the final warps ``theta`` (K, 4) on every level, online M-step of ``states`` (rebinds
    their arrays) if ``learn``; returns (confidence, log likelihood per datum relative to the uniform
    density) (K,) of the finest level."""
    c = config
    alpha = c.forgetting
    conf = np.zeros(len(theta))
    loglik = np.zeros(len(theta))
    for lv, st, fit in zip(levels, states, fits):
        mx = fit.mixture
        obs = observer.reobserve(lv, fit.region, theta, fit.first, fresh_background=True)
        n_s, n_w, tot, r_s, _ = densities(st, mx, obs.phase, c.sigma_wander)
        okf = obs.okf
        inv_tot = 1.0 / tot
        own_s = n_s * inv_tot * okf  # unreliable data (no stable phase) are owned by L alone
        if lv.level == 0:
            wsum = np.maximum(st.amp_ref.sum(axis=(1, 2)), 1e-12)
            conf = np.sum(own_s * st.amp_ref, axis=(1, 2)) / wsum
            n_ok = np.maximum(okf.sum(axis=(1, 2)), 1.0)
            loglik = np.sum((np.log(tot) - LOG_UNIFORM) * okf, axis=(1, 2)) / n_ok
        if not learn:
            continue
        own_w = (n_w + mx.w_flat) * inv_tot * okf
        own_l = np.where(obs.ok, mx.l_flat * inv_tot, 1.0)
        mix = np.empty_like(st.mix)
        for i, own in enumerate((own_w, own_s, own_l)):
            mix[i] = (1.0 - alpha) * st.mix[i] + alpha * own
        st.mix = mix
        gain = alpha * own_s / mix[1]
        st.mu = wrap_phase(st.mu + gain * r_s, inplace=True)
        st.var = np.maximum((1.0 - gain) * (st.var + gain * (r_s * r_s)), c.sigma_stable_min**2)
        st.amp_ref = (1.0 - alpha) * st.amp_ref + alpha * obs.amp * okf
        restart = obs.ok & (mix[1] < c.stable_restart)
        if restart.any():
            st.mu = np.where(restart, obs.phase, st.mu)
            st.var = np.where(restart, c.sigma_stable_init**2, st.var)
            st.mix = np.where(restart[None], np.array(c.mix_init)[:, None, None, None], st.mix)
        st.prev = obs.phase
        st.prev_ok = obs.ok
        if obs.background is not None:
            st.bg = obs.background
    return conf, loglik
