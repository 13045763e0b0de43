"""Robust smoothing of the club's hands point along the shaft over a sliding window of frames.

The tracked shaft *line* is accurate (perpendicular hands errors are ~1 px), but where the hands sit
*along* it slips for single frames or short runs: the visible shaft ends at the trail hand instead of
the lead hand, the edges of a hypothesis stop short over the body, a gap is bridged into the wrong bar.
The hands themselves move smoothly. :func:`robust_quadratic` fits the hands' image trajectory over a
few frames as a quadratic in time by RANSAC over exact three-frame fits (then least squares on the
inliers), and :func:`correct_along_shaft` moves a frame's hands along its own shaft line to the fit
when the frame is an outlier of it; the shaft line itself is never moved.

Units: frames are integer indices, points px ``(u, v)``; arrays are float64.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray


def robust_quadratic(
    t: FloatArray, p: FloatArray, tol: float, min_inliers: int = 4
) -> tuple[FloatArray, NDArray[np.bool_]] | None:
    """Quadratic trajectory ``p(t) = c0 + c1 (t - t0) + c2 (t - t0)^2`` through most of the points.

    ``t`` (N,) float64 frame times (distinct), ``p`` (N, 2) float64 px; ``tol`` px inlier distance.
    Every triple of points is fitted exactly and scored by the truncated quadratic loss (MSAC); the
    best triple's inliers are refitted by least squares. Returns ``(coef (3, 2), inliers (N,) bool)``
    with ``t0 = t.mean()``, or None when fewer than ``min_inliers`` (>= 3) points agree."""
    t = np.asarray(t, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    n = len(t)
    if p.shape != (n, 2) or min_inliers < 3:
        raise ValueError(f"t (N,) and p (N, 2) with min_inliers >= 3 required, got {t.shape}, {p.shape}")
    if n < min_inliers:
        return None
    t0 = float(t.mean())
    a = np.stack([np.ones(n), t - t0, (t - t0) ** 2], axis=1)  # (N, 3)
    tri = np.array(list(combinations(range(n), 3)))  # (M, 3)
    coef = np.linalg.solve(a[tri], p[tri])  # (M, 3, 2): exact fits
    res = np.linalg.norm(a[None, :, :] @ coef - p[None, :, :], axis=2)  # (M, N)
    loss = np.minimum(res, tol) ** 2
    best = int(np.argmin(loss.sum(axis=1)))
    inl = res[best] <= tol
    if int(inl.sum()) < min_inliers:
        return None
    c, *_ = np.linalg.lstsq(a[inl], p[inl], rcond=None)
    inl = np.linalg.norm(a @ c - p, axis=1) <= tol
    if int(inl.sum()) < min_inliers:
        return None
    return np.asarray(c, dtype=np.float64), inl


def evaluate_quadratic(coef: FloatArray, t: FloatArray, t_query: float) -> FloatArray:
    """(2,) px: the fit of :func:`robust_quadratic` (on frame times ``t``) at frame time ``t_query``."""
    d = float(t_query) - float(np.mean(t))
    return np.asarray(coef[0] + coef[1] * d + coef[2] * d * d, dtype=np.float64)


def correct_along_shaft(hands: FloatArray, head: FloatArray, fitted: FloatArray) -> FloatArray:
    """(2,) px: ``hands`` moved along the shaft line ``hands -> head`` to the foot of ``fitted`` on it."""
    d = head - hands
    u = d / max(float(np.hypot(*d)), 1e-9)
    return np.asarray(hands + float((fitted - hands) @ u) * u, dtype=np.float64)
