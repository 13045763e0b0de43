"""Swing-phase cues from the hands' path given by the landmarks (a second cue next to the club's).

The grip's image path over a swing (``hands_point`` per frame, (N, 2) float64 px, y down) rises to the
top of the backswing, then falls fastest in the downswing just before impact. :func:`top_from_hands`
takes the top as the highest grip position before the fastest downward motion, which keeps the
finish (where the hands are high again) out of the search. On three hand-annotated real clips (two
face-on at 30 and 60 fps, one down the line at 30 fps; ``benchmarks/bench_real_clips.py --landmarks``)
this put the top 1, 3 and 2 frames from the annotated one, with every landmark kept whatever its
confidence: the grip is often partly hidden, which lowers BlazePose's visibility of a wrist without
moving the point much.

:func:`phases_from_hands` adds the other key postures from the same path, with thresholds relative to
the swing itself (its height in px, its peak grip speed in px per frame, its downswing in frames),
never in seconds: a slow-motion clip's frame rate says nothing of real time.

* impact: the lowest grip that ends the downswing -- the maximum of y after the fastest downward
  motion, up to where the grip has risen again by ``drop`` x the swing height (top to impact);
* address: the last frame before the takeaway at which the grip is at rest (speed below ``rest`` x
  the peak speed), searched back from the fastest upward motion before the top;
* finish: the first frame after impact from which the grip stays within ``drop`` x the swing height
  for as many frames as the downswing took; none when the clip ends first.
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray

__all__ = ["fastest_downswing", "phases_from_hands", "top_from_hands"]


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


def _filled(hands_px: FloatArray) -> FloatArray:
    """(N, 2) px with gaps filled by linear interpolation over the frame index (ends held)."""
    p = np.asarray(hands_px, dtype=np.float64).copy()
    idx = np.arange(p.shape[0])
    for c in range(2):
        bad = ~np.isfinite(p[:, c])
        if bad.any() and not bad.all():
            p[bad, c] = np.interp(idx[bad], idx[~bad], p[~bad, c])
    return p


def phases_from_hands(hands_px: FloatArray, drop: float = 0.15, rest: float = 0.1) -> dict[str, int]:
    """Key postures (``address``, ``top``, ``impact``, ``finish``: frame index) from the grip's path
    ``hands_px`` (N, 2) px per frame, NaN where unknown (see the module docstring); a posture the path
    does not show is left out. Raises ValueError on fewer than 3 frames or no finite point."""
    y = _y(hands_px)
    p = _filled(hands_px)
    n = y.size
    k = fastest_downswing(hands_px)
    top = int(np.argmin(y[:k + 1]))
    out = {"top": top}
    # impact: the lowest grip after the fastest downswing, before it has risen again
    rising = np.flatnonzero(np.maximum.accumulate(y[k:]) - y[k:] > drop * max(np.ptp(y[: k + 1]), 1.0))
    end = k + (int(rising[0]) if rising.size else n - k)
    impact = k + int(np.argmax(y[k:end]))
    out["impact"] = impact
    height = max(y[impact] - y[top], 1.0)
    speed = np.linalg.norm(np.gradient(p, axis=0), axis=1)
    still = speed < rest * float(speed.max())
    up = int(np.argmin(np.gradient(y)[: top + 1])) if top > 0 else 0
    before = np.flatnonzero(still[: up + 1])
    if before.size:
        out["address"] = int(before[-1])
    span = max(impact - top, 1)
    radius = drop * height
    for f in range(impact + 1, n - span):
        if np.all(np.linalg.norm(p[f:f + span + 1] - p[f], axis=1) <= radius):
            out["finish"] = f
            break
    return {k2: out[k2] for k2 in ("address", "top", "impact", "finish") if k2 in out}
