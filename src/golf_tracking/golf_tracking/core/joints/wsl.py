"""WSL robust online appearance tracker (head, knees, ankles).

Written from Jepson, Fleet & El-Maraghi, "Robust Online Appearance Models for Visual Tracking",
IEEE Transactions on Pattern Analysis and Machine Intelligence 25(10):1296-1311, 2003.

The appearance of a patch is the vector of phases of complex band-pass filter responses
(:mod:`golf_tracking.core.joints.filters`) sampled on a grid of template points, at every level of a
small image pyramid; the responses of each region of interest are computed in demodulated form on a
coarser grid (:func:`~golf_tracking.core.joints.filters.filter_regions_demodulated`: smaller inverse
transforms, better interpolation). Every datum ``d`` (one filter at one template point) has its own three-part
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
scale and rotation relative to the initial patch) and a hard bound on the scale (a joint keeps its
size in the image). The stable component dominates the motion estimate (the wandering term's weight
is 0 by default); data whose amplitude is small or whose phase gradient is far from the filter tuning
(near phase singularities) are ignored, as in the paper, and so are data that match a clean
background plate when one is given (:meth:`WSLTracker.set_background`).

Confidence of a track = amplitude-weighted stable ownership of the finest-level data. A track whose
data likelihood (relative to the uniform density) or confidence stays low for several frames, or
whose warp degenerates, is flagged lost; a lost track is re-acquired by searching a neighbourhood
with the frozen stable template (phase correlation at the coarsest level) and accepted when the
refined track is confident again. :class:`MultiJointTracker` names the patches and reports a joint
declared hidden at initialisation (its patch shows a nearer joint) as occluded while the patches
still coincide.

Coordinates: image pixels ``(u, v) = (x, y)``, u right, v down, origin at the centre of the top-left
pixel, float64 px. Images: ``(H, W)`` grey or ``(H, W, 3)`` BGR, uint8 or float.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.joints.filters import (
    FINE_SPACING,
    Demodulated,
    FilterBankConfig,
    band_side,
    demodulated_phase,
    demodulated_phase_gradient,
    filter_regions,
    filter_regions_demodulated,
    sample_values,
    wrap_phase,
)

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
    # Hard bound on the warp's scale relative to the initial patch. A joint keeps its size in the
    # image (fixed camera: the synthetic swings' perspective scale stays within 5 %), but the data
    # outweigh the soft scale prior: down the line the near knee's patch, whose template holds the far
    # leg's edge, stretched to 1.5 to span both legs as they separated (10 px off, flagged lost).
    scale_limit: float = 0.1
    lost_confidence: float = 0.0
    lost_log_likelihood: float = 0.1
    lost_frames: int = 6
    reacquire_radius_px: int = 24
    reacquire_score: float = 0.35
    reacquire_confidence: float = 0.3
    reacquire_log_likelihood: float = 0.5
    background_phase_tolerance: float = 0.5
    background_amplitude_tolerance: float = 0.4
    # Patches whose centres are closer than this many patch radii share most of their pixels
    # (MultiJointTracker: a hidden joint's patch there is no evidence of it).
    shared_radius: float = 1.5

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
            (0.0 < self.scale_limit < 1.0, "scale_limit must be in (0, 1)"),
            (0.0 <= self.lost_confidence < 1.0, "lost_confidence must be in [0, 1)"),
            (self.lost_frames >= 1, "lost_frames must be >= 1"),
            (self.reacquire_radius_px >= 1, "reacquire_radius_px must be >= 1"),
            (-1.0 <= self.reacquire_score <= 1.0, "reacquire_score must be in [-1, 1]"),
            (0.0 <= self.reacquire_confidence <= 1.0, "reacquire_confidence must be in [0, 1]"),
            (0.0 <= self.background_phase_tolerance <= np.pi,
             "background_phase_tolerance must be in [0, pi]"),
            (self.background_amplitude_tolerance >= 0.0, "background_amplitude_tolerance must be >= 0"),
            (self.shared_radius > 0.0, "shared_radius must be > 0"),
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


_Frame = npt.NDArray[np.uint8] | npt.NDArray[np.float32]


def _crop_source(image: npt.NDArray[np.generic]) -> _Frame:
    """The frame the tracker crops its regions from: uint8 grey or BGR as given (each crop is
    converted to grey on its own, the same pixels as :func:`to_gray` of the whole frame at a fraction
    of the cost), anything else as :func:`to_gray`."""
    if image.dtype == np.uint8 and (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        return image.astype(np.uint8, copy=False)
    return to_gray(image)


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
        self.state = _State(np.zeros(shape), np.ones(shape), np.zeros((3,) + shape), np.zeros(shape),
                            np.zeros(shape, bool), np.zeros(shape), np.zeros(shape, bool))

    def take(self, idx: npt.NDArray[np.intp]) -> _State:
        """The state of patches ``idx``: copies, or the arrays themselves (in a new :class:`_State`)
        when ``idx`` is every patch; the update rebinds a state's arrays, never writes into them."""
        s = self.state
        if len(idx) == len(s.mu):
            return dataclasses.replace(s)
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
    resp: Demodulated  # filter responses of the (K, S, S) level ROIs
    origin: FloatArray  # (K, 2) full-res px of ROI pixel (0, 0)
    size: int  # S, ROI side in level px
    floor: FloatArray | None = None  # (K,) amplitude below which phase is unreliable (first observe)
    first: _Observation | None = None  # the motion solve's first observation in this region
    mixture: _Mixture | None = None  # the state's density constants during the motion solve


