"""The fixed-lag dynamic programme of the club tracker: to finalise a frame, the sequence of shaft
hypotheses (or misses) over the look-ahead most consistent with a constant-angular-velocity shaft whose
hands point moves smoothly. Hypotheses off that path are false alarms.

A path may also re-acquire the club on any hypothesis that leaves the body (:func:`birth`: fixed cost,
no motion estimate); its first step after that is gated wide (``fresh_gate_deg``), since at 30 fps the
downswing and follow-through turn the shaft by tens of degrees per frame. Two things keep a slow body
edge from holding the track in the face-on downswing, where the shaft is a blur: hands placed from the
prediction far up the line of a short hypothesis wholly inside the body cost ``inside_placed_cost``, and
after ``resume_after`` misses a hypothesis weaker than ``resume_min_score_px`` cannot resume the track.

Angles are shaft direction angles ``atan2(v_head - v_hands, u_head - u_hands)`` in rad, unwrapped;
points ``(2,) float64`` px; velocities per frame. ``s`` is the image's
:func:`~golf_tracking.core.club.candidates.image_scale`, ``ref_len`` the longest recent visible shaft,
px (the foreshortening reference).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig, GateConfig
from golf_tracking.core.club.silhouette import TrackFrame, last_on_mask, on_mask_along, sample

__all__ = ["DPNode", "TrackState", "best_path", "birth", "hands_head", "reward", "transition", "wrap_angle"]


@dataclass
class TrackState:
    """Last final estimate that came from a detection (the anchor of the prediction): frame ``index``,
    ``angle`` rad, ``omega`` rad / frame, ``hands`` (2,) px, ``hands_vel`` (2,) px / frame, ``length``
    visible shaft px (smoothed), ``fresh``: re-acquired without a motion estimate."""

    index: int
    angle: float
    omega: float
    hands: FloatArray
    hands_vel: FloatArray
    length: float
    fresh: bool = False


@dataclass
class DPNode:
    """One node of the DP: accumulated ``cost``, the motion state after it, hypothesis ``cand`` (-1 =
    miss), ``back`` (index of its predecessor in the previous layer), ``gap`` (frames since the last
    detection on this path), frame ``index``, visible shaft ``length`` px, ``head`` (2,) px, ``measured``
    (False: hands placed on the line from the prediction), ``fresh`` (a re-acquisition, or misses after
    one: no motion estimate on this path yet)."""

    cost: float
    angle: float
    omega: float
    hands: FloatArray
    hands_vel: FloatArray
    cand: int
    back: int
    gap: int
    index: int
    length: float
    head: FloatArray | None = None
    measured: bool = True
    fresh: bool = False


def wrap_angle(a: FloatArray | float) -> FloatArray:
    """Angles (rad) wrapped to [-pi, pi)."""
    return np.asarray((np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi)


def reward(score: float, ref_len: float, config: ClubConfig, s: float) -> float:
    """DP reward of a hypothesis' support ``score`` px (a sharp shaft's edge pair scores
    ``pair_score_gain`` x its length)."""
    g = config.gates
    ref = max(ref_len, g.score_ref_min_px * s)
    return g.score_weight * min(score / (config.evidence.pair_score_gain * ref), g.score_cap)


def hands_head(
    near: FloatArray,
    far: FloatArray,
    u: FloatArray,
    pred_hands: FloatArray,
    length: float,
    mask: NDArray[np.uint8] | None,
    config: GateConfig,
) -> tuple[FloatArray, FloatArray, float, bool]:
    """Hands point (visible near end, no grip extension), head, updated shaft length and whether the
    hands were measured (False: placed from the prediction), from an oriented hypothesis ``near ->
    far`` (unit ``u``) and the predicted hands, all px.

    A hypothesis shorter than the shaft is a piece of it: motion blur fades the head end, and over a
    textured body the edges break up near the hands. Its near end is the hands when it agrees with
    the motion model's prediction (within ``placed_tol_px`` along the shaft) or lies beyond it; when the
    prediction is further out, the near end is a break in the edges and the hands go to the
    prediction's projection on the measured line (unless following the line back from the near end
    leaves the foreground there: then the hands are where it enters it)."""
    g, tol = config, config.placed_tol_px
    seg_len = float(np.hypot(*(far - near)))
    if seg_len >= g.full_length * length:
        new_len = (
            g.length_keep * length + g.length_gain * seg_len if seg_len <= g.long_length * length else seg_len
        )
        return near.copy(), far.copy(), new_len, True
    along = float((pred_hands - near) @ u)  # > 0: the prediction lies toward the head from near
    if along >= -tol:
        # the near end is at or beyond the predicted hands: trust it, foreshortened or not
        piece = seg_len >= g.piece_length * length
        new_len = g.piece_keep * length + g.piece_gain * seg_len if piece else length
        return near.copy(), far.copy() if piece else near + u * max(seg_len, new_len), new_len, True
    if mask is not None:
        reach = min(length - seg_len, -along + tol)
        ks = np.arange(0.0, max(reach, 0.0) + 1.0)
        inside = on_mask_along(mask, near, -u, ks)
        if not inside[0] and np.any(inside):
            # the line leaves the foreground beyond the near end and re-enters it at the hands
            k0 = float(ks[int(np.argmax(inside))])
            hands = near - u * k0
            return hands, hands + u * length, length, True
    hands = near - u * (-along)
    return hands, hands + u * length, length, False


def birth(
    fr: TrackFrame, c: int, k: int, p: DPNode, config: ClubConfig, s: float, ref_len: float
) -> DPNode | None:
    """Re-acquisition: hypothesis ``c`` of ``fr`` taken as the club without the motion prediction
    (fixed cost ``birth_cost``) from node ``k`` (``p``) of the previous layer, oriented by the body.
    This lets the path leave a track that has gone wrong. None without a body distance, when neither
    end is clearly the body's, or for a hypothesis shorter than ``birth_min_length`` x ``ref_len``."""
    g = config.gates
    if fr.body_dist is None:
        return None
    seg = fr.cands.segments[c]
    a0, b0 = seg[:2], seg[2:]
    da, db = sample(fr.body_dist, a0), sample(fr.body_dist, b0)
    if abs(da - db) <= g.end_margin_px * s or min(da, db) > g.attach_px * s:
        return None
    near, far = (a0, b0) if da < db else (b0, a0)
    length = float(np.hypot(*(far - near)))
    if length < g.birth_min_length * ref_len:
        return None
    ang = p.angle + float(wrap_angle(math.atan2(far[1] - near[1], far[0] - near[0]) - p.angle))
    cost = p.cost + g.birth_cost - reward(float(fr.cands.scores[c]), ref_len, config, s)
    free = max(g.free_fraction * ref_len, g.free_min_px * s)
    cost += g.free_weight * max(0.0, 1.0 - max(da, db) / free) ** 2
    # No motion estimate survives a re-acquisition; ``birth_gap`` widens the next gates, and ``fresh``
    # opens the next step's angle and hands gates to ``fresh_gate_*`` (see transition).
    return DPNode(
        cost, ang, 0.0, near.copy(), np.zeros(2), c, k, g.birth_gap, fr.index, length, far.copy(), fresh=True
    )


