"""Frames with no hypothesis on the DP's path (the shaft is a motion blur near impact, or behind the
head at the top): bridged by cubic Hermite interpolation of the shaft angle and hands point between
the neighbouring detections, else extrapolated. Where no detection follows in the look-ahead, the
bridge extrapolates the emitted hands (a quadratic over the last frames, while it stays on the
silhouette), not the DP's own hands, which there are a shaft piece's end above the head.

Points ``(2,) float64`` px, angles rad (unwrapped), frames are integer indices; ``s`` is the image's
:func:`~golf_tracking.core.club.candidates.image_scale`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.dp import DPNode, TrackState
from golf_tracking.core.club.refine import crown_hands, hands_point
from golf_tracking.core.club.silhouette import TrackFrame, sample

__all__ = ["Bridged", "bridge", "extrapolate_output"]

#: (hands (2,) px, head (2,) px, angle rad, confidence) of a bridged frame
Bridged = tuple[FloatArray, FloatArray, float, float]


def extrapolate_output(
    frame: TrackFrame, emitted: Sequence[tuple[int, FloatArray]], config: ClubConfig, s: float
) -> FloatArray | None:
    """(2,) px: the emitted hands ``(frame index, hands)`` of the last frames extrapolated to ``frame``
    by a least-squares quadratic in time; None without ``output_min`` of them in the last
    ``output_window`` frames or when the fit runs off the silhouette (the DP's extrapolation then
    stays; moving the fit onto the nearest body pixel instead held the hands at the crown for frames
    past the top). Face-on at the top the DP's own hands are a shaft piece's end above the head (the
    output has them at the fists, :func:`crown_hands`) and drift further off the silhouette, and
    their velocity there is the piece's jitter, while the hands reverse into the downswing."""
    r = config.refine
    index = frame.index
    obs = [(i, h) for i, h in emitted if index - i <= r.output_window]
    if len(obs) < r.output_min or frame.body_dist is None:
        return None
    t = np.array([float(i - index) for i, _ in obs])
    coef = np.polyfit(t, np.array([h for _, h in obs]), 2)  # (3, 2), highest power first
    out = np.asarray(coef[-1], dtype=np.float64)  # the fit at t = 0
    # the hands are on the silhouette: a fit that runs off it (the fast downswing) is not used
    return out if sample(frame.body_dist, out) <= config.gates.attach_px * s else None


def bridge(
    frame: TrackFrame,
    ahead: Sequence[DPNode],
    state: TrackState,
    last: tuple[int, FloatArray, FloatArray, float],
    emitted: Sequence[tuple[int, FloatArray]],
    config: ClubConfig,
    s: float,
) -> Bridged:
    """Estimate for ``frame`` without a detection: cubic Hermite interpolation between the last
    detection ``last`` (frame index, DP hands, head, angle) and the next one on the look-ahead path
    ``ahead``, else extrapolation with a velocity decaying by ``bridge_decay`` per frame (a long gap
    must not run away) from ``state``'s velocities; the emitted hands ``emitted`` are extrapolated
    instead when they can be (:func:`extrapolate_output`)."""
    r = config.refine
    last_index, last_hands, last_head, last_angle = last
    nxt = next((n for n in ahead if n.cand >= 0), None)
    length = float(np.hypot(*(last_head - last_hands)))
    if nxt is not None:
        span = float(nxt.index - last_index)
        t = (frame.index - last_index) / span
        h00 = 2 * t**3 - 3 * t**2 + 1
        h10 = t**3 - 2 * t**2 + t
        h01 = -2 * t**3 + 3 * t**2
        h11 = t**3 - t**2
        ang = h00 * last_angle + h10 * span * state.omega + h01 * nxt.angle + h11 * span * nxt.omega
        hands = h00 * last_hands + h10 * span * state.hands_vel + h01 * nxt.hands + h11 * span * nxt.hands_vel
        length = (1 - t) * length + t * nxt.length
        conf = r.bridge_confidence
    else:
        dt = frame.index - last_index
        decay = r.bridge_decay
        dt_eff = (1.0 - decay**dt) / (1.0 - decay)
        ang = last_angle + state.omega * dt_eff
        hands = last_hands + state.hands_vel * dt_eff
        conf = max(r.extrapolated_min, r.extrapolated_confidence - r.extrapolated_decay * dt)
        out = extrapolate_output(frame, emitted, config, s)
        if out is not None:
            head = out + length * np.array([math.cos(ang), math.sin(ang)])
            return out, head, float(ang), conf
    head = hands + length * np.array([math.cos(ang), math.sin(ang)])
    return (
        crown_hands(frame, hands_point(hands, head, config.grip_extension), config, s),
        head,
        float(ang),
        conf,
    )