@dataclass
class _Mixture:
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
class _Observation:
    phase: FloatArray  # (K, F, N)
    amp: FloatArray  # (K, F, N)
    gx: FloatArray  # (K, F, N) phase gradient, rad per full-res px
    gy: FloatArray
    ok: BoolArray  # (K, F, N) usable datum
    okf: FloatArray  # (K, F, N) ok as 0.0 / 1.0 (float products are several times faster than bool)
    raw_ok: BoolArray  # (K, F, N) amplitude, frequency and border tests only (before the plate)
    background: BoolArray | None = None  # (K, F, N) datum matches the background plate


def _warp_points(lv: _Level, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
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
    def _region(self, src: _Frame, lv: _Level, centers: FloatArray) -> _Region:
        """Filtered level ROIs centred near ``centers`` (K, 2) px in ``src``."""
        crops, origin = self._crops(src, lv, centers, lv.size)
        resp = filter_regions_demodulated(crops, self.config.filters, (lv.band, lv.band))
        return _Region(resp, origin, lv.size)

    @staticmethod
    def _crops(src: _Frame, lv: _Level, centers: FloatArray, side: int
               ) -> tuple[npt.NDArray[np.float32], FloatArray]:
        """Grey level ROIs ``(K, side, side)`` float32 centred near ``centers`` (K, 2) px in ``src``
        (a frame as returned by :func:`_crop_source`) and their origins (K, 2), full-res px of ROI
        pixel (0, 0)."""
        full = side * (2**lv.level)
        origin = np.round(centers) - full // 2
        crops = np.empty((len(centers), side, side), np.float32)
        h, w = src.shape[:2]
        for i, o in enumerate(origin):
            x0, y0 = int(o[0]), int(o[1])
            xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + full, w), min(y0 + full, h)
            if xa >= xb or ya >= yb:
                raise ValueError(f"region at {o.tolist()} lies outside the {w}x{h} frame")
            crop: npt.NDArray[np.generic] = src[ya:yb, xa:xb]
            if crop.ndim == 3:
                crop = cv2.cvtColor(src[ya:yb, xa:xb], cv2.COLOR_BGR2GRAY)
            if (xb - xa, yb - ya) != (full, full):  # off the frame: replicate its border
                crop = cv2.copyMakeBorder(crop.astype(src.dtype, copy=False), ya - y0, y0 + full - yb,
                                          xa - x0, x0 + full - xb, cv2.BORDER_REPLICATE)
            level_crop = crop.astype(np.float32, copy=False)
            for _ in range(lv.level):
                level_crop = np.asarray(cv2.pyrDown(level_crop), np.float32)
            crops[i] = level_crop
        return crops, origin

    def _observe(self, lv: _Level, region: _Region, theta: FloatArray,
                 background: BoolArray | None = None) -> _Observation:
        """Phase data at the warped template points. ``background`` (K, F, N): reuse this datum
        background classification instead of recomputing it (inner Gauss-Newton iterations)."""
        px, py = _warp_points(lv, theta)
        x = (px - region.origin[:, 0:1]) / lv.step
        y = (py - region.origin[:, 1:2]) / lv.step
        phase, amp, gx, gy = demodulated_phase_gradient(region.resp, x, y)
        ex = gx - lv.kvec[:, 0:1]
        ey = gy - lv.kvec[:, 1:2]
        tol = (self.config.frequency_tolerance * lv.kmag) ** 2
        if region.floor is None:  # relative to the patch's mean amplitude at the first look
            region.floor = self.config.amplitude_threshold * amp.mean(axis=(1, 2))
        raw = ((amp > region.floor[:, None, None]) & (ex * ex + ey * ey < tol)
               & self._interior(lv, region, x, y)[:, None, :])
        if background is None and self._background is not None:
            background = self._matches_background(lv, px, py, phase, amp)
        ok = raw & ~background if background is not None else raw
        inv_step = 1.0 / lv.step
        return _Observation(phase, amp, gx * inv_step, gy * inv_step, ok, ok.astype(np.float64), raw,
                            background)

    @staticmethod
    def _interior(lv: _Level, region: _Region, x: FloatArray, y: FloatArray) -> BoolArray:
        """(K, N) bool: level ROI points ``x``, ``y`` far enough from the ROI border for the
        circular filtering to be exact."""
        lo = lv.support
        hi = region.size - 1 - lo
        out: BoolArray = (x >= lo) & (x <= hi) & (y >= lo) & (y <= hi)
        return out

    def _reobserve(self, lv: _Level, region: _Region, theta: FloatArray, first: _Observation,
                   fresh_background: bool = False) -> _Observation:
        """Observation at moved points that keeps the phase gradients and frequency test of
        ``first`` (they steer Gauss-Newton and flag singular phase, both attached to the structure the
        template point sits on) and its background test unless ``fresh_background``."""
        px, py = _warp_points(lv, theta)
        x = (px - region.origin[:, 0:1]) / lv.step
        y = (py - region.origin[:, 1:2]) / lv.step
        phase, amp = demodulated_phase(region.resp, x, y)
        assert region.floor is not None
        keep = (amp > region.floor[:, None, None]) & self._interior(lv, region, x, y)[:, None, :]
        raw = first.raw_ok & keep
        background = first.background
        if fresh_background and self._background is not None:
            background = self._matches_background(lv, px, py, phase, amp)
            ok = raw & ~background
        else:
            ok = first.ok & keep  # first.ok = first.raw_ok & ~first.background
        return _Observation(phase, amp, first.gx, first.gy, ok, ok.astype(np.float64), raw, background)

    def _matches_background(self, lv: _Level, px: FloatArray, py: FloatArray, phase: FloatArray,
                            amp: FloatArray) -> BoolArray:
        """(K, F, N) bool: the datum at image points ``px``, ``py`` (K, N) equals the background
        plate's response there."""
        assert self._background is not None
        plate = self._background[lv.level]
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

    def _mixture(self, st: _State) -> _Mixture:
        """Density constants of state ``st`` (fixed during one frame's motion solve)."""
        sw2 = self.config.sigma_wander**2
        inv_var = 1.0 / st.var
        w_norm = np.where(st.prev_ok, st.mix[0] / math.sqrt(2.0 * np.pi * sw2), 0.0)
        w_flat = np.where(st.prev_ok, 0.0, st.mix[0] * (1.0 / (2.0 * np.pi)))
        l_flat = st.mix[2] * (1.0 / (2.0 * np.pi))
        return _Mixture(-0.5 * inv_var, st.mix[1] / np.sqrt(2.0 * np.pi * st.var), inv_var, w_norm,
                        w_flat, l_flat, w_flat + l_flat)

    def _densities(self, st: _State, mx: _Mixture, obs: _Observation
                   ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(n_s, n_w, tot, r_s, r_w)`` (K, F, N): the weighted S density, the Gaussian part of the
        weighted W density, the mixture density and the stable and wander residuals (rad)."""
        # In place on temporaries: at these sizes the allocations cost as much as the arithmetic.
        r_s = wrap_phase(obs.phase - st.mu, inplace=True)
        r_w = wrap_phase(obs.phase - st.prev, inplace=True)
        n_s = r_s * r_s
        n_s *= mx.s_coef
        np.exp(n_s, out=n_s)
        n_s *= mx.s_norm
        n_w = r_w * r_w
        n_w *= -0.5 / self.config.sigma_wander**2
        np.exp(n_w, out=n_w)
        n_w *= mx.w_norm
        tot = n_s + n_w
        tot += mx.flat
        return n_s, n_w, tot, r_s, r_w

    def _solve_level(self, src: _Frame, lv: _Level, st: _State, theta: FloatArray,
                     prior: FloatArray) -> tuple[FloatArray, _Region]:
        """EM-reweighted Gauss-Newton on the linearised phase constraints of one level."""
        c = self.config
        region = self._region(src, lv, theta[:, :2])
        lam = self._prior_precision
        max_step = 0.25 * c.filters.wavelength_px * lv.step
        sw2 = c.sigma_wander**2
        qx = lv.qx
        qy = lv.qy
        nk = len(theta)
        busy = np.ones(nk, bool)
        # The background test of the last update stands in for this frame's (it moves slowly).
        first = self._observe(lv, region, theta, st.bg if self._background is not None else None)
        region.first = first
        mx = region.mixture = self._mixture(st)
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
        self._shape_prior(theta0, h_prior, g_prior)
        h_shape = h_prior - np.diag(lam)
        for it in range(c.iterations):
            obs = first if it == 0 else self._reobserve(lv, region, theta, first)
            n_s, n_w, tot, r_s, r_w = self._densities(st, mx, obs)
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
            theta = self._limit_scale(theta + delta)
            busy &= n >= 0.05 * lv.step
            if not busy.any():
                break
        return theta, region

    def _limit_scale(self, theta: FloatArray) -> FloatArray:
        """``theta`` (K, 4) with the scale of ``A`` projected into ``1 +- scale_limit`` (rotation kept;
        in place). Inside the Gauss-Newton loop, so the translation adapts to the bounded scale."""
        lim = self.config.scale_limit
        p = 1.0 + theta[:, 2]
        s = np.maximum(np.hypot(p, theta[:, 3]), 1e-12)
        f = np.clip(s, 1.0 - lim, 1.0 + lim) / s
        theta[:, 2] = p * f - 1.0
        theta[:, 3] *= f
        return theta

    def _shape_prior(self, theta: FloatArray, hess: FloatArray, rhs: FloatArray) -> None:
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

    def _motion(self, src: _Frame, states: list[_State], start: FloatArray,
                prior: FloatArray) -> tuple[FloatArray, list[_Region]]:
        """Coarse-to-fine warp estimate and the regions filtered at each level (reused for the update)."""
        theta = start.copy()
        regions: list[_Region] = [None] * len(self._levels)  # type: ignore[list-item]
        for lv in reversed(self._levels):
            theta, regions[lv.level] = self._solve_level(src, lv, states[lv.level], theta, prior)
        return theta, regions

    def _update_model(self, states: list[_State], regions: list[_Region], theta: FloatArray,
                      learn: bool) -> tuple[FloatArray, FloatArray]:
        """E-step at the final warp on every level, online M-step if ``learn``; (conf, loglik) (K,)."""
        c = self.config
        alpha = c.forgetting
        conf = np.zeros(len(theta))
        loglik = np.zeros(len(theta))
        for lv, st, region in zip(self._levels, states, regions):
            assert region.first is not None and region.mixture is not None  # set by _solve_level
            mx = region.mixture
            obs = self._reobserve(lv, region, theta, region.first, fresh_background=True)
            n_s, n_w, tot, r_s, _ = self._densities(st, mx, obs)
            okf = obs.okf
            inv_tot = 1.0 / tot
            own_s = n_s * inv_tot * okf  # unreliable data (no stable phase) are owned by L alone
            if lv.level == 0:
                wsum = np.maximum(st.amp_ref.sum(axis=(1, 2)), 1e-12)
                conf = np.sum(own_s * st.amp_ref, axis=(1, 2)) / wsum
                n_ok = np.maximum(okf.sum(axis=(1, 2)), 1.0)
                loglik = np.sum((np.log(tot) - _LOG_UNIFORM) * okf, axis=(1, 2)) / n_ok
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

    # ----------------------------------------------------------------------------------------------
    def initialize(self, image: npt.NDArray[np.generic], centers: npt.ArrayLike) -> None:
        """(Re)start tracks at ``centers`` (J, 2) px in ``image``; rows with NaN are left unchanged."""
        ctr = np.asarray(centers, dtype=np.float64)
        if ctr.shape != (self.n_patches, 2):
            raise ValueError(f"centers must have shape ({self.n_patches}, 2), got {ctr.shape}")
        src = _crop_source(image)
        h, w = src.shape[:2]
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
            obs = self._observe(lv, self._region(src, lv, theta[:, :2]), theta)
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
        """(K,) bool: warp not finite or its centre beyond a patch radius off the frame."""
        h, w = self._image_shape
        r = self.config.patch_radius_px
        bad: BoolArray = (~np.all(np.isfinite(theta), axis=1)
                          | (theta[:, 0] < -r) | (theta[:, 1] < -r) | (theta[:, 0] > w - 1 + r)
                          | (theta[:, 1] > h - 1 + r))
        return bad

    def track(self, image: npt.NDArray[np.generic]) -> PatchEstimates:
        """Estimate every active patch in the next frame and update the appearance models."""
        if not self._active.any():
            raise RuntimeError("WSLTracker.track called before initialize")
        src = _crop_source(image)
        if src.shape[:2] != self._image_shape:
            raise ValueError(f"image size {src.shape[:2]} differs from the initial {self._image_shape}")
        c = self.config
        nj = self.n_patches
        conf = np.zeros(nj)
        loglik = np.zeros(nj)
        idx = np.flatnonzero(self._active & ~self._lost)
        if len(idx):
            states = [lv.take(idx) for lv in self._levels]
            prior = self._theta[idx].copy()
            prior[:, :2] += c.velocity_damping * self._velocity[idx]
            theta, regions = self._motion(src, states, prior, prior)
            bad = self._degenerate(theta)
            theta[bad] = self._theta[idx][bad]
            k_conf, k_ll = self._update_model(states, regions, theta, learn=True)
            good = idx[~bad]
            for lv, st in zip(self._levels, states):
                if len(good) == nj:  # every patch updated: the new arrays are the state
                    lv.state = st
                    continue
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
            conf[j], loglik[j] = self._reacquire(src, int(j))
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
        src = _crop_source(image)
        lv = self._levels[-1]
        ctr = np.asarray(center, dtype=np.float64).reshape(1, 2)
        r_lv = lv.radius
        rad_lv = int(np.ceil(radius_px / lv.step))
        size = int(8 * np.ceil(2.0 * (r_lv + rad_lv + lv.support + 1) / 8.0))
        crops, origins = self._crops(src, lv, ctr, size)
        resp = filter_regions(crops, self.config.filters)[0]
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
        origin = origins[0]
        cx = origin[0] + lv.step * (xs + r_lv)
        cy = origin[1] + lv.step * (ys + r_lv)
        score = np.where(np.hypot(cx - ctr[0, 0], cy - ctr[0, 1]) > radius_px, -np.inf, score)
        iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
        norm = max(float(weight.sum()), 1e-12)
        return np.array([cx[iy, ix], cy[iy, ix]]), float(score[iy, ix]) / norm

    def _reacquire(self, src: _Frame, j: int) -> tuple[float, float]:
        """Try to re-acquire lost patch ``j``; returns (confidence, loglik), 0 if still lost."""
        c = self.config
        best, score = self.search(src, j, self._last_good[j], c.reacquire_radius_px)
        if score < c.reacquire_score:
            return 0.0, 0.0
        idx = np.array([j])
        states = [lv.take(idx) for lv in self._levels]
        start = self._theta[idx].copy()
        start[0, :2] = best
        theta, regions = self._motion(src, states, start, start)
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
    lost or not initialised), ``confidence`` (N,) in [0, 1], ``lost`` (N,) bool, ``occluded`` (N,)
    bool (a position is reported but it is not evidence of this joint: confidence 0)."""

    names: tuple[str, ...]
    uv: FloatArray
    confidence: FloatArray
    lost: BoolArray
    occluded: BoolArray


class MultiJointTracker:
    """Named joints tracked by one vectorised :class:`WSLTracker` (one patch per joint).

    A joint can be declared *hidden* at initialisation (its patch shows another, nearer joint, e.g.
    the far knee behind the near one down the line; see
    :func:`golf_tracking.core.joints.address_init.hidden_at_address`). Its patch is tracked like any other,
    but while it stays within :attr:`shared_radius_px` of another joint's patch the two share most of
    their pixels, so it is no independent evidence: the joint is reported ``occluded`` with
    confidence 0. Once its patch has moved away from every other one it holds its own structure and
    reports its confidence again.
    """

    def __init__(self, names: tuple[str, ...], config: WSLConfig | None = None) -> None:
        if not names or len(set(names)) != len(names):
            raise ValueError(f"joint names must be unique and non-empty, got {names!r}")
        self.names = tuple(names)
        self.config = config or WSLConfig()
        self.tracker = WSLTracker(len(self.names), self.config)
        self._hidden = np.zeros(len(self.names), bool)

    @property
    def initialized(self) -> bool:
        return bool(self.tracker.active.any())

    @property
    def shared_radius_px(self) -> float:
        """Patch centres closer than this (px) share most of their pixels."""
        return self.config.shared_radius * self.config.patch_radius_px

    def initialize(self, image: npt.NDArray[np.generic], uv: npt.ArrayLike,
                   hidden: npt.ArrayLike | None = None) -> None:
        """Start tracks at ``uv`` (N, 2) px in name order; rows with NaN are left as they are.
        ``hidden`` (N,) bool: joints whose initial patch shows another joint (default none)."""
        pts = np.asarray(uv, dtype=np.float64)
        flags = np.zeros(len(self.names), bool) if hidden is None else np.asarray(hidden, dtype=bool)
        if flags.shape != (len(self.names),):
            raise ValueError(f"hidden must have shape ({len(self.names)},), got {flags.shape}")
        self.tracker.initialize(image, pts)
        given = np.all(np.isfinite(pts), axis=1)
        self._hidden[given] = flags[given]

    def occluded(self, uv: npt.ArrayLike) -> BoolArray:
        """(N,) bool: hidden joints whose position ``uv`` (N, 2) px is within
        :attr:`shared_radius_px` of another joint's."""
        p = np.asarray(uv, dtype=np.float64)
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        out: BoolArray = self._hidden & np.any(np.nan_to_num(d, nan=np.inf) < self.shared_radius_px, axis=1)
        return out

    def step(self, image: npt.NDArray[np.generic]) -> JointObservations:
        """Track every initialised joint in ``image``."""
        est = self.tracker.track(image)
        occluded = self.occluded(est.center)
        return JointObservations(self.names, est.center, np.where(occluded, 0.0, est.confidence), est.lost,
                                 occluded)