def _gates(
    p: DPNode, dt: int, foreshortened: bool, g: GateConfig, s: float
) -> tuple[float, float, float, float]:
    """(angle gate rad, angle sigma rad, hands gate px, hands sigma px) of the step from ``p`` over
    ``dt`` frames: wider with the predicted step and after misses, open for a foreshortened shaft,
    at least ``fresh_gate_*`` after a re-acquisition."""
    step_a = abs(p.omega * dt)
    gate_a = math.radians(g.angle_gate_deg) * (1 + g.gap_gate_growth * p.gap) + g.step_share * step_a
    sig_ang = (
        math.radians(g.angle_sigma_deg) * (1.0 + g.gap_sigma_growth * p.gap) + g.step_sigma_share * step_a
    )
    if foreshortened:
        gate_a, sig_ang = math.pi, max(sig_ang, math.radians(g.foreshortened_sigma_deg))
    elif p.fresh:
        # no angular velocity yet after a re-acquisition: the fast downswing / follow-through
        # turns the shaft by tens of degrees per frame at 30 fps
        wide = math.radians(g.fresh_gate_deg)
        gate_a, sig_ang = max(gate_a, wide), max(sig_ang, g.fresh_sigma_share * wide)
    step_h = float(np.hypot(*(p.hands_vel * dt)))
    # the hands gate stops widening after ``gap_gate_cap`` misses: over a long bridge (the shaft behind
    # the head at the top, face-on) it would otherwise reach a limb edge at the waist
    gate_p = g.position_gate_px * s * (1 + g.gap_gate_growth * min(p.gap, g.gap_gate_cap)) + step_h
    sig_p = g.position_sigma_px * s + g.step_share * step_h
    if p.fresh:
        gate_p = max(gate_p, g.fresh_gate_px * s)
        sig_p = max(sig_p, g.fresh_sigma_share * g.fresh_gate_px * s)
    return gate_a, sig_ang, gate_p, sig_p


