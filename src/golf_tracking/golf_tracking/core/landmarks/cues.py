"""Swing-phase cues from the hands' path given by the landmarks (a second cue next to the club's).

The grip's image path over a swing (``hands_point`` per frame, (N, 2) float64 px, y down) rises to the
top of the backswing, then falls fastest in the downswing just before impact. :func:`top_from_hands`
takes the top as the highest grip position before the fastest downward motion, which keeps the
finish (where the hands are high again) out of the search. On three hand-annotated real clips (two
face-on at 30 and 60 fps, one down the line at 30 fps; ``benchmarks/bench_real_clips.py --landmarks``)
this put the top 1, 3 and 2 frames from the annotated one, with every landmark kept whatever its
confidence: the grip is often partly hidden, which lowers BlazePose's visibility of a wrist without
moving the point much.
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray

__all__ = ["fastest_downswing", "top_from_hands"]


def _y(hands_px: FloatArray) -> FloatArray:
    p = np.asarray(hands_px, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"hands path must be (N >= 3, 2) px, got {p.shape}")
    y = p[:, 1].copy()
    bad = ~np.isfinite(y)
    if bad.all():
        raise ValueError("hands path has no finite point")
    if bad.any():  # fill gaps by linear interpolation over the frame index (ends held)
        idx = np.arange(y.size)
        y[bad] = np.interp(idx[bad], idx[~bad], y[~bad])
    return y


def fastest_downswing(hands_px: FloatArray) -> int:
    """Frame index of the fastest downward grip motion (largest central difference of y)."""
    return int(np.argmax(np.gradient(_y(hands_px))))


def top_from_hands(hands_px: FloatArray) -> int:
    """Frame index of the top of the backswing: the highest grip (smallest y) at or before
    :func:`fastest_downswing`. ``hands_px`` (N, 2) px per frame, NaN where there is no estimate
    (interpolated). Raises ValueError on fewer than 3 frames or no finite point."""
    y = _y(hands_px)
    k = int(np.argmax(np.gradient(y)))
    return int(np.argmin(y[:k + 1]))
