"""The golfer's silhouette as the club tracker sees it: the foreground mask of a frame, the distance
to the body (the mask with the thin shaft opened away), and walks along lines over the mask.

Masks are ``(H, W) uint8`` (nonzero = foreground); points ``(2,) float64`` px ``(u, v)``, u right,
v down; distances float32 px.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.candidates import Candidates, image_scale
from golf_tracking.core.club.config import ClubConfig

__all__ = [
    "TrackFrame",
    "body_distance",
    "foreground_end",
    "last_on_mask",
    "on_mask_along",
    "onto_foreground",
    "sample",
]


@dataclass
class TrackFrame:
    """One frame inside the tracker's look-ahead: its hypotheses, foreground ``mask``, ``body_dist``
    ((H, W) float32 px, see :func:`body_distance`) and ``image`` (kept for the hands refinement along
    the shaft, :func:`~golf_tracking.core.club.follow.follow_shaft`); any may be None."""

    index: int
    stamp_ns: int
    cands: Candidates
    mask: NDArray[np.uint8] | None = None
    body_dist: NDArray[np.float32] | None = None
    image: NDArray[np.uint8] | None = None
    rows: tuple[int, int] | None = None  # first and last foreground row of ``mask`` (lazy)

    def in_upper_body(self, pt: FloatArray, fraction: float) -> bool:
        """Whether ``pt`` lies in the top ``fraction`` of the foreground's vertical extent."""
        if self.mask is None:
            return False
        top, bottom = self.foreground_rows()
        return bool(pt[1] <= top + fraction * (bottom - top))

    def near_top(self, pt: FloatArray, tol: float) -> bool:
        """Whether ``pt`` lies within ``tol`` px below the foreground's first row (or above it)."""
        if self.mask is None:
            return False
        top, bottom = self.foreground_rows()
        return bottom >= top and bool(pt[1] <= top + tol)

    def foreground_rows(self) -> tuple[int, int]:
        """First and last foreground row of ``mask`` ((0, -1) for an empty one); needs a mask."""
        assert self.mask is not None
        if self.rows is None:
            r = np.flatnonzero(self.mask.any(axis=1))
            self.rows = (int(r[0]), int(r[-1])) if len(r) else (0, -1)
        return self.rows


def on_mask_along(
    mask: NDArray[np.uint8], start: FloatArray, u: FloatArray, ks: FloatArray
) -> NDArray[np.bool_]:
    """(len(ks),) bool: whether ``mask`` is foreground at the pixels nearest ``start + k * u`` ((2,) px
    and a direction; ``ks`` px along it); False outside the image."""
    h, w = mask.shape
    pts = np.rint(start[None, :] + ks[:, None] * u[None, :]).astype(np.int64)
    ok = (pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)
    fg = np.zeros(len(ks), dtype=bool)
    fg[ok] = mask[pts[ok, 1], pts[ok, 0]] > 0
    return fg


def last_on_mask(mask: NDArray[np.uint8] | None, start: FloatArray, end: FloatArray) -> FloatArray | None:
    """(2,) px: the last foreground pixel of ``mask`` on the segment ``start -> end`` walking from
    ``start``, which must be on the foreground; None otherwise (or without a mask)."""
    if mask is None:
        return None
    d = end - start
    ks = np.arange(0.0, float(np.hypot(*d)) + 1.0)
    u = d / max(float(ks[-1]), 1e-9)
    fg = on_mask_along(mask, start, u, ks)
    if not fg[0]:
        return None
    return np.asarray(start + float(ks[int(np.flatnonzero(fg)[-1])]) * u, dtype=np.float64)


def foreground_end(
    mask: NDArray[np.uint8], start: FloatArray, u: FloatArray, reach: float, gap: float
) -> FloatArray | None:
    """(2,) px: the last foreground pixel of ``mask`` walking from ``start`` along the unit ``u``
    across gaps of up to ``gap`` px, when the foreground starts within ``gap`` of ``start`` and ends
    within ``reach`` px of it; None otherwise (it goes on further: an arm, the body)."""
    ks = np.arange(0.0, reach + gap + 1.0)
    idx = np.flatnonzero(on_mask_along(mask, start, u, ks))
    if len(idx) == 0 or idx[0] > gap:
        return None
    brk = np.flatnonzero(np.diff(idx) > gap + 1)
    last = int(idx[brk[0]]) if len(brk) else int(idx[-1])
    if last > reach or (len(brk) == 0 and last >= len(ks) - 1 - gap):
        return None
    return np.asarray(start + float(ks[last]) * u, dtype=np.float64)


def onto_foreground(mask: NDArray[np.uint8] | None, hands: FloatArray, head: FloatArray) -> FloatArray | None:
    """(2,) px: ``hands`` moved along the shaft toward ``head`` onto the first foreground pixel, when it
    lies off the foreground ``mask`` ((H, W) uint8, nonzero = foreground); None when it is on it (or
    there is no mask, or no foreground within half the shaft)."""
    if mask is None or mask.size == 0:
        return None
    d = head - hands
    length = float(np.hypot(*d))
    if length < 1.0:
        return None
    ks = np.arange(0.0, 0.5 * length)
    fg = on_mask_along(mask, hands, d / length, ks)
    if fg[0] or not fg.any():
        return None
    return np.asarray(hands + float(ks[int(np.argmax(fg))]) * (d / length), dtype=np.float64)


def sample(img: NDArray[np.float32], pt: FloatArray) -> float:
    """Value of ``img`` (H, W) at the pixel nearest ``pt`` ((2,) px), clamped to the image."""
    h, w = img.shape
    x = min(max(int(round(pt[0])), 0), w - 1)
    y = min(max(int(round(pt[1])), 0), h - 1)
    return float(img[y, x])


def body_distance(mask: NDArray[np.uint8], config: ClubConfig | None = None) -> NDArray[np.float32] | None:
    """Distance (px, (H, W) float32) to the golfer's body: the largest blob of the foreground mask once
    thin parts (the shaft) are opened away, so the club head is not part of it. None for an empty mask.
    Computed at half resolution (it only ranks the two ends of a shaft)."""
    cfg = config or ClubConfig()
    h, w = mask.shape
    small = cv2.resize(
        (mask > 0).astype(np.uint8), (max(w // 2, 1), max(h // 2, 1)), interpolation=cv2.INTER_NEAREST
    )
    s = image_scale(h) / 2.0
    k = max(3, int(round(cfg.refine.body_open_px * s)) | 1)
    body = cv2.morphologyEx(small, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(body, connectivity=8)
    if n < 2:
        return None
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    outside = np.where(labels == big, 0, 255).astype(np.uint8)
    dist = cv2.distanceTransform(outside, cv2.DIST_L2, 3) * 2.0
    return np.asarray(cv2.resize(dist, (w, h), interpolation=cv2.INTER_NEAREST), dtype=np.float32)