def _orientations(
    fr: TrackFrame, seg: FloatArray, g: GateConfig, s: float
) -> list[tuple[FloatArray, FloatArray]]:
    """(near, far) orientations of hypothesis ``seg`` to try: both, or the one whose near end is
    clearly nearer the body (that is the hands end, whatever the prediction says)."""
    a0, b0 = seg[:2], seg[2:]
    if fr.body_dist is not None:
        da, db = sample(fr.body_dist, a0), sample(fr.body_dist, b0)
        if abs(da - db) > g.end_margin_px * s:
            return [(a0, b0)] if da < db else [(b0, a0)]
    return [(a0, b0), (b0, a0)]


def _with_body_cost(
    cost: float,
    fr: TrackFrame,
    near: FloatArray,
    far: FloatArray,
    hands: FloatArray,
    head: FloatArray,
    u: FloatArray,
    measured: bool,
    length: float,
    g: GateConfig,
    s: float,
    ref_len: float,
) -> float | None:
    """``cost`` plus the DP cost of how the oriented hypothesis sits on the body (None: its hands are
    off the body); ``length`` px: the path's shaft length before this step."""
    assert fr.body_dist is not None
    # the club hangs from the hands: its hands end touches the body, its head end sticks out
    dn = sample(fr.body_dist, hands)
    if dn > g.attach_px * s:
        return None
    df = sample(fr.body_dist, head)
    cost += g.end_weight * min(max(dn - df, 0.0) / (g.end_scale_px * s), g.end_cap) ** 2
    # the club head sticks out of the silhouette; an edge of a limb does not
    free = max(g.free_fraction * ref_len, g.free_min_px * s)
    cost += g.free_weight * max(0.0, 1.0 - df / free) ** 2
    if not measured and g.inside_placed_cost > 0:
        # hands placed from the prediction far up the line of a short hypothesis that lies wholly inside
        # the silhouette: the only evidence is a line through the body (a collar, chest or leg edge),
        # the hands are the DP's own guess, and their velocity decays, so such a path stands still. In
        # the face-on downswing, where the shaft is a blur, it is cheaper than misses and outlasts the
        # re-acquisition of the shaft when it reappears. A small cost: at the top the same placements
        # are right.
        inner = max(sample(fr.body_dist, near), sample(fr.body_dist, far))
        lead = float((near - hands) @ u)
        if inner <= g.end_margin_px * s and lead > g.inside_placed_lead * max(length, ref_len):
            cost += g.inside_placed_cost
    return cost


