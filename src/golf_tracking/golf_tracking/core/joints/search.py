"""Template search of the WSL tracker: where a lost patch's stable template fits best near a point.

Phase correlation at one (the coarsest) pyramid level: the unit-amplitude filter responses of a
region are correlated with the template ``m_s a exp(i mu_s)`` (stable weight times reference
amplitude, stable phase), which is ``sum m_s a cos(phase - mu_s)`` at each shift. Points full-res px.
"""

from __future__ import annotations

import cv2
import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.joints.filters import filter_regions
from golf_tracking.core.joints.frames import Frame, crop_regions
from golf_tracking.core.joints.levels import PyramidLevel
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["search_template"]


def search_template(src: Frame, lv: PyramidLevel, patch: int, center: FloatArray, radius_px: float,
                    config: WSLConfig) -> tuple[FloatArray, float]:
    """Best translation of patch ``patch``'s stable template at level ``lv`` within ``radius_px`` of
    ``center`` (1, 2) px in ``src``: ``(center (2,) px, score)``, score = the correlation divided by
    ``sum m_s a``, in [-1, 1]."""
    ctr = center
    r_lv = lv.radius
    rad_lv = int(np.ceil(radius_px / lv.step))
    size = int(8 * np.ceil(2.0 * (r_lv + rad_lv + lv.support + 1) / 8.0))
    crops, origins = crop_regions(src, lv.level, ctr, size)
    resp = filter_regions(crops, config.filters)[0]
    amp = np.abs(resp)
    floor = config.amplitude_threshold * float(amp.mean())
    unit = np.where(amp > floor, resp / np.maximum(amp, 1e-12), 0)
    s = lv.support
    inner = np.zeros((size, size), bool)
    inner[s:size - s, s:size - s] = True
    unit = unit * inner[None]
    side = 2 * r_lv + 1
    st = lv.state
    weight = st.mix[1, patch] * st.amp_ref[patch]  # (F, N)
    gi = np.round(lv.grid / lv.step).astype(np.intp) + r_lv  # (N, 2) template px (x, y)
    tmpl = np.zeros((len(weight), side, side), np.complex128)
    tmpl[:, gi[:, 1], gi[:, 0]] = weight * np.exp(1j * st.mu[patch])
    img = np.concatenate([unit.real, unit.imag]).transpose(1, 2, 0).astype(np.float32)
    tpl = np.concatenate([tmpl.real, tmpl.imag]).transpose(1, 2, 0).astype(np.float32)
    score = cv2.matchTemplate(img, tpl, cv2.TM_CCORR)
    ys, xs = np.mgrid[0:score.shape[0], 0:score.shape[1]]
    origin = origins[0]
    cx = origin[0] + lv.step * (xs + r_lv)
    cy = origin[1] + lv.step * (ys + r_lv)
    score = np.where(np.hypot(cx - ctr[0, 0], cy - ctr[0, 1]) > radius_px, -np.inf, score)
    iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
    norm = max(float(weight.sum()), 1e-12)
    return np.array([cx[iy, ix], cy[iy, ix]]), float(score[iy, ix]) / norm
