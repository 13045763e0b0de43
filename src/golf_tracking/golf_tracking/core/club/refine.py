"""Where the output hands go: pure rules on one frame's estimate. They move the output only; the motion
model keeps following the hypotheses' own, frame-to-frame consistent ends.

* Along the shaft (:func:`refine_hands`): the estimate's line is followed in the image toward the
  hands (:func:`~golf_tracking.core.club.follow.follow_shaft`); the hands go where the bar ends. A
  hands point off the foreground is past the hands (the club ends in them) and goes back onto their
  edge (:func:`refined_hands`). While the club moves slowly and low in the silhouette (the takeaway)
  the bar's hands end goes back over a short off-colour tail (:func:`colour_trim_applies`).
* The top of the backswing (:func:`crown_hands`): output hands near the top of the silhouette go to
  its crown there; the fists are the highest part of the golfer at the top.
* The finish (:func:`hanging_end`, :func:`hang_end`): the hands rest by the head, the club hangs from
  them behind the shoulders; face-on the visible shaft starts well below the hands.

Points are ``(2,) float64`` px ``(u, v)``; ``s`` is the image's
:func:`~golf_tracking.core.club.candidates.image_scale`.
"""

from __future__ import annotations

import math

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.follow import follow_shaft, off_colour
from golf_tracking.core.club.silhouette import TrackFrame, foreground_end, onto_foreground

__all__ = [
    "colour_trim_applies",
    "crown_hands",
    "hang_end",
    "hanging_end",
    "hands_point",
    "hangs",
    "refine_hands",
    "refined_hands",
]


def hands_point(near: FloatArray, far: FloatArray, grip_extension: float) -> FloatArray:
    """The grip: ``grip_extension`` x the shaft beyond its visible near end (inside the hands)."""
    return near - (far - near) * grip_extension


def hangs(hands: FloatArray, head: FloatArray, config: ClubConfig) -> bool:
    """Whether the shaft ``hands -> head`` hangs from the hands (``hang_min_deg`` below level)."""
    d = head - hands
    n = float(np.hypot(*d))
    return n > 0 and float(d[1]) / n >= math.sin(math.radians(config.refine.hang_min_deg))


def colour_trim_applies(
    omega: float, hands_vel: FloatArray, frame: TrackFrame, hands: FloatArray, config: ClubConfig, s: float
) -> bool:
    """Whether the colour trim is used for ``hands`` of ``frame`` with the track turning at ``omega``
    rad / frame and its hands moving ``hands_vel`` px / frame. It is for the slow address and
    takeaway: high in the silhouette (the top, the finish) the shaft behind the head and arms changes
    colour along its length, and a fast shaft's blur mixes its colour with what is behind it."""
    r = config.refine
    return (
        abs(math.degrees(omega)) <= r.colour_trim_max_deg
        and (
            abs(math.degrees(omega)) >= r.colour_trim_min_deg
            or float(np.hypot(*hands_vel)) >= r.colour_trim_min_px * s
        )
        and not frame.in_upper_body(hands, r.colour_trim_top)
    )


def hanging_end(
    frame: TrackFrame, cand: int, hands: FloatArray, head: FloatArray, config: ClubConfig
) -> FloatArray | None:
    """The far end of hypothesis ``cand`` of ``frame`` on the line ``hands -> head``, when the shaft
    hangs from the hands and the DP's head (the hands plus the tracked length) lies past that end
    (before ``hang_reach`` of it); else None. Face-on at the finish the visible shaft starts well below
    the hands (it hangs behind the shoulders), the DP's hands slide down it with the hypotheses' near
    ends, and the tracked length puts the head past the club's: most of ``hands -> head`` is then off
    the bar and :func:`follow_shaft` finds none. The hypothesis' own extent is on it
    (:func:`refine_hands`)."""
    if config.refine.hang_top_px <= 0 or cand >= len(frame.cands) or not hangs(hands, head, config):
        return None
    seg = frame.cands.segments[cand]
    length = float(np.hypot(*(head - hands)))
    u = (head - hands) / max(length, 1e-9)
    reach = max(float((seg[:2] - hands) @ u), float((seg[2:] - hands) @ u))
    return hands + reach * u if 0.0 < reach < config.refine.hang_reach * length else None


def hang_end(
    frame: TrackFrame, hands: FloatArray, head: FloatArray, config: ClubConfig, s: float
) -> FloatArray:
    """Output hands of a club hanging from hands high in the silhouette (``hang_start``) moved up the
    shaft's line to where it leaves the foreground, ``crown_drop_px`` back, when that is within
    ``hang_walk_px`` (across gaps of ``hang_gap_px``: the shaft over a pale sky) and at the silhouette's
    top (``hang_top_px``): at the finish the fists are the top of the golfer, and the shaft below them,
    against the head, the arms or a pale sky, is a faint bar the refinement loses. At the top of the
    backswing the club does not hang; at impact down the line it does, but the line leaves the
    foreground at the chest, 20-30 px below the head. Unchanged otherwise."""
    r = config.refine
    if (
        r.hang_walk_px <= 0
        or r.hang_top_px <= 0
        or frame.mask is None
        or not hangs(hands, head, config)
        or not frame.in_upper_body(hands, r.hang_start)
    ):
        return hands
    u = (head - hands) / max(float(np.hypot(*(head - hands))), 1e-9)
    end = foreground_end(frame.mask, hands, -u, r.hang_walk_px * s, r.hang_gap_px * s)
    if end is None or not frame.near_top(end, r.hang_top_px * s):
        return hands
    out = end + r.crown_drop_px * s * u
    return out if float((hands - out) @ u) > 0 else hands


