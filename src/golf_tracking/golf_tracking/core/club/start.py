"""The start of a track: no manual initialisation. The track starts by itself on the first three frames
whose hypotheses form a smooth triple (the static club at address, usually). Triples are ranked by
their support plus the length of the thin bar the first hypothesis lies on (followed both ways): at
address face-on LSD breaks the shaft into pieces over the legs, and a short strong static line (the
plate's horizon through the shirt) would otherwise start the track.

Segments are ``(4,) float64 [u1, v1, u2, v2]`` px; angles rad (shaft direction, hands to head).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.dp import TrackState, wrap_angle
from golf_tracking.core.club.follow import follow_shaft
from golf_tracking.core.club.silhouette import TrackFrame, sample

__all__ = ["line_consistent", "oriented", "start_track"]


def oriented(seg: FloatArray, ref_angle: float) -> tuple[FloatArray, FloatArray, float]:
    """(near end, far end, direction angle) of a segment, oriented so its direction is closest to
    ``ref_angle`` (unwrapped to be within pi of it)."""
    a, b = seg[:2], seg[2:]
    ang = math.atan2(b[1] - a[1], b[0] - a[0])
    diff = float(wrap_angle(ang - ref_angle))
    if abs(diff) > math.pi / 2:
        a, b = b, a
        diff = float(wrap_angle(diff + math.pi))
    return a, b, ref_angle + diff


def line_consistent(s1: FloatArray, s2: FloatArray, tol: float) -> bool:
    """Midpoint of each segment within ``tol`` px of the other's line."""
    for p, q in ((s1, s2), (s2, s1)):
        a, b = q[:2], q[2:]
        u = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
        m = (p[:2] + p[2:]) * 0.5 - a
        if abs(float(m[0] * u[1] - m[1] * u[0])) > tol:
            return False
    return True


def _smooth_triples(frames: Sequence[TrackFrame], config: ClubConfig, s: float) -> dict[int, float]:
    """{hypothesis of frames[0]: best score of a smooth triple through it} (constant angular velocity
    within ``init_angle_deg``, consistent line position)."""
    g = config.gates
    f0, f1, f2 = frames[0], frames[1], frames[2]
    tol = math.radians(g.init_angle_deg)
    line_tol = g.init_offset_px * s * 2
    triple: dict[int, float] = {}
    for a in range(len(f0.cands)):
        sa = f0.cands.segments[a]
        ang0 = math.atan2(sa[3] - sa[1], sa[2] - sa[0])
        for b in range(len(f1.cands)):
            sb = f1.cands.segments[b]
            _, _, ang1 = oriented(sb, ang0)
            if abs(ang1 - ang0) > math.radians(g.init_step_deg):
                continue
            if not line_consistent(sa, sb, line_tol):
                continue
            for c in range(len(f2.cands)):
                sc = f2.cands.segments[c]
                _, _, ang2 = oriented(sc, 2 * ang1 - ang0)
                if abs(ang2 - 2 * ang1 + ang0) > tol:
                    continue
                if not line_consistent(sb, sc, line_tol):
                    continue
                score = float(f0.cands.scores[a] + f1.cands.scores[b] + f2.cands.scores[c])
                triple[a] = max(triple.get(a, score), score)
    return triple


def start_track(
    frames: Sequence[TrackFrame], config: ClubConfig, s: float
) -> tuple[TrackState, float] | None:
    """(state, reference length px) of a track started on ``frames[0:3]``, anchored one frame before
    ``frames[0]`` so that the DP's first layer measures it; None when they hold no smooth triple. The
    best-supported triple on the longest bar (``init_bar_weight``) wins."""
    if len(frames) < 3:
        return None
    f0 = frames[0]
    if not (len(f0.cands) and len(frames[1].cands) and len(frames[2].cands)):
        return None
    triple = _smooth_triples(frames, config, s)
    if not triple:
        return None
    weight = config.gates.init_bar_weight
    if weight > 0 and f0.image is not None:
        # the shaft is a long thin bar, though LSD breaks it into pieces over the legs; a short,
        # strong static line (face-on, the plate's horizon showing through the shirt) must not
        # win: rank by the length of the bar each hypothesis lies on too (followed both ways)
        for k in triple:
            sk = f0.cands.segments[k]
            got_a = follow_shaft(f0.image, sk[:2], sk[2:], config, f0.mask)
            got_b = follow_shaft(f0.image, sk[2:], sk[:2], config, f0.mask)
            ea = got_a[0] if got_a is not None else sk[:2]
            eb = got_b[0] if got_b is not None else sk[2:]
            triple[k] += weight * float(np.hypot(*(eb - ea)))
    seg = f0.cands.segments[max(triple, key=lambda k: triple[k])]
    a, b = seg[:2], seg[2:]
    # Orientation of a fresh track: the hands are the end nearer the golfer's body (the upper end
    # when there is no mask: the club hangs down at address).
    if f0.body_dist is not None and sample(f0.body_dist, a) != sample(f0.body_dist, b):
        near_first = sample(f0.body_dist, a) < sample(f0.body_dist, b)
    else:
        near_first = bool(a[1] <= b[1])
    if not near_first:
        a, b = b, a
    ang = math.atan2(b[1] - a[1], b[0] - a[0])
    length = float(np.hypot(*(b - a)))
    return TrackState(f0.index - 1, ang, 0.0, a.copy(), np.zeros(2), length), length
