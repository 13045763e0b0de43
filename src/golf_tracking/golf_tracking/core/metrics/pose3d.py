"""3-D pose error metrics: MPJPE, Procrustes-aligned MPJPE, reprojection error, wrist depth error.

Inputs are joint positions ``(N, J, 3) float64`` in metres in one common frame (the camera optical frame
for the tracker's result) and pixel positions ``(N, J, 2) float64``. Results are in metres or pixels; the
evaluator converts to millimetres. NaN joints (not observed / not fitted) are ignored, never counted as 0:
the averages are over the scored values only, so a fit that returned NaN in most frames would average
its few good frames. Every caller therefore reports :func:`frame_coverage` (frames scored / frames with
truth) next to an average, and treats a frame without a finite estimate as a failure of its own.
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.metrics.errors import MetricsError

__all__ = [
    "depth_errors",
    "frame_coverage",
    "joint_errors",
    "median_reprojection_error",
    "mpjpe",
    "pa_mpjpe",
    "procrustes_align",
    "reprojection_errors",
    "root_align",
    "scored_frames",
    "wrist_depth_error",
]


def _check_pair(pred: FloatArray, gt: FloatArray, dim: int) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(pred, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if g.ndim == 2:
        g = g[None]
    if p.shape != g.shape or p.ndim != 3 or p.shape[-1] != dim:
        raise MetricsError(
            f"pred and gt must both be (N, J, {dim}) (or (J, {dim})); got {np.shape(pred)} and {np.shape(gt)}"
        )
    return p, g


def scored_frames(pred: FloatArray, gt: FloatArray) -> BoolArray:
    """``(N,) bool``: frames with truth (some finite true joint) whose estimate is finite at every joint
    the truth has. ``pred`` and ``gt`` are ``(N, J, D)`` (or ``(J, D)``), any D (3-D metres, 2-D px)."""
    p = np.asarray(pred, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    if p.ndim == 2:
        p = p[None]
    if g.ndim == 2:
        g = g[None]
    if p.shape != g.shape or p.ndim != 3:
        raise MetricsError(f"pred and gt must both be (N, J, D); got {np.shape(pred)} and {np.shape(gt)}")
    truth: BoolArray = np.all(np.isfinite(g), axis=-1)
    ok: BoolArray = np.all(np.isfinite(p), axis=-1) | ~truth
    return np.asarray(np.any(truth, axis=1) & np.all(ok, axis=1))


def frame_coverage(pred: FloatArray, gt: FloatArray) -> tuple[int, int]:
    """(frames scored, frames with truth) of ``(N, J, D)`` arrays (see :func:`scored_frames`); a frame
    with truth but no finite estimate is a missing frame, counted here, never averaged away."""
    g = np.asarray(gt, dtype=np.float64)
    g = g[None] if g.ndim == 2 else g
    with_truth = int(np.sum(np.any(np.all(np.isfinite(g), axis=-1), axis=1)))
    return int(scored_frames(pred, gt).sum()), with_truth


def root_align(points: FloatArray, root_index: int = 0) -> FloatArray:
    """Points ``(N, J, 3)`` with each frame's root joint moved to the origin."""
    pts = np.asarray(points, dtype=np.float64)
    return pts - pts[..., root_index : root_index + 1, :]


def joint_errors(pred: FloatArray, gt: FloatArray, root_index: int | None = 0) -> FloatArray:
    """Per-joint 3-D distance ``(N, J)`` in metres, after root alignment unless ``root_index`` is None."""
    p, g = _check_pair(pred, gt, 3)
    if root_index is not None:
        p, g = root_align(p, root_index), root_align(g, root_index)
    return np.asarray(np.linalg.norm(p - g, axis=-1))


def mpjpe(pred: FloatArray, gt: FloatArray, root_index: int | None = 0) -> float:
    """Mean per-joint position error after root alignment, metres (NaN joints ignored)."""
    err = joint_errors(pred, gt, root_index)
    return float(np.nanmean(err)) if np.isfinite(err).any() else float("nan")


def procrustes_align(pred: FloatArray, gt: FloatArray) -> FloatArray:
    """``pred`` mapped per frame onto ``gt`` by the best similarity (rotation, scale, translation).

    ``(N, J, 3)`` in, ``(N, J, 3)`` out. Umeyama's closed form (reflections excluded); joints NaN in either
    input are excluded from the fit and stay NaN in the output.
    """
    p, g = _check_pair(pred, gt, 3)
    out = np.full_like(p, np.nan)
    for i in range(p.shape[0]):
        ok = np.isfinite(p[i]).all(axis=1) & np.isfinite(g[i]).all(axis=1)
        if ok.sum() < 3:
            continue
        x, y = p[i, ok], g[i, ok]
        mx, my = x.mean(axis=0), y.mean(axis=0)
        xc, yc = x - mx, y - my
        var_x = float((xc**2).sum())
        if var_x <= 0.0:
            continue
        u, s, vt = np.linalg.svd(yc.T @ xc)
        d = np.ones(3)
        if np.linalg.det(u @ vt) < 0:
            d[-1] = -1.0
        rot = u @ np.diag(d) @ vt
        scale = float((s * d).sum()) / var_x
        out[i] = scale * (p[i] - mx) @ rot.T + my
    return out


def pa_mpjpe(pred: FloatArray, gt: FloatArray) -> float:
    """MPJPE after per-frame Procrustes (similarity) alignment, metres."""
    aligned = procrustes_align(pred, gt)
    return mpjpe(aligned, np.asarray(gt, dtype=np.float64).reshape(aligned.shape), root_index=None)


def reprojection_errors(pred_px: FloatArray, gt_px: FloatArray) -> FloatArray:
    """Per-joint 2-D distance ``(N, J)`` in pixels (NaN where either side is NaN)."""
    p, g = _check_pair(pred_px, gt_px, 2)
    return np.asarray(np.linalg.norm(p - g, axis=-1))


def median_reprojection_error(pred_px: FloatArray, gt_px: FloatArray) -> float:
    """Median over frames and joints of the 2-D distance, pixels."""
    err = reprojection_errors(pred_px, gt_px)
    return float(np.nanmedian(err)) if np.isfinite(err).any() else float("nan")


def depth_errors(
    pred: FloatArray, gt: FloatArray, joint_indices: tuple[int, ...], root_index: int = 0,
) -> FloatArray:
    """Error of each joint's depth relative to the root, ``(N, len(joint_indices))`` metres (signed).

    Depth is the camera optical z axis: the motion perpendicular to the image plane that a monocular
    tracker has to infer.
    """
    p, g = _check_pair(pred, gt, 3)
    idx = list(joint_indices)
    dp = p[:, idx, 2] - p[:, root_index : root_index + 1, 2]
    dg = g[:, idx, 2] - g[:, root_index : root_index + 1, 2]
    return np.asarray(dp - dg)


def wrist_depth_error(
    pred: FloatArray, gt: FloatArray, wrist_indices: tuple[int, ...], root_index: int = 0,
) -> float:
    """Mean absolute root-relative depth error of the wrists over the given frames, metres."""
    err = np.abs(depth_errors(pred, gt, wrist_indices, root_index))
    return float(np.nanmean(err)) if np.isfinite(err).any() else float("nan")
