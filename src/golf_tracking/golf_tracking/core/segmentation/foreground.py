"""Foreground segmentation against a background plate that is not perfectly static.

Per frame (all images ``(H, W, 3) uint8`` BGR, or ``(H, W) uint8`` mono; masks ``(H, W) uint8`` with
255 = foreground):

1. *Gain compensation*: a global per-channel gain between frame and plate, estimated as the median of
   the ratio over a sparse pixel grid (the golfer covers a minority of the pixels, so the median is
   the background's ratio). This absorbs slow illumination drift.
2. *Colour differencing with a noise-adaptive threshold*: the summed absolute channel difference to
   the gain-compensated plate is compared with a threshold ``k`` noise standard deviations above what
   sensor noise alone gives, where ``sigma`` is the sensor
   noise estimated each frame from the median absolute deviation of the per-channel differences on the
   same sparse grid (robust to the foreground, which sits in the tails).
3. *Clean-up*: morphological opening (speckle) and closing (thin gaps, e.g. along the club shaft), then
   removal of connected components that are small in absolute terms or next to the largest one (moving
   distractors far from the golfer are usually small).

When no clean plate exists, the background can be learned from the frames: ``learn="median"`` keeps an
approximate running median (each pixel steps towards the frame by ``learn_step`` grey levels per
frame, four times slower where the pixel is foreground, so a golfer standing still at address is
absorbed only slowly while the ghost of whatever was in the first frame fades) or
``learn="mog2"`` uses OpenCV's Gaussian-mixture subtractor.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from golf_tracking.core.config import setting
from golf_tracking.core.segmentation.errors import SegmentationError

__all__ = ["LEARN_MODES", "ForegroundConfig", "ForegroundModel", "mask_iou"]

LEARN_MODES = ("none", "median", "mog2")


@dataclass(frozen=True)
class ForegroundConfig:
    """Parameters of :class:`ForegroundModel` (pixels refer to the processed image). The ``setting``
    fields are the foreground_masking node's parameters; the others are internal constants."""

    threshold_sigmas: float = setting(4.0, "Colour-difference threshold in estimated noise sigmas",
                                      lo=0.5, hi=50.0)  # k
    min_sigma: float = 1.0  # floor on the noise estimate, grey levels (clean synthetic plates)
    min_threshold: float = setting(20.0, "Floor of the summed |channel difference| threshold, grey levels",
                                   lo=0.0, hi=765.0)
    gain_compensation: bool = setting(True, "Compensate global illumination drift (per-channel gain "
                                      "against the plate)")
    open_radius: int = setting(1, "Morphological opening radius, px (0 = off)", lo=0, hi=20)
    close_radius: int = setting(2, "Morphological closing radius, px (0 = off)", lo=0, hi=20)
    min_blob_area: int = setting(60, "Connected components smaller than this are dropped, px",
                                 lo=0, hi=1000000)
    min_blob_fraction: float = setting(0.02, "Components smaller than this fraction of the largest are "
                                       "dropped", lo=0.0, hi=0.99)
    grid_step: int = 8  # px; stride of the sparse grid for gain and noise statistics
    learn: str = setting("none", "Learn the background from the frames when there is no clean plate: "
                         "none | median (running median) | mog2", choices=LEARN_MODES)
    learn_step: float = 1.0  # grey levels per frame of the running-median update
    mog2_history: int = 200

    def __post_init__(self) -> None:
        if self.threshold_sigmas <= 0:
            raise ValueError(f"threshold_sigmas must be > 0, got {self.threshold_sigmas}")
        if self.min_sigma < 0 or self.min_threshold < 0:
            raise ValueError("min_sigma and min_threshold must be >= 0")
        if self.open_radius < 0 or self.close_radius < 0:
            raise ValueError("open_radius and close_radius must be >= 0")
        if self.min_blob_area < 0 or not 0.0 <= self.min_blob_fraction < 1.0:
            raise ValueError("min_blob_area must be >= 0 and min_blob_fraction in [0, 1)")
        if self.grid_step < 1:
            raise ValueError(f"grid_step must be >= 1, got {self.grid_step}")
        if self.learn not in LEARN_MODES:
            raise ValueError(f"learn must be one of {LEARN_MODES}, got {self.learn!r}")
        if self.learn_step <= 0 or self.mog2_history < 1:
            raise ValueError("learn_step must be > 0 and mog2_history >= 1")


