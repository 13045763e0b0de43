"""WSL robust online appearance tracker (head, knees, ankles).

Written from Jepson, Fleet & El-Maraghi, "Robust Online Appearance Models for Visual Tracking",
IEEE Transactions on Pattern Analysis and Machine Intelligence 25(10):1296-1311, 2003.

The appearance of a patch is the vector of phases of complex band-pass filter responses
(:mod:`golf_tracking.core.wsl_filters`) sampled on a grid of template points, at every level of a
small image pyramid. Every datum ``d`` (one filter at one template point) has its own three-part
mixture:

* **W** (wandering): ``N(d; d_{t-1}, sigma_w^2)``, explains the data from the previous frame alone;
* **S** (stable): ``N(d; mu_s, sigma_s^2)``, slowly varying, the memory of the patch;
* **L** (lost): uniform on ``[-pi, pi)``, outliers such as occluders.

Ownership probabilities are computed per datum (E-step); mixing weights ``m`` and the stable mean
and variance are updated online with an exponential forgetting factor ``alpha`` (the online EM of the
paper); phase differences are always wrapped. The motion of the patch, a similarity warp
``p = t + A q`` with ``A = [[1 + a, -b], [b, 1 + a]]`` (translation, rotation and scale) mapping
template offsets ``q`` to image points ``p``, is found by maximising the data likelihood with
EM-style reweighted Gauss-Newton steps on the linearised phase constraints (phase gradient times
displacement), coarse to fine over the pyramid, under weak priors (motion, frame-to-frame change,
scale and rotation relative to the initial patch). The stable component dominates the motion
estimate (the wandering term's weight is 0 by default); data whose amplitude is small or whose phase
gradient is far from the filter tuning (near phase singularities) are ignored, as in the paper, and
so are data that match a clean background plate when one is given (:meth:`WSLTracker.set_background`).

Confidence of a track = amplitude-weighted stable ownership of the finest-level data. A track whose
data likelihood (relative to the uniform density) or confidence stays low for several frames, or
whose warp degenerates, is flagged lost; a lost track is re-acquired by searching a neighbourhood
with the frozen stable template (phase correlation at the coarsest level) and accepted when the
refined track is confident again.

Coordinates: image pixels ``(u, v) = (x, y)``, u right, v down, origin at the centre of the top-left
pixel, float64 px. Images: ``(H, W)`` grey or ``(H, W, 3)`` BGR, uint8 or float.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from golf_tracking.core.wsl_filters import (
    FilterBankConfig,
    filter_regions,
    phase_data,
    sample_bilinear,
    sample_values,
    wrap_phase,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_LOG_UNIFORM = -np.log(2.0 * np.pi)


@dataclass(frozen=True)
class WSLConfig:
    """Parameters of one WSL patch tracker (shared by all joints).

    Phases in rad, sizes in full-resolution px, ``forgetting`` = alpha per frame.
    """

    patch_radius_px: int = 12
    grid_step_px: int = 2
    n_levels: int = 2
    filters: FilterBankConfig = field(default_factory=FilterBankConfig)
    iterations: int = 4
    search_margin_px: int = 16
    forgetting: float = 0.05
    sigma_wander: float = 0.6
    sigma_stable_init: float = 0.5
    sigma_stable_min: float = 0.15
    mix_init: tuple[float, float, float] = (0.3, 0.4, 0.3)  # (W, S, L)
    stable_restart: float = 0.1
    wander_weight: float = 0.0
    amplitude_threshold: float = 0.15
    frequency_tolerance: float = 0.6
    prior_sigma_translation_px: float = 6.0
    prior_sigma_similarity: float = 0.03
    prior_sigma_scale: float = 0.05
    prior_sigma_rotation: float = 0.35
    # Constant-velocity prediction gain; 0 = constant position. Head, knees and ankles move a few px
    # per frame at most, and momentum let a patch ride off with the club shaft that covers the knee
    # at address (face-on), so the default predicts no motion.
    velocity_damping: float = 0.0
    max_scale_change: float = 0.5
    lost_confidence: float = 0.0
    lost_log_likelihood: float = 0.1
    lost_frames: int = 6
    reacquire_radius_px: int = 24
    reacquire_score: float = 0.35
    reacquire_confidence: float = 0.3
    reacquire_log_likelihood: float = 0.5
    background_phase_tolerance: float = 0.5
    background_amplitude_tolerance: float = 0.4

    def __post_init__(self) -> None:
        checks: list[tuple[bool, str]] = [
            (4 <= self.patch_radius_px <= 64, "patch_radius_px must be in [4, 64]"),
            (1 <= self.grid_step_px <= 4, "grid_step_px must be in [1, 4]"),
            (1 <= self.n_levels <= 4, "n_levels must be in [1, 4]"),
            (self.patch_radius_px >> (self.n_levels - 1) >= 2,
             "patch_radius_px / 2^(n_levels-1) must be >= 2 (coarsest template too small)"),
            (1 <= self.iterations <= 50, "iterations must be in [1, 50]"),
            (0 <= self.search_margin_px <= 128, "search_margin_px must be in [0, 128]"),
            (0.0 < self.forgetting < 1.0, "forgetting must be in (0, 1)"),
            (0.0 < self.sigma_stable_min <= self.sigma_stable_init, "need 0 < sigma_stable_min <= init"),
            (self.sigma_wander > 0.0, "sigma_wander must be > 0"),
            (len(self.mix_init) == 3 and min(self.mix_init) > 0.0
             and abs(sum(self.mix_init) - 1.0) < 1e-6, "mix_init must be 3 positive weights summing to 1"),
            (0.0 <= self.stable_restart < 1.0, "stable_restart must be in [0, 1)"),
            (self.wander_weight >= 0.0, "wander_weight must be >= 0"),
            (0.0 <= self.amplitude_threshold < 1.0, "amplitude_threshold must be in [0, 1)"),
            (self.frequency_tolerance > 0.0, "frequency_tolerance must be > 0"),
            (self.prior_sigma_translation_px > 0.0 and self.prior_sigma_similarity > 0.0
             and self.prior_sigma_scale > 0.0 and self.prior_sigma_rotation > 0.0,
             "prior sigmas must be > 0"),
            (0.0 <= self.velocity_damping <= 1.0, "velocity_damping must be in [0, 1]"),
            (0.0 < self.max_scale_change < 1.0, "max_scale_change must be in (0, 1)"),
            (0.0 <= self.lost_confidence < 1.0, "lost_confidence must be in [0, 1)"),
            (self.lost_frames >= 1, "lost_frames must be >= 1"),
            (self.reacquire_radius_px >= 1, "reacquire_radius_px must be >= 1"),
            (-1.0 <= self.reacquire_score <= 1.0, "reacquire_score must be in [-1, 1]"),
            (0.0 <= self.reacquire_confidence <= 1.0, "reacquire_confidence must be in [0, 1]"),
            (0.0 <= self.background_phase_tolerance <= np.pi,
             "background_phase_tolerance must be in [0, pi]"),
            (self.background_amplitude_tolerance >= 0.0, "background_amplitude_tolerance must be >= 0"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"WSLConfig: {msg}")


@dataclass(frozen=True)
class PatchEstimates:
    """One frame's result for ``J`` patches.

    ``center`` (J, 2) float64 px (NaN when lost or never initialised), ``scale`` (J,) and
    ``rotation`` (J,) rad of the warp relative to the initial patch, ``confidence`` (J,) in [0, 1]
    (0 when lost), ``log_likelihood`` (J,) mean log mixture density per reliable datum relative to the
    lost (uniform) density, ``lost`` (J,) bool (also True for never-initialised patches).
    """

    center: FloatArray
    scale: FloatArray
    rotation: FloatArray
    confidence: FloatArray
    log_likelihood: FloatArray
    lost: BoolArray


def to_gray(image: npt.NDArray[np.generic]) -> npt.NDArray[np.float32]:
    """``(H, W)`` float32 grey image from grey or BGR, uint8/uint16/float input."""
    if image.ndim == 3 and image.shape[2] == 3:
        img: npt.NDArray[np.uint8] | npt.NDArray[np.float32] = (
            image.astype(np.uint8, copy=False) if image.dtype == np.uint8
            else image.astype(np.float32, copy=False))
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32, copy=False)
    if image.ndim == 2:
        return image.astype(np.float32, copy=False)
    raise ValueError(f"image must be (H, W) grey or (H, W, 3) BGR, got shape {image.shape}")


@dataclass
class _State:
    """W/S/L model of ``K`` patches at one level; arrays ``(K, F, N)``, ``mix`` ``(3, K, F, N)``."""

    mu: FloatArray
    var: FloatArray
    mix: FloatArray
    prev: FloatArray
    prev_ok: BoolArray
    amp_ref: FloatArray
    bg: BoolArray  # datum matched the background plate at the last update (template coordinates)


class _Level:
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
        reach = r_lv * 1.25 + margin_px / self.step + f.support_px + 1
        self.size = int(2 * np.ceil(reach))  # ROI side, level px (even; pocketfft takes any size)
        self.support = f.support_px
        self.kvec = f.wave_vectors  # (F, 2) rad per level px
        self.kmag = float(np.linalg.norm(self.kvec[0]))
        shape = (n_patches, len(self.kvec), len(self.grid))
        self.state = _State(np.zeros(shape), np.ones(shape), np.zeros((3,) + shape), np.zeros(shape),
                            np.zeros(shape, bool), np.zeros(shape), np.zeros(shape, bool))

    def take(self, idx: npt.NDArray[np.intp]) -> _State:
        s = self.state
        return _State(s.mu[idx], s.var[idx], s.mix[:, idx], s.prev[idx], s.prev_ok[idx], s.amp_ref[idx],
                      s.bg[idx])

    def put(self, idx: npt.NDArray[np.intp], sub: _State) -> None:
        s = self.state
        s.mu[idx] = sub.mu
        s.var[idx] = sub.var
        s.mix[:, idx] = sub.mix
        s.prev[idx] = sub.prev
        s.prev_ok[idx] = sub.prev_ok
        s.amp_ref[idx] = sub.amp_ref
        s.bg[idx] = sub.bg


@dataclass
class _Region:
    resp: npt.NDArray[np.complex64]  # (K, F, S, S) filter responses of the level ROIs
    origin: FloatArray  # (K, 2) full-res px of ROI pixel (0, 0)
    floor: FloatArray | None = None  # (K,) amplitude below which phase is unreliable (first observe)
    first: _Observation | None = None  # the motion solve's first observation in this region


@dataclass
class _Observation:
    phase: FloatArray  # (K, F, N)
    amp: FloatArray  # (K, F, N)
    grad: FloatArray  # (K, F, N, 2) rad per full-res px
    ok: BoolArray  # (K, F, N) usable datum
    raw_ok: BoolArray  # (K, F, N) amplitude, frequency and border tests only (before the plate)
    background: BoolArray | None = None  # (K, F, N) datum matches the background plate


def _warp_points(grid: FloatArray, theta: FloatArray) -> FloatArray:
    """Image points ``(K, N, 2)`` of template offsets ``grid`` (N, 2) under warps ``theta`` (K, 4)."""
    a = 1.0 + theta[:, 2:3]
    b = theta[:, 3:4]
    qx = grid[None, :, 0]
    qy = grid[None, :, 1]
    return np.stack([theta[:, 0:1] + a * qx - b * qy, theta[:, 1:2] + b * qx + a * qy], axis=-1)


class WSLTracker:
    """Tracks ``n_patches`` image patches with the WSL mixture model, vectorised over patches.

    Call :meth:`initialize` with the patch centres, then :meth:`track` once per frame.
    """

    def __init__(self, n_patches: int = 1, config: WSLConfig | None = None) -> None:
        if n_patches < 1:
            raise ValueError(f"n_patches must be >= 1, got {n_patches}")
        self.config = config or WSLConfig()
        c = self.config
        self.n_patches = n_patches
        self._levels = [
            _Level(lv, c, c.search_margin_px if lv == c.n_levels - 1 else 2.0 * 2**lv, n_patches)
            for lv in range(c.n_levels)
        ]
        self._theta = np.zeros((n_patches, 4))  # (tx, ty, a, b) per patch
        self._velocity = np.zeros((n_patches, 2))
        self._active = np.zeros(n_patches, bool)
        self._lost = np.zeros(n_patches, bool)
        self._low_count = np.zeros(n_patches, np.int64)
        self._last_good = np.zeros((n_patches, 2))
        self._image_shape = (0, 0)
        self._background: list[npt.NDArray[np.complex64]] | None = None
        lam = [1.0 / c.prior_sigma_translation_px**2] * 2 + [1.0 / c.prior_sigma_similarity**2] * 2
        self._prior_precision = np.array(lam)

    @property
    def active(self) -> BoolArray:
        """(J,) bool: patch has been initialised."""
        return self._active.copy()

    @property
    def lost(self) -> BoolArray:
        """(J,) bool: patch is currently flagged lost."""
        return self._lost.copy()

    def set_background(self, image: npt.NDArray[np.generic] | None) -> None:
        """Use a clean background plate (same size as the frames) to ignore static scene data.

        A datum whose filter response matches the plate's at the same image point (phase within
        ``background_phase_tolerance``, log amplitude ratio within ``background_amplitude_tolerance``)
        belongs to the static background seen through the patch (e.g. grass beside a knee): it is
        left out of the motion estimate and of the stable model, so the patch cannot stick to the
        scene. ``None`` switches this off.
        """
        if image is None:
            self._background = None
            return
        gray = to_gray(image)
        if self._active.any() and gray.shape != self._image_shape:
            raise ValueError(f"background size {gray.shape} differs from the frames' {self._image_shape}")
        plates = []
        for _ in range(self.config.n_levels):
            plates.append(filter_regions(gray[None], self.config.filters))
            gray = np.asarray(cv2.pyrDown(gray), np.float32)
        self._background = plates

    # ----------------------------------------------------------------------------------------------
    def _region(self, gray: npt.NDArray[np.float32], lv: _Level, centers: FloatArray,
                size: int | None = None) -> _Region:
        """Filtered level ROIs (side ``size`` level px, default the level's) centred near ``centers``."""
        side = lv.size if size is None else size
        full = side * (2**lv.level)
        origin = np.round(centers) - full // 2
        crops = np.empty((len(centers), side, side), np.float32)
        for i, o in enumerate(origin):
            crop = cv2.getRectSubPix(gray, (full, full), (float(o[0]) + (full - 1) / 2.0,
                                                          float(o[1]) + (full - 1) / 2.0))
            for _ in range(lv.level):
                crop = cv2.pyrDown(crop)
            crops[i] = crop
        resp = filter_regions(crops, self.config.filters)
        return _Region(resp, origin)

    def _observe(self, lv: _Level, region: _Region, theta: FloatArray,
                 background: BoolArray | None = None) -> _Observation:
        """Phase data at the warped template points. ``background`` (K, F, N): reuse this datum
        background classification instead of recomputing it (inner Gauss-Newton iterations)."""
        pts = _warp_points(lv.grid, theta)
        pl = (pts - region.origin[:, None, :]) / lv.step
        val, dx, dy, _ = sample_bilinear(region.resp, pl)
        phase, amp, grad = phase_data(val, dx, dy)
        lo = lv.support
        hi = region.resp.shape[-1] - 1 - lv.support
        interior = np.all((pl >= lo) & (pl <= hi), axis=-1)  # (K, N)
        ex = grad[..., 0] - lv.kvec[:, 0:1]
        ey = grad[..., 1] - lv.kvec[:, 1:2]
        tol = (self.config.frequency_tolerance * lv.kmag) ** 2
        if region.floor is None:  # relative to the patch's mean amplitude at the first look
            region.floor = self.config.amplitude_threshold * amp.mean(axis=(1, 2))
        raw = (amp > region.floor[:, None, None]) & (ex * ex + ey * ey < tol) & interior[:, None, :]
        if background is None and self._background is not None:
            background = self._matches_background(lv, pts, phase, amp)
        ok = raw & ~background if background is not None else raw
        return _Observation(phase, amp, grad / lv.step, ok, raw, background)

    def _reobserve(self, lv: _Level, region: _Region, theta: FloatArray, first: _Observation,
                   fresh_background: bool = False) -> _Observation:
        """Observation at moved points that keeps the phase gradients and frequency test of
        ``first`` (they steer Gauss-Newton and flag singular phase, both attached to the structure the
        template point sits on) and its background test unless ``fresh_background``."""
        pts = _warp_points(lv.grid, theta)
        pl = (pts - region.origin[:, None, :]) / lv.step
        val = sample_values(region.resp, pl)
        phase = np.angle(val).astype(np.float64)
        amp = np.abs(val).astype(np.float64)
        lo = lv.support
        hi = region.resp.shape[-1] - 1 - lv.support
        interior = np.all((pl >= lo) & (pl <= hi), axis=-1)
        assert region.floor is not None
        raw = first.raw_ok & (amp > region.floor[:, None, None]) & interior[:, None, :]
        background = first.background
        if fresh_background and self._background is not None:
            background = self._matches_background(lv, pts, phase, amp)
        ok = raw & ~background if background is not None else raw
        return _Observation(phase, amp, first.grad, ok, raw, background)

    def _matches_background(self, lv: _Level, pts: FloatArray, phase: FloatArray, amp: FloatArray
                            ) -> BoolArray:
        """(K, F, N) bool: the datum equals the background plate's response at that image point."""
        assert self._background is not None
        plate = self._background[lv.level]
        nk, n = pts.shape[:2]
        val = sample_values(plate, (pts / lv.step).reshape(1, nk * n, 2)).reshape(-1, nk, n)
        val = val.transpose(1, 0, 2)
        bphase = np.angle(val)
        bamp = np.abs(val)
        c = self.config
        same_phase = np.abs(wrap_phase(phase - bphase)) < c.background_phase_tolerance
        same_amp = np.abs(np.log((amp + 1e-9) / (bamp + 1e-9))) < c.background_amplitude_tolerance
        out: BoolArray = same_phase & same_amp
        return out

    def _ownership(self, st: _State, obs: _Observation
                   ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Ownerships ``(3, K, F, N)`` (W, S, L), stable and wander residuals, mixture density."""
        sw2 = self.config.sigma_wander**2
        r_s = wrap_phase(obs.phase - st.mu)
        r_w = wrap_phase(obs.phase - st.prev)
        p_s = np.exp(-0.5 * r_s**2 / st.var) / np.sqrt(2.0 * np.pi * st.var)
        p_w = np.where(st.prev_ok, np.exp(-0.5 * r_w**2 / sw2) / np.sqrt(2.0 * np.pi * sw2),
                       1.0 / (2.0 * np.pi))
        # Same sums as stacking and reducing over the component axis, without the (3, ...) temporaries.
        n_w = st.mix[0] * p_w
        n_s = st.mix[1] * p_s
        n_l = st.mix[2] * (1.0 / (2.0 * np.pi))
        tot = n_w + n_s + n_l
        return np.stack([n_w / tot, n_s / tot, n_l / tot]), r_s, r_w, tot

    def _solve_level(self, gray: npt.NDArray[np.float32], lv: _Level, st: _State, theta: FloatArray,
                     prior: FloatArray) -> tuple[FloatArray, _Region]:
        """EM-reweighted Gauss-Newton on the linearised phase constraints of one level."""
        c = self.config
        region = self._region(gray, lv, theta[:, :2])
        lam = self._prior_precision
        max_step = 0.25 * c.filters.wavelength_px * lv.step
        sw2 = c.sigma_wander**2
        qx = lv.grid[:, 0]
        qy = lv.grid[:, 1]
        nk = len(theta)
        busy = np.ones(nk, bool)
        # The background test of the last update stands in for this frame's (it moves slowly).
        first = self._observe(lv, region, theta, st.bg if self._background is not None else None)
        region.first = first
        gx = first.grad[..., 0]
        gy = first.grad[..., 1]
        # Constraint rows: phase gradient times d p / d (tx, ty, a, b); (K, F*N, 4). The gradient of
        # the first iteration is kept: it only sets the step direction, the residuals are re-sampled.
        rows = np.stack([gx, gy, gx * qx + gy * qy, gy * qx - gx * qy], axis=-1).reshape(nk, -1, 4)
        rows_t = np.swapaxes(rows, 1, 2)
        # Priors: predicted motion and small frame-to-frame similarity change (lam), and scale /
        # rotation relative to the initial patch (a joint keeps its size in the image), the latter
        # linearised once per level at the start: (H0, g0) with g(theta) ~ g0 - H0 (theta - theta0).
        theta0 = theta.copy()
        h_prior = np.broadcast_to(np.diag(lam), (nk, 4, 4)).copy()
        g_prior = np.zeros((nk, 4))
        self._shape_prior(theta0, h_prior, g_prior)
        h_shape = h_prior - np.diag(lam)
        for it in range(c.iterations):
            obs = first if it == 0 else self._reobserve(lv, region, theta, first)
            own, r_s, r_w, _ = self._ownership(st, obs)
            w_s = obs.ok * own[1] / st.var
            if c.wander_weight > 0.0:  # the default 0 needs no wander terms
                w_w = (obs.ok & st.prev_ok) * own[0] * (c.wander_weight / sw2)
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
            theta = theta + delta
            busy &= n >= 0.05 * lv.step
            if not busy.any():
                break
        return theta, region

    def _shape_prior(self, theta: FloatArray, hess: FloatArray, rhs: FloatArray) -> None:
        """Add the Gauss-Newton terms of ``(s - 1) / sigma_scale`` and ``angle / sigma_rotation``
        (s, angle of ``A``) to ``hess`` (K, 4, 4) and ``rhs`` (K, 4) in place."""
        c = self.config
        ws = 1.0 / c.prior_sigma_scale**2
        wa = 1.0 / c.prior_sigma_rotation**2
        for k, (p, q) in enumerate(zip(1.0 + theta[:, 2], theta[:, 3])):  # K is small: plain floats
            s2 = float(p * p + q * q)
            s = math.sqrt(s2)
            js = (p / s, q / s)  # d s / d (a, b)
            ja = (-q / s2, p / s2)  # d angle / d (a, b)
            for i in range(2):
                for j in range(2):
                    hess[k, 2 + i, 2 + j] += ws * js[i] * js[j] + wa * ja[i] * ja[j]
                rhs[k, 2 + i] -= ws * (s - 1.0) * js[i] + wa * math.atan2(q, p) * ja[i]

    def _motion(self, gray: npt.NDArray[np.float32], states: list[_State], start: FloatArray,
                prior: FloatArray) -> tuple[FloatArray, list[_Region]]:
        """Coarse-to-fine warp estimate and the regions filtered at each level (reused for the update)."""
        theta = start.copy()
        regions: list[_Region] = [None] * len(self._levels)  # type: ignore[list-item]
        for lv in reversed(self._levels):
            theta, regions[lv.level] = self._solve_level(gray, lv, states[lv.level], theta, prior)
        return theta, regions

    def _update_model(self, states: list[_State], regions: list[_Region], theta: FloatArray,
                      learn: bool) -> tuple[FloatArray, FloatArray]:
        """E-step at the final warp on every level, online M-step if ``learn``; (conf, loglik) (K,)."""
        c = self.config
        alpha = c.forgetting
        conf = np.zeros(len(theta))
        loglik = np.zeros(len(theta))
        for lv, st, region in zip(self._levels, states, regions):
            if region.first is not None:
                obs = self._reobserve(lv, region, theta, region.first, fresh_background=True)
            else:
                obs = self._observe(lv, region, theta)
            own, r_s, _, dens = self._ownership(st, obs)
            ok = obs.ok
            if lv.level == 0:
                wsum = np.maximum(st.amp_ref.sum(axis=(1, 2)), 1e-12)
                conf = np.sum(ok * own[1] * st.amp_ref, axis=(1, 2)) / wsum
                n_ok = np.maximum(ok.sum(axis=(1, 2)), 1)
                loglik = np.sum((np.log(dens) - _LOG_UNIFORM) * ok, axis=(1, 2)) / n_ok
            if not learn:
                continue
            # Unreliable data (no stable phase) count as owned by the lost component.
            own = np.where(ok[None], own, np.array([0.0, 0.0, 1.0])[:, None, None, None])
            st.mix = (1.0 - alpha) * st.mix + alpha * own
            gain = np.where(ok, alpha * own[1] / st.mix[1], 0.0)
            st.mu = wrap_phase(st.mu + gain * r_s)
            st.var = np.maximum((1.0 - gain) * (st.var + gain * r_s**2), c.sigma_stable_min**2)
            st.amp_ref = (1.0 - alpha) * st.amp_ref + alpha * obs.amp * ok
            restart = ok & (st.mix[1] < c.stable_restart)
            if restart.any():
                st.mu = np.where(restart, obs.phase, st.mu)
                st.var = np.where(restart, c.sigma_stable_init**2, st.var)
                st.mix = np.where(restart[None], np.array(c.mix_init)[:, None, None, None], st.mix)
            st.prev = obs.phase
            st.prev_ok = ok
            if obs.background is not None:
                st.bg = obs.background
        return conf, loglik

    # ----------------------------------------------------------------------------------------------
    def initialize(self, image: npt.NDArray[np.generic], centers: npt.ArrayLike) -> None:
        """(Re)start tracks at ``centers`` (J, 2) px in ``image``; rows with NaN are left unchanged."""
        ctr = np.asarray(centers, dtype=np.float64)
        if ctr.shape != (self.n_patches, 2):
            raise ValueError(f"centers must have shape ({self.n_patches}, 2), got {ctr.shape}")
        gray = to_gray(image)
        h, w = gray.shape
        if self._active.any() and (h, w) != self._image_shape:
            raise ValueError(f"image size {(h, w)} differs from the tracked {self._image_shape}")
        self._image_shape = (h, w)
        given = np.all(np.isfinite(ctr), axis=1)
        outside = given & ~((ctr[:, 0] >= 0) & (ctr[:, 0] <= w - 1) & (ctr[:, 1] >= 0) & (ctr[:, 1] <= h - 1))
        if outside.any():
            raise ValueError(f"initial centres {ctr[outside].tolist()} are outside the {w}x{h} image")
        idx = np.flatnonzero(given)
        if not len(idx):
            return
        c = self.config
        theta = np.zeros((len(idx), 4))
        theta[:, :2] = ctr[idx]
        for lv in self._levels:
            obs = self._observe(lv, self._region(gray, lv, theta[:, :2]), theta)
            shape = obs.phase.shape
            bg = obs.background if obs.background is not None else np.zeros(shape, bool)
            lv.put(idx, _State(obs.phase, np.full(shape, c.sigma_stable_init**2),
                               np.broadcast_to(np.array(c.mix_init)[:, None, None, None], (3,) + shape),
                               obs.phase, obs.ok, obs.amp * obs.ok, bg))
        self._theta[idx] = theta
        self._velocity[idx] = 0.0
        self._active[idx] = True
        self._lost[idx] = False
        self._low_count[idx] = 0
        self._last_good[idx] = ctr[idx]

    def _degenerate(self, theta: FloatArray) -> BoolArray:
        h, w = self._image_shape
        s = np.hypot(1.0 + theta[:, 2], theta[:, 3])
        r = self.config.patch_radius_px
        bad: BoolArray = (~np.all(np.isfinite(theta), axis=1)
                          | (np.abs(s - 1.0) > self.config.max_scale_change)
                          | (theta[:, 0] < -r) | (theta[:, 1] < -r) | (theta[:, 0] > w - 1 + r)
                          | (theta[:, 1] > h - 1 + r))
        return bad

    def track(self, image: npt.NDArray[np.generic]) -> PatchEstimates:
        """Estimate every active patch in the next frame and update the appearance models."""
        if not self._active.any():
            raise RuntimeError("WSLTracker.track called before initialize")
        gray = to_gray(image)
        if gray.shape != self._image_shape:
            raise ValueError(f"image size {gray.shape} differs from the initial {self._image_shape}")
        c = self.config
        nj = self.n_patches
        conf = np.zeros(nj)
        loglik = np.zeros(nj)
        idx = np.flatnonzero(self._active & ~self._lost)
        if len(idx):
            states = [lv.take(idx) for lv in self._levels]
            prior = self._theta[idx].copy()
            prior[:, :2] += c.velocity_damping * self._velocity[idx]
            theta, regions = self._motion(gray, states, prior, prior)
            bad = self._degenerate(theta)
            theta[bad] = self._theta[idx][bad]
            k_conf, k_ll = self._update_model(states, regions, theta, learn=True)
            good = idx[~bad]
            for lv, st in zip(self._levels, states):
                sub = _State(st.mu[~bad], st.var[~bad], st.mix[:, ~bad], st.prev[~bad],
                             st.prev_ok[~bad], st.amp_ref[~bad], st.bg[~bad])
                lv.put(good, sub)
            self._velocity[good] = theta[~bad, :2] - self._theta[good, :2]
            self._theta[good] = theta[~bad]
            conf[idx] = np.where(bad, 0.0, k_conf)
            loglik[idx] = k_ll
            # Low stable ownership or a likelihood no better than the lost (uniform) density.
            low = (conf[idx] < c.lost_confidence) | (loglik[idx] < c.lost_log_likelihood)
            self._low_count[idx] = np.where(low, self._low_count[idx] + 1, 0)
            self._lost[idx] = bad | (self._low_count[idx] >= c.lost_frames)
            self._last_good[idx[~low]] = self._theta[idx[~low], :2]
        for j in np.flatnonzero(self._active & self._lost):
            if j in idx:
                continue  # lost in this frame: re-acquisition starts with the next one
            conf[j], loglik[j] = self._reacquire(gray, int(j))
        center = np.where((self._active & ~self._lost)[:, None], self._theta[:, :2], np.nan)
        conf = np.where(self._active & ~self._lost, conf, 0.0)
        scale = np.hypot(1.0 + self._theta[:, 2], self._theta[:, 3])
        rot = np.arctan2(self._theta[:, 3], 1.0 + self._theta[:, 2])
        return PatchEstimates(center, scale, rot, conf, loglik, self._lost | ~self._active)

    # ----------------------------------------------------------------------------------------------
    def search(self, image: npt.NDArray[np.generic], patch: int, center: npt.ArrayLike,
               radius_px: float) -> tuple[FloatArray, float]:
        """Best translation of patch ``patch``'s stable template within ``radius_px`` of ``center``.

        Phase correlation at the coarsest level: score = sum of ``m_s a cos(phase - mu_s)`` over the
        template divided by ``sum m_s a`` (``a`` the datum's reference amplitude), in [-1, 1].
        Returns ``(center (2,) px, score)``.
        """
        if not self._active[patch]:
            raise ValueError(f"patch {patch} has not been initialised")
        gray = to_gray(image)
        lv = self._levels[-1]
        ctr = np.asarray(center, dtype=np.float64).reshape(1, 2)
        r_lv = lv.radius
        rad_lv = int(np.ceil(radius_px / lv.step))
        size = int(8 * np.ceil(2.0 * (r_lv + rad_lv + lv.support + 1) / 8.0))
        region = self._region(gray, lv, ctr, size)
        resp = region.resp[0]
        amp = np.abs(resp)
        floor = self.config.amplitude_threshold * float(amp.mean())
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
        origin = region.origin[0]
        cx = origin[0] + lv.step * (xs + r_lv)
        cy = origin[1] + lv.step * (ys + r_lv)
        score = np.where(np.hypot(cx - ctr[0, 0], cy - ctr[0, 1]) > radius_px, -np.inf, score)
        iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
        norm = max(float(weight.sum()), 1e-12)
        return np.array([cx[iy, ix], cy[iy, ix]]), float(score[iy, ix]) / norm

    def _reacquire(self, gray: npt.NDArray[np.float32], j: int) -> tuple[float, float]:
        """Try to re-acquire lost patch ``j``; returns (confidence, loglik), 0 if still lost."""
        c = self.config
        best, score = self.search(gray, j, self._last_good[j], c.reacquire_radius_px)
        if score < c.reacquire_score:
            return 0.0, 0.0
        idx = np.array([j])
        states = [lv.take(idx) for lv in self._levels]
        start = self._theta[idx].copy()
        start[0, :2] = best
        theta, regions = self._motion(gray, states, start, start)
        if self._degenerate(theta)[0]:
            return 0.0, 0.0
        conf, loglik = self._update_model(states, regions, theta, learn=False)
        if conf[0] < c.reacquire_confidence or loglik[0] < c.reacquire_log_likelihood:
            return 0.0, float(loglik[0])
        conf, loglik = self._update_model(states, regions, theta, learn=True)
        for lv, st in zip(self._levels, states):
            lv.put(idx, st)
        self._theta[j] = theta[0]
        self._velocity[j] = 0.0
        self._lost[j] = False
        self._low_count[j] = 0
        self._last_good[j] = theta[0, :2]
        return float(conf[0]), float(loglik[0])


@dataclass(frozen=True)
class JointObservations:
    """Per-frame output of :class:`MultiJointTracker`, in its name order: ``uv`` (N, 2) px (NaN when
    lost or not initialised), ``confidence`` (N,) in [0, 1], ``lost`` (N,) bool."""

    names: tuple[str, ...]
    uv: FloatArray
    confidence: FloatArray
    lost: BoolArray


class MultiJointTracker:
    """Named joints tracked by one vectorised :class:`WSLTracker` (one patch per joint)."""

    def __init__(self, names: tuple[str, ...], config: WSLConfig | None = None) -> None:
        if not names or len(set(names)) != len(names):
            raise ValueError(f"joint names must be unique and non-empty, got {names!r}")
        self.names = tuple(names)
        self.config = config or WSLConfig()
        self.tracker = WSLTracker(len(self.names), self.config)

    @property
    def initialized(self) -> bool:
        return bool(self.tracker.active.any())

    def initialize(self, image: npt.NDArray[np.generic], uv: npt.ArrayLike) -> None:
        """Start tracks at ``uv`` (N, 2) px in name order; rows with NaN are left as they are."""
        self.tracker.initialize(image, uv)

    def step(self, image: npt.NDArray[np.generic]) -> JointObservations:
        """Track every initialised joint in ``image``."""
        est = self.tracker.track(image)
        return JointObservations(self.names, est.center, est.confidence, est.lost)
