"""Pyramid levels of the WSL tracker: template grid, region geometry and the W/S/L model state.

Template offsets ``q`` and image points are full-resolution px ``(x, y)``; a level ``l`` samples
every ``2**l`` px. The warp of a patch is ``theta = (tx, ty, a, b)``: ``p = t + A q`` with
``A = [[1 + a, -b], [b, 1 + a]]``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.joints.filters import FINE_SPACING, band_side
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["PatchState", "PyramidLevel", "warp_points"]


@dataclass
class PatchState:
    """W/S/L model of ``K`` patches at one level; arrays ``(K, F, N)``, ``mix`` ``(3, K, F, N)``."""

    mu: FloatArray
    var: FloatArray
    mix: FloatArray
    prev: FloatArray
    prev_ok: BoolArray
    amp_ref: FloatArray
    bg: BoolArray  # datum matched the background plate at the last update (template coordinates)


class PyramidLevel:
    """Template grid and ROI geometry of one pyramid level, and its model state for all patches."""

    def __init__(self, level: int, config: WSLConfig, margin_px: float, n_patches: int) -> None:
        self.level = level
        self.step = float(2**level)
        f = config.filters
        r_lv = config.patch_radius_px >> level
        self.radius = r_lv
        # Template samples every grid_step level px (phase is smooth at the filter scale), always
        # including the centre and the rim.
        k = np.unique(np.concatenate([np.arange(0, r_lv + 1, config.grid_step_px), [r_lv]]))
        k = np.concatenate([-k[:0:-1], k]).astype(np.float64) * self.step
        qx, qy = np.meshgrid(k, k)
        self.grid: FloatArray = np.stack([qx.ravel(), qy.ravel()], axis=1)  # (N, 2) full-res px
        self.qx: FloatArray = self.grid[:, 0].copy()  # contiguous columns for the warps
        self.qy: FloatArray = self.grid[:, 1].copy()
        reach = r_lv * 1.25 + margin_px / self.step + f.support_px + 1
        self.size = int(2 * np.ceil(reach))  # ROI side, level px
        # Side of the demodulated response grid: the finest level, which sets the accuracy, at
        # FINE_SPACING wavelengths (1.5 px at 8 px); coarser levels only have to bring the estimate
        # within the next level's reach, and 1/4 wavelength (2 px) does that with a smaller transform.
        spacing = f.wavelength_px * (FINE_SPACING if level == 0 else 0.25)
        self.band = band_side(self.size, spacing)
        self.support = f.support_px
        self.kvec = f.wave_vectors  # (F, 2) rad per level px
        self.kmag = float(np.linalg.norm(self.kvec[0]))
        shape = (n_patches, len(self.kvec), len(self.grid))
        self.state = PatchState(np.zeros(shape), np.ones(shape), np.zeros((3,) + shape), np.zeros(shape),
                            np.zeros(shape, bool), np.zeros(shape), np.zeros(shape, bool))

    def take(self, idx: npt.NDArray[np.intp]) -> PatchState:
        """The state of patches ``idx``: copies, or the arrays themselves (in a new :class:`PatchState`)
        when ``idx`` is every patch; the update rebinds a state's arrays, never writes into them."""
        s = self.state
        if len(idx) == len(s.mu):
            return dataclasses.replace(s)
        return PatchState(s.mu[idx], s.var[idx], s.mix[:, idx], s.prev[idx], s.prev_ok[idx], s.amp_ref[idx],
                      s.bg[idx])

    def put(self, idx: npt.NDArray[np.intp], sub: PatchState) -> None:
        """Write the state ``sub`` of patches ``idx`` into this level's state."""
        s = self.state
        s.mu[idx] = sub.mu
        s.var[idx] = sub.var
        s.mix[:, idx] = sub.mix
        s.prev[idx] = sub.prev
        s.prev_ok[idx] = sub.prev_ok
        s.amp_ref[idx] = sub.amp_ref
        s.bg[idx] = sub.bg


def warp_points(lv: PyramidLevel, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Image points ``x``, ``y`` (K, N) px of level ``lv``'s template offsets under warps ``theta``
    (K, 4)."""
    a = 1.0 + theta[:, 2:3]
    b = theta[:, 3:4]
    x = a * lv.qx
    x += theta[:, 0:1]
    x -= b * lv.qy
    y = b * lv.qx
    y += theta[:, 1:2]
    y += a * lv.qy
    return x, y