def _as3(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        return img[:, :, None]
    return img


def _disk(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


class ForegroundModel:
    """Background subtraction with a plate (or a learned background); see the module docstring.

    ``apply(frame)`` returns the mask; ``last_sigma`` / ``last_gain`` expose the statistics of the last
    frame (for diagnostics). Raises ``ValueError`` on a frame whose size or channel count does not match
    the plate, and ``RuntimeError`` when no plate is set and ``learn == "none"``.
    """

    def __init__(self, config: ForegroundConfig | None = None, background: np.ndarray | None = None):
        self.config = config or ForegroundConfig()
        self._bg: np.ndarray | None = None  # (H, W, C) float32
        self._bg_u8: np.ndarray | None = None  # gain-compensated plate, (H, W, C) uint8
        self._bg_gain = np.ones(3, dtype=np.float32)
        self._bg_grid: np.ndarray | None = None  # plate on the sparse statistics grid, (N, C) float32
        self._plate_u8: np.ndarray | None = None
        self._mog2: cv2.BackgroundSubtractorMOG2 | None = None
        self._open = _disk(self.config.open_radius) if self.config.open_radius > 0 else None
        self._close = _disk(self.config.close_radius) if self.config.close_radius > 0 else None
        self.last_sigma = float("nan")
        self.last_gain: np.ndarray = np.ones(3)
        if background is not None:
            self.set_background(background)

    @property
    def has_background(self) -> bool:
        return self._bg is not None or self.config.learn != "none"

    @property
    def shape(self) -> tuple[int, ...] | None:
        return None if self._bg is None else self._bg.shape

    def set_background(self, background: np.ndarray) -> None:
        """Use ``background`` ((H, W, 3) or (H, W) uint8) as the plate."""
        bg = np.asarray(background)
        if bg.dtype != np.uint8 or bg.ndim not in (2, 3) or (bg.ndim == 3 and bg.shape[2] not in (1, 3)):
            raise SegmentationError(
                f"background must be (H, W) or (H, W, 3) uint8, got {bg.shape} {bg.dtype}"
            )
        self._bg = _as3(bg).astype(np.float32)
        self._bg_u8 = None
        self._bg_grid = None
        self._plate_u8 = None

    def _check(self, frame: np.ndarray) -> np.ndarray:
        f = np.asarray(frame)
        if f.dtype != np.uint8 or f.ndim not in (2, 3) or (f.ndim == 3 and f.shape[2] not in (1, 3)):
            raise SegmentationError(f"frame must be (H, W) or (H, W, 3) uint8, got {f.shape} {f.dtype}")
        f3 = _as3(f)
        if self._bg is not None and f3.shape != self._bg.shape:
            raise SegmentationError(
                f"frame shape {f3.shape[:2]}x{f3.shape[2]} does not match the background "
                f"{self._bg.shape[:2]}x{self._bg.shape[2]}"
            )
        return f3

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """Foreground mask of ``frame``: ``(H, W) uint8``, 255 = foreground."""
        f3 = self._check(frame)
        cfg = self.config
        if cfg.learn == "mog2":
            raw = self._apply_mog2(f3)
        else:
            if self._bg is None:
                if cfg.learn == "none":
                    raise RuntimeError("no background plate set (set_background) and learn == 'none'")
                self._bg = f3.astype(np.float32)
            raw = self._difference(f3)
        mask = self._clean(raw)
        if cfg.learn == "median":
            self._update_median(f3, mask)
        return mask

    def _difference(self, f3: np.ndarray) -> np.ndarray:
        cfg = self.config
        assert self._bg is not None
        bg = self._bg
        ch = f3.shape[2]
        s = cfg.grid_step
        fs = f3[::s, ::s].reshape(-1, ch).astype(np.float32)
        if self._bg_grid is None:
            self._bg_grid = np.ascontiguousarray(bg[::s, ::s].reshape(-1, ch))
        bs = self._bg_grid
        gain = np.ones(ch, dtype=np.float32)
        if cfg.gain_compensation:
            # Dark plate pixels give unstable ratios; flooring them keeps one vectorised median.
            gain = np.median(fs / np.maximum(bs, 16.0), axis=0).astype(np.float32)
        d = fs - bs * gain
        # MAD around the median, per channel, pooled: robust noise sigma in grey levels.
        dev = np.abs(d - np.median(d, axis=0))
        sigma0 = max(float(np.mean(np.median(dev, axis=0))) * 1.4826, 1e-3)
        # second pass without the samples that are clearly foreground (they bias the MAD upward)
        bgs = dev[np.all(dev < 3.0 * sigma0, axis=1)]
        mad = np.median(bgs, axis=0) if len(bgs) > 16 else np.median(dev, axis=0)
        # MAD of a normal truncated at 3 sigma is 0.6715 sigma (vs 0.6745 untruncated)
        sigma = max(float(np.mean(mad)) / 0.6715, cfg.min_sigma)
        self.last_sigma = sigma
        self.last_gain = gain.astype(np.float64)
        # The gain-compensated plate is cached in uint8 and refreshed only when the gain moves, so the
        # per-pixel work is integer absdiff + channel sum (a few ms at 640x480).
        if self._bg_u8 is None or np.max(np.abs(gain - self._bg_gain)) > 4e-3:
            if self._plate_u8 is None:
                self._plate_u8 = np.clip(bg + 0.5, 0, 255).astype(np.uint8)
            lut = np.clip(np.arange(256, dtype=np.float32)[:, None] * gain[None, :] + 0.5, 0, 255)
            lut_u8 = lut.astype(np.uint8)
            if ch == 3:
                self._bg_u8 = cv2.LUT(self._plate_u8, lut_u8.reshape(1, 256, 3))
            else:
                self._bg_u8 = cv2.LUT(self._plate_u8[:, :, 0], lut_u8[:, 0])[:, :, None]
            self._bg_gain = gain
        diff = cv2.absdiff(f3, self._bg_u8)
        # Sum of absolute channel differences: noise alone gives mean ~0.8*sigma*C with sd
        # ~0.6*sigma*sqrt(C); the threshold sits k noise sigmas above that.
        thr = 0.8 * sigma * ch + cfg.threshold_sigmas * 0.6 * sigma * np.sqrt(ch)
        thr = max(thr, cfg.min_threshold)
        if ch == 3:
            c0, c1, c2 = cv2.split(diff)
            l1 = cv2.add(cv2.add(c0, c1), c2)  # saturates at 255, far above any threshold
        else:
            l1 = diff[:, :, 0] if diff.ndim == 3 else diff
        _, raw = cv2.threshold(l1, min(thr, 254.0), 255, cv2.THRESH_BINARY)
        return np.asarray(raw, dtype=np.uint8)

    def _apply_mog2(self, f3: np.ndarray) -> np.ndarray:
        if self._mog2 is None:
            self._mog2 = cv2.createBackgroundSubtractorMOG2(
                history=self.config.mog2_history, detectShadows=False
            )
            if self._bg is not None:  # seed with the plate when there is one
                self._mog2.apply(self._bg.astype(np.uint8), learningRate=1.0)
        raw = self._mog2.apply(f3 if f3.shape[2] == 3 else f3[:, :, 0])
        self.last_sigma = float("nan")
        return np.asarray(np.where(raw > 127, 255, 0).astype(np.uint8))

    def _clean(self, raw: np.ndarray) -> np.ndarray:
        cfg = self.config
        m = raw
        if self._open is not None:
            m = cv2.morphologyEx(m, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, self._close)
        if cfg.min_blob_area > 0 or cfg.min_blob_fraction > 0:
            # Components are labelled on a 2x max-pooled copy (4x fewer pixels, the labelling is the
            # costliest step); the kept labels are mapped back and intersected with the full mask.
            h, w = m.shape
            small = cv2.resize(m, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
            n, labels, stats, _ = cv2.connectedComponentsWithStats(
                (small > 0).astype(np.uint8), connectivity=8
            )
            if n > 1:
                areas = stats[1:, cv2.CC_STAT_AREA] * 4.0
                keep_min = max(float(cfg.min_blob_area), cfg.min_blob_fraction * float(areas.max()))
                keep = np.zeros(n, dtype=np.uint8)
                keep[1:][areas >= keep_min] = 255
                big = cv2.resize(keep[labels], (w // 2 * 2, h // 2 * 2), interpolation=cv2.INTER_NEAREST)
                if big.shape != m.shape:
                    big = cv2.copyMakeBorder(
                        big, 0, h - big.shape[0], 0, w - big.shape[1], cv2.BORDER_REPLICATE
                    )
                m = cv2.bitwise_and(m, big)
        return np.asarray(m, dtype=np.uint8)

    def _update_median(self, f3: np.ndarray, mask: np.ndarray) -> None:
        assert self._bg is not None
        step = np.float32(self.config.learn_step)
        delta = np.sign(f3.astype(np.float32) - self._bg) * step
        # Foreground pixels update 4x slower: a golfer standing still is absorbed only slowly, while the
        # ghost of something that was in the first frame still fades.
        delta[mask > 0] *= 0.25
        self._bg += delta
        self._bg_u8 = None
        self._bg_grid = None
        self._plate_u8 = None


def mask_iou(mask: np.ndarray, truth: np.ndarray) -> float:
    """Intersection over union of two masks (nonzero = foreground); 1.0 when both are empty."""
    a = np.asarray(mask) > 0
    b = np.asarray(truth) > 0
    if a.shape != b.shape:
        raise SegmentationError(f"mask shapes differ: {a.shape} vs {b.shape}")
    union = np.count_nonzero(a | b)
    if union == 0:
        return 1.0
    return float(np.count_nonzero(a & b)) / float(union)
