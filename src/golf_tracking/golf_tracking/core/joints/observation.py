"""Phase observations of the WSL tracker: filtered level regions and the data at warped template points.

A *region* is the demodulated filter response (:func:`~golf_tracking.core.joints.filters.
filter_regions_demodulated`) of one level ROI per patch; an *observation* samples it at the template
points moved by the warps ``theta`` (K, 4) and flags the usable data: amplitude above a floor relative
to the patch's mean, phase gradient near the filter tuning (away from phase singularities), away
from the ROI border, and not matching the background plate when one is set. Phases in rad, points
full-resolution px ``(x, y)``; arrays ``(K, F, N)`` = patches x filters x template points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import BoolArray, ComplexArray, FloatArray
from golf_tracking.core.joints.filters import (
    Demodulated,
    demodulated_phase,
    demodulated_phase_gradient,
    filter_regions,
    filter_regions_demodulated,
    sample_values,
    wrap_phase,
)
from golf_tracking.core.joints.frames import Frame, crop_regions
from golf_tracking.core.joints.levels import PyramidLevel, warp_points
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["Observation", "Observer", "Region", "interior"]


@dataclass
class Region:
    """Filtered level ROIs of ``K`` patches."""

    resp: Demodulated  # filter responses of the (K, S, S) level ROIs
    origin: FloatArray  # (K, 2) full-res px of ROI pixel (0, 0)
    size: int  # S, ROI side in level px
    floor: FloatArray | None = None  # (K,) amplitude below which phase is unreliable (first observe)


@dataclass
class Observation:
    """Phase data of ``K`` patches at one level's warped template points."""

    phase: FloatArray  # (K, F, N)
    amp: FloatArray  # (K, F, N)
    gx: FloatArray  # (K, F, N) phase gradient, rad per full-res px
    gy: FloatArray
    ok: BoolArray  # (K, F, N) usable datum
    okf: FloatArray  # (K, F, N) ok as 0.0 / 1.0 (float products are several times faster than bool)
    raw_ok: BoolArray  # (K, F, N) amplitude, frequency and border tests only (before the plate)
    background: BoolArray | None = None  # (K, F, N) datum matches the background plate


def interior(lv: PyramidLevel, region: Region, x: FloatArray, y: FloatArray) -> BoolArray:
    """(K, N) bool: level ROI points ``x``, ``y`` far enough from the ROI border for the
    circular filtering to be exact."""
    lo = lv.support
    hi = region.size - 1 - lo
    out: BoolArray = (x >= lo) & (x <= hi) & (y >= lo) & (y <= hi)
    return out


class Observer:
    """Filters regions and observes the phase data in them; holds the background plate's responses."""

    def __init__(self, config: WSLConfig) -> None:
        self.config = config
        #: Filter responses (1, F, H_l, W_l) of the background plate per level, or None.
        self.background: list[ComplexArray] | None = None

    def set_background(self, gray: npt.NDArray[np.float32] | None) -> None:
        """Filter the plate ``gray`` (H, W) float32 at every level (``None``: no plate)."""
        if gray is None:
            self.background = None
            return
        plates = []
        for _ in range(self.config.n_levels):
            plates.append(filter_regions(gray[None], self.config.filters))
            gray = np.asarray(cv2.pyrDown(gray), np.float32)
        self.background = plates

    def region(self, src: Frame, lv: PyramidLevel, centers: FloatArray) -> Region:
        """Filtered level ROIs centred near ``centers`` (K, 2) px in ``src``."""
        crops, origin = crop_regions(src, lv.level, centers, lv.size)
        resp = filter_regions_demodulated(crops, self.config.filters, (lv.band, lv.band))
        return Region(resp, origin, lv.size)

    def observe(self, lv: PyramidLevel, region: Region, theta: FloatArray,
                background: BoolArray | None = None) -> Observation:
        """Phase data at the warped template points. ``background`` (K, F, N): reuse this datum
        background classification instead of recomputing it (inner Gauss-Newton iterations)."""
        px, py = warp_points(lv, theta)
        x = (px - region.origin[:, 0:1]) / lv.step
        y = (py - region.origin[:, 1:2]) / lv.step
        phase, amp, gx, gy = demodulated_phase_gradient(region.resp, x, y)
        ex = gx - lv.kvec[:, 0:1]
        ey = gy - lv.kvec[:, 1:2]
        tol = (self.config.frequency_tolerance * lv.kmag) ** 2
        if region.floor is None:  # relative to the patch's mean amplitude at the first look
            region.floor = self.config.amplitude_threshold * amp.mean(axis=(1, 2))
        raw = ((amp > region.floor[:, None, None]) & (ex * ex + ey * ey < tol)
               & interior(lv, region, x, y)[:, None, :])
        if background is None and self.background is not None:
            background = self.matches_background(lv, px, py, phase, amp)
        ok = raw & ~background if background is not None else raw
        inv_step = 1.0 / lv.step
        return Observation(phase, amp, gx * inv_step, gy * inv_step, ok, ok.astype(np.float64), raw,
                           background)

    def reobserve(self, lv: PyramidLevel, region: Region, theta: FloatArray, first: Observation,
                  fresh_background: bool = False) -> Observation:
        """Observation at moved points that keeps the phase gradients and frequency test of
        ``first`` (they steer Gauss-Newton and flag singular phase, both attached to the structure the
        template point sits on) and its background test unless ``fresh_background``."""
        px, py = warp_points(lv, theta)
        x = (px - region.origin[:, 0:1]) / lv.step
        y = (py - region.origin[:, 1:2]) / lv.step
        phase, amp = demodulated_phase(region.resp, x, y)
        assert region.floor is not None
        keep = (amp > region.floor[:, None, None]) & interior(lv, region, x, y)[:, None, :]
        raw = first.raw_ok & keep
        background = first.background
        if fresh_background and self.background is not None:
            background = self.matches_background(lv, px, py, phase, amp)
            ok = raw & ~background
        else:
            ok = first.ok & keep  # first.ok = first.raw_ok & ~first.background
        return Observation(phase, amp, first.gx, first.gy, ok, ok.astype(np.float64), raw, background)

    def matches_background(self, lv: PyramidLevel, px: FloatArray, py: FloatArray, phase: FloatArray,
                           amp: FloatArray) -> BoolArray:
        """(K, F, N) bool: the datum at image points ``px``, ``py`` (K, N) equals the background
        plate's response there."""
        assert self.background is not None
        plate = self.background[lv.level]
        nk, n = px.shape
        val = sample_values(plate, (px / lv.step).reshape(1, nk * n), (py / lv.step).reshape(1, nk * n))
        val = val.reshape(-1, nk, n).transpose(1, 0, 2)
        c = self.config
        same_phase = np.abs(wrap_phase(phase - np.angle(val), inplace=True)) < c.background_phase_tolerance
        # |log(a / b)| < tol  <=>  b exp(-tol) < a < b exp(tol), without the logs.
        a = amp + 1e-9
        b = np.abs(val) + 1e-9
        tol = c.background_amplitude_tolerance
        out: BoolArray = same_phase & (a > b * math.exp(-tol)) & (a < b * math.exp(tol))
        return out