def transition(
    fr: TrackFrame, c: int, k: int, p: DPNode, config: ClubConfig, s: float, ref_len: float
) -> DPNode | None:
    """DP node for hypothesis ``c`` of ``fr`` reached from node ``k`` (``p``) of the previous layer
    (None when gated out). Both orientations of the hypothesis are tried: continuity of the angle
    decides when the shaft is well seen; when it was foreshortened (pointing at the camera, its image
    angle is unreliable) or after misses, the gate opens and the end nearer the golfer's body is
    preferred as the hands."""
    g = config.gates
    if p.gap >= g.resume_after and float(fr.cands.scores[c]) < g.resume_min_score_px * s:
        # after misses the gates are wide (and the angle extrapolated over the gap may still spin
        # with the backswing's velocity); a faint edge inside the body that happens to lie on
        # that angle must not resume the track
        return None
    dt = fr.index - p.index
    pred_a = p.angle + p.omega * dt
    foreshortened = p.length < g.foreshortened * ref_len
    gate_a, sig_ang, gate_p, sig_p = _gates(p, dt, foreshortened, g, s)
    pred_h = p.hands + p.hands_vel * dt
    best: DPNode | None = None
    for near, far in _orientations(fr, fr.cands.segments[c], g, s):
        ang = pred_a + float(wrap_angle(math.atan2(far[1] - near[1], far[0] - near[0]) - pred_a))
        ra = ang - pred_a
        if abs(ra) > gate_a:
            continue
        # hands prediction vs. the hypothesis: distance to its line, and to the hands point
        u = (far - near) / max(float(np.hypot(*(far - near))), 1e-9)
        off = pred_h - near
        perp = abs(float(off[0] * u[1] - off[1] * u[0]))
        if perp > gate_p:
            continue
        hands, head, length, measured = hands_head(near, far, u, pred_h, p.length, fr.mask, g)
        if (
            not measured
            and p.gap > 0
            and g.silhouette_top > 0
            and fr.body_dist is not None
            and sample(fr.body_dist, hands) > g.attach_px * s
        ):
            # after misses, hands placed from the prediction off the body (the attach test below would
            # reject them) stop on the silhouette's edge on the line: the club ends in the hands, which
            # are inside the silhouette; face-on at the top the shaft is foreshortened, its pieces
            # behind the head short, and a prediction from the address length overshoots past the head
            # into the background. Only high in the silhouette: lower down (the downswing, down the
            # line) the edge of the body on a limb's line would keep a lost track alive.
            edge = last_on_mask(fr.mask, near, hands)
            if edge is None or not fr.in_upper_body(edge, g.silhouette_top):
                continue
            hands, head = edge, edge + u * length
        dh = float(np.hypot(*(hands - pred_h)))
        if dh > gate_p:
            continue
        cost = (
            p.cost + (ra / sig_ang) ** 2 + (perp / sig_p) ** 2 + g.hands_residual_weight * (dh / sig_p) ** 2
        )
        cost -= reward(float(fr.cands.scores[c]), ref_len, config, s)
        if fr.body_dist is not None:
            with_body = _with_body_cost(
                cost, fr, near, far, hands, head, u, measured, p.length, g, s, ref_len
            )
            if with_body is None:
                continue
            cost = with_body
        if best is None or cost < best.cost:
            omega = g.new_gain * (ang - p.angle) / dt + g.old_gain * p.omega if not foreshortened else p.omega
            # a hands point placed from the prediction must not feed its own velocity
            if measured:
                hv = g.new_gain * (hands - p.hands) / dt + g.old_gain * p.hands_vel
            else:
                hv = g.placed_decay * p.hands_vel
            best = DPNode(cost, ang, omega, hands, hv, c, k, 0, fr.index, length, head, measured)
    return best


def best_path(
    state: TrackState, gap: int, frames: Sequence[TrackFrame], config: ClubConfig, s: float, ref_len: float
) -> list[DPNode]:
    """Best path of hypotheses / misses over ``frames`` (the look-ahead window) from ``state``, ``gap``
    frames after its detection: one node per frame."""
    g = config.gates
    layers: list[list[DPNode]] = []
    root = DPNode(
        0.0,
        state.angle,
        state.omega,
        state.hands,
        state.hands_vel,
        -1,
        -1,
        gap,
        state.index,
        state.length,
        fresh=state.fresh,
    )
    prev_layer = [root]
    for fr in frames:
        best = min(range(len(prev_layer)), key=lambda i: prev_layer[i].cost)
        pb = prev_layer[best]
        dtb = fr.index - pb.index
        layer = [
            DPNode(
                pb.cost + g.miss_cost,
                pb.angle + pb.omega * dtb,
                pb.omega,
                pb.hands + pb.hands_vel * dtb,
                pb.hands_vel,
                -1,
                best,
                pb.gap + 1,
                fr.index,
                pb.length,
                fresh=pb.fresh,
            )
        ]
        for c in range(len(fr.cands)):
            best_node = birth(fr, c, best, pb, config, s, ref_len)
            for k, p in enumerate(prev_layer):
                node = transition(fr, c, k, p, config, s, ref_len)
                if node is not None and (best_node is None or node.cost < best_node.cost):
                    best_node = node
            if best_node is not None:
                layer.append(best_node)
        # Keep the miss node and the cheapest few hypotheses as predecessors of the next layer (the
        # rest cannot win against them under the same motion model; bounds the DP's cost); the next
        # layer's back-pointers index this pruned list.
        keep = sorted(range(1, len(layer)), key=lambda i: layer[i].cost)[: g.dp_beam]
        prev_layer = [layer[0]] + [layer[i] for i in keep]
        layers.append(prev_layer)
    k = min(range(len(prev_layer)), key=lambda i: prev_layer[i].cost)
    path: list[DPNode] = []
    for li in range(len(layers) - 1, -1, -1):
        node = layers[li][k]
        path.append(node)
        k = node.back
    path.reverse()
    return path