def crown_hands(frame: TrackFrame, hands: FloatArray, config: ClubConfig, s: float) -> FloatArray:
    """Output hands near the top of the silhouette moved to its crown there: at the top of the backswing
    the fists are the highest part of the golfer (above the head), while the shaft behind and above the
    head gives few, short edges and the estimate follows a limb edge or drifts. The highest point of the
    body (the shaft opened away, :func:`~golf_tracking.core.club.silhouette.body_distance`) within
    ``crown_radius_px`` of the estimate, ``crown_drop_px`` below it; unchanged when the estimate is lower
    than ``crown_fraction`` of the silhouette's height from its top, or no body is near."""
    r = config.refine
    if r.crown_fraction <= 0 or frame.body_dist is None or not np.all(np.isfinite(hands)):
        return hands
    if not frame.in_upper_body(hands, r.crown_fraction):
        return hands
    h, w = frame.body_dist.shape
    rad = r.crown_radius_px * s
    x0, x1 = max(int(hands[0] - rad), 0), min(int(hands[0] + rad) + 1, w)
    y0, y1 = max(int(hands[1] - rad), 0), min(int(hands[1] + rad) + 1, h)
    if x1 <= x0 or y1 <= y0:
        return hands
    ys, xs = np.nonzero(frame.body_dist[y0:y1, x0:x1] == 0)
    near = np.hypot(xs + x0 - hands[0], ys + y0 - hands[1]) <= rad
    if not near.any():
        return hands
    ys, xs = ys[near], xs[near]
    top = int(ys.min())
    return np.array([float(xs[ys == top].mean()) + x0, top + y0 + r.crown_drop_px * s])


def refine_hands(
    frame: TrackFrame,
    hands: FloatArray,
    head: FloatArray,
    config: ClubConfig,
    s: float,
    measured: bool = True,
    colour_trim: bool = True,
    hanging: FloatArray | None = None,
) -> FloatArray:
    """Hands moved along the shaft line to where the visible bar ends on the hands side
    (:func:`follow_shaft` on ``frame.image``, which must be set): the hypothesis' near end is where
    its edges stopped, not where the shaft enters the hands. Bounded: at most ``extend_px`` outward;
    inward ``trim_px`` for measured hands, ``placed_trim`` of the shaft for hands placed from the
    motion prediction (which can overshoot the grip). ``hanging``: the hypothesis' far end from
    :func:`hanging_end`: when ``hands -> head`` is not on a bar, the bar is followed from ``hands`` to
    that end instead, and kept when it ends high in the silhouette (``hang_start``)."""
    assert frame.image is not None
    r = config.refine
    image = frame.image
    got = follow_shaft(image, hands, head, config, frame.mask, colour_trim)
    if got is None and hanging is not None:
        got = follow_shaft(image, hands, hanging, config, frame.mask, colour_trim)
        # (a club hanging lower in the silhouette is not the finish's: at impact a bar found from
        # the hypothesis' end alone runs up a forearm)
        if got is not None and not frame.in_upper_body(got[0], r.hang_start):
            got = None
    if got is None:
        return hands
    length = float(np.hypot(*(head - hands)))
    u = (head - hands) / max(length, 1e-9)
    t = float((got[0] - hands) @ u)
    if t > (r.trim_px * s if measured else r.placed_trim * length):
        # the bar starts well inside the estimate: a faint (blurred, low-contrast) stretch of the
        # shaft near the hands, more often than a limb edge merged into the hypothesis; but at the
        # takeaway face-on a hypothesis on the lead forearm (on the shaft's line) does start the
        # track up the arm: a stretch that is mostly not of the bar's colour is not the shaft
        if not (colour_trim and t <= r.colour_stretch * length and off_colour(image, got, hands, config)):
            return hands
    return hands + t * u


def refined_hands(
    frame: TrackFrame,
    cand: int,
    hands: FloatArray,
    head: FloatArray,
    measured: bool,
    colour_trim: bool,
    config: ClubConfig,
    s: float,
) -> FloatArray:
    """Output hands of hypothesis ``cand`` of ``frame`` (which has an image) with DP hands ``hands``:
    refined along the shaft (:func:`refine_hands`), then the grip extension, or back onto the
    foreground when the refined point is off it; then up a hanging club (:func:`hang_end`)."""
    hanging = hanging_end(frame, cand, hands, head, config)
    got = refine_hands(frame, hands, head, config, s, measured, colour_trim, hanging)
    inside = onto_foreground(frame.mask, got, head)
    # the grip is inside the hands, beyond the visible end of the shaft; but a point off the
    # foreground is past the hands already (the club ends in them): it goes back onto their edge
    got = inside if inside is not None else hands_point(got, head, config.grip_extension)
    return hang_end(frame, got, head, config, s)
