"""Coaching metrics of one swing from its 3-D joint trajectory and its key-posture events.

Inputs are what the suite publishes: fitted 3-D joints per frame (camera optical frame, metres, in
:data:`golf_tracking.core.mocap.skeleton.JOINT_NAMES` order) and the phase events (address, top,
impact, finish) as image stamps in ns. Every metric is NaN until the frames and events it needs exist,
so the same function serves a live stream (called on the history so far) and a finished recording.
Speeds and turns do not depend on the camera; sways, lifts, bends, arm elevation and the swing plane
need the ``up`` direction (:mod:`golf_tracking.core.metrics.kinematics`: the golfer axes target /
facing / up come from the address pose and the handedness; lead = left for a right-handed golfer).

SI units, angles in degrees because coaches read them that way; :data:`METRIC_INFO` gives each name's
unit and meaning, docs/METRICS.md the formulas. The first ten names keep their original definitions:

* ``backswing_s`` (address -> top), ``downswing_s`` (top -> impact), ``swing_s`` (address -> finish),
  and ``tempo_ratio`` = backswing / downswing (tour players are close to 3).
* ``hand_speed_mps``: speed of the grip (midpoint of the two hands) at the latest frame;
  ``hand_speed_peak_mps`` over the frames so far; ``hand_speed_impact_mps`` at the impact frame.
  Velocities are central differences over the stamps (one-sided at the ends), then a running median
  over ``SPEED_MEDIAN_S`` (5 frames at 30 fps): a fitted trajectory has one-frame glitches (the fit
  re-anchoring its time), and a peak must not be made of one. On the true swings of the example bags
  the median reads the peak 4-8 % below the raw central differences. Every angular speed below is
  filtered the same way.
* ``shoulder_turn_top_deg`` / ``hip_turn_top_deg``: rotation of the shoulder line (left -> right
  shoulder) / hip line from address to the top, about the trunk axis at address (pelvis -> lower
  neck), i.e. measured in the plane the trunk turns in; ``x_factor_top_deg``: the angle between the
  shoulder line and the hip line at the top about the trunk axis at the top.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import FloatArray, IntArray
from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.metrics.kinematics import (
    CAMERA_UP,
    GolferAxes,
    direction_speeds_deg,
    golfer_axes,
    joint,
    lead_side,
    line_of,
    plane_inclination_deg,
    rates,
    seconds_of,
    signed_angles_deg,
    unwrap_deg,
)
from golf_tracking.core.mocap.skeleton import JOINT_INDEX

__all__ = [
    "CLUB_LENGTH_M", "METRIC_INFO", "METRIC_NAMES", "SEQUENCE", "SEQUENCE_AFTER_IMPACT_S", "SPEED_MEDIAN_S",
    "SwingCurves", "compute_metrics", "grip_speeds", "running_median", "swing_curves",
]

#: name -> (unit, what it means); the keys in publication order (:data:`METRIC_NAMES`).
METRIC_INFO: dict[str, tuple[str, str]] = {
    "backswing_s": ("s", "time from address to the top"),
    "downswing_s": ("s", "time from the top to impact"),
    "swing_s": ("s", "time from address to the finish"),
    "tempo_ratio": ("", "backswing time / downswing time (tour players: about 3)"),
    "hand_speed_mps": ("m/s", "grip speed at the latest frame"),
    "hand_speed_peak_mps": ("m/s", "highest grip speed so far"),
    "hand_speed_impact_mps": ("m/s", "grip speed at impact"),
    "shoulder_turn_top_deg": ("deg", "shoulder-line rotation from address to the top"),
    "hip_turn_top_deg": ("deg", "hip-line rotation from address to the top"),
    "x_factor_top_deg": ("deg", "shoulder line relative to hip line at the top"),
    "shoulder_turn_impact_deg": ("deg", "shoulder-line rotation from address to impact (+ closed, - open)"),
    "hip_turn_impact_deg": ("deg", "hip-line rotation from address to impact (+ closed, - open)"),
    "x_factor_stretch_deg": ("deg", "X-factor gained in the early downswing over its value at the top"),
    "pelvis_sway_top_m": ("m", "pelvis move toward the target, address to top (- = away)"),
    "pelvis_sway_impact_m": ("m", "pelvis move toward the target, address to impact"),
    "pelvis_thrust_impact_m": ("m", "pelvis move toward the ball, address to impact (early extension)"),
    "head_sway_top_m": ("m", "head move toward the target, address to top"),
    "head_sway_impact_m": ("m", "head move toward the target, address to impact"),
    "head_lift_top_m": ("m", "head move up, address to top (- = down)"),
    "head_lift_impact_m": ("m", "head move up, address to impact"),
    "spine_forward_bend_address_deg": ("deg", "trunk tilt toward the ball from vertical at address"),
    "spine_forward_bend_impact_deg": ("deg", "trunk tilt toward the ball from vertical at impact"),
    "spine_side_bend_address_deg": ("deg", "trunk tilt away from the target from vertical at address"),
    "spine_side_bend_impact_deg": ("deg", "trunk tilt away from the target from vertical at impact"),
    "lead_arm_angle_top_deg": ("deg", "lead arm (shoulder -> wrist) above horizontal at the top"),
    "lead_elbow_bend_top_deg": ("deg", "lead elbow flexion at the top (0 = straight arm)"),
    "wrist_hinge_top_deg": ("deg", "lead wrist hinge at the top: hand segment off the forearm line"),
    "swing_plane_backswing_deg": ("deg", "incline of the hand-path plane to the ground, address to top"),
    "swing_plane_downswing_deg": ("deg", "incline of the hand-path plane to the ground, top to impact"),
    "hand_speed_peak_frame": ("frame", "index (in the frames given) of the peak grip speed"),
    "hand_speed_peak_from_impact_s": ("s", "time of the peak grip speed relative to impact (- = before)"),
    "club_head_speed_impact_mps": ("m/s", "estimated club-head speed at impact (lead-arm lever + club)"),
    "pelvis_peak_speed_dps": ("deg/s", "peak pelvis rotation speed in the downswing"),
    "thorax_peak_speed_dps": ("deg/s", "peak thorax (shoulder-line) rotation speed in the downswing"),
    "lead_arm_peak_speed_dps": ("deg/s", "peak lead-arm angular speed in the downswing"),
    "club_peak_speed_dps": ("deg/s", "peak lead-hand (club proxy) angular speed in the downswing"),
    "pelvis_peak_from_impact_s": ("s", "time of the pelvis peak relative to impact"),
    "thorax_peak_from_impact_s": ("s", "time of the thorax peak relative to impact"),
    "lead_arm_peak_from_impact_s": ("s", "time of the lead-arm peak relative to impact"),
    "club_peak_from_impact_s": ("s", "time of the club (lead hand) peak relative to impact"),
    "kinematic_sequence_in_order": ("", "1 when the peaks come pelvis, thorax, lead arm, club; else 0"),
}
METRIC_NAMES: tuple[str, ...] = tuple(METRIC_INFO)

_HANDS = (JOINT_INDEX["left_hand"], JOINT_INDEX["right_hand"])
_SHOULDERS = (JOINT_INDEX["left_shoulder"], JOINT_INDEX["right_shoulder"])
_HIPS = (JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"])
_TRUNK = (JOINT_INDEX["pelvis"], JOINT_INDEX["lower_neck"])
_PELVIS, _HEAD = JOINT_INDEX["pelvis"], JOINT_INDEX["head"]
_JOINTS = len(JOINT_INDEX)
#: Segments of the kinematic sequence, in the order an efficient downswing peaks.
SEQUENCE: tuple[str, ...] = ("pelvis", "thorax", "lead_arm", "club")

#: Width (s) of the running median over the grip speeds (and every angular speed).
SPEED_MEDIAN_S = 0.15
#: Grip -> club-head distance (m) of the club-head speed estimate (the body model's club is 1.1 m).
CLUB_LENGTH_M = 1.1
#: The kinematic-sequence peaks are searched from the top to this long (s) after impact.
SEQUENCE_AFTER_IMPACT_S = 0.1


def _seconds(phases: Mapping[str, int], a: str, b: str) -> float:
    if a in phases and b in phases and phases[b] > phases[a]:
        return (phases[b] - phases[a]) * 1e-9
    return float("nan")


def _nearest(stamps: np.ndarray, stamp: int | None) -> int | None:
    """Index of the frame nearest ``stamp`` when it lies within the recorded span, else None."""
    if stamp is None or stamps.size == 0 or not stamps[0] <= stamp <= stamps[-1]:
        return None
    return int(np.argmin(np.abs(stamps - stamp)))


def _line(pose: np.ndarray, pair: tuple[int, int]) -> np.ndarray:
    return pose[pair[1]] - pose[pair[0]]


def _signed_angle_deg(u: np.ndarray, v: np.ndarray, axis: np.ndarray) -> float:
    """Angle from u to v about ``axis`` (right-handed, degrees in (-180, 180]), both projected on the
    plane normal to the axis; NaN when either projection vanishes."""
    n = axis / np.linalg.norm(axis)
    pu, pv = u - (u @ n) * n, v - (v @ n) * n
    if np.linalg.norm(pu) < 1e-9 or np.linalg.norm(pv) < 1e-9:
        return float("nan")
    return float(np.degrees(np.arctan2(np.cross(pu, pv) @ n, pu @ pv)))


def _angle_between_deg(u: FloatArray, v: FloatArray) -> float:
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-9 or nv < 1e-9:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(u @ v / (nu * nv), -1.0, 1.0))))


def grip_speeds(stamps_ns: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(T,) float64 m/s: speed of the hands' midpoint; NaN where a frame or its neighbours are NaN.

    stamps_ns: (T,) int64 ns, strictly increasing; joints: (T, J, 3) float64 m.
    """
    if len(stamps_ns) < 2:
        return np.full(len(stamps_ns), np.nan)
    grip = joints[:, list(_HANDS)].mean(axis=1)
    t = (np.asarray(stamps_ns, dtype=np.int64) - int(stamps_ns[0])) * 1e-9
    speed = np.linalg.norm(np.gradient(grip, t, axis=0), axis=1)
    speed[~np.isfinite(grip).all(axis=1)] = np.nan  # a central difference would skip the frame itself
    return speed


def running_median(stamps_ns: np.ndarray, values: np.ndarray, width_s: float = SPEED_MEDIAN_S) -> np.ndarray:
    """(T,) float64: median of ``values`` (T,) over an odd number of frames spanning ~``width_s`` (from
    the median frame interval of ``stamps_ns`` (T,) int ns), centred, shorter at the ends; NaNs are
    skipped (NaN where the whole window is NaN)."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) < 3:
        return v.copy()
    dt = float(np.median(np.diff(np.asarray(stamps_ns, dtype=np.int64)))) * 1e-9
    half = max(1, int(round(width_s / dt)) // 2)
    padded = np.concatenate([np.full(half, np.nan), v, np.full(half, np.nan)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    out = np.full(len(v), np.nan)
    ok = np.isfinite(windows).any(axis=1)
    out[ok] = np.nanmedian(windows[ok], axis=1)
    return out


@dataclass(frozen=True)
class SwingCurves:
    """Per-frame curves of one swing, relative to its address frame (NaN where a frame has no fit).

    ``t_s`` (T,) s since the first stamp; turns (T,) deg about the trunk axis at address, unwrapped,
    positive in the backswing direction (so an open hip line at impact is negative); ``x_factor_deg``
    (T,) shoulder minus hip line about each frame's trunk axis, positive when the shoulders are turned
    further back; ``hand_speed_mps`` (T,) as :func:`grip_speeds` + :func:`running_median`; ``grip_m``
    (T, 3) grip relative to the address pelvis and ``head_m`` / ``pelvis_m`` (T, 3) displacements since
    address, all as (toward target, toward ball, up) m; trunk bends (T,) deg from vertical;
    ``segment_speeds_dps`` {segment of :data:`SEQUENCE`: (T,) deg/s, median-filtered}.
    """

    axes: GolferAxes
    address_index: int
    t_s: FloatArray
    shoulder_turn_deg: FloatArray
    hip_turn_deg: FloatArray
    x_factor_deg: FloatArray
    hand_speed_mps: FloatArray
    grip_m: FloatArray
    head_m: FloatArray
    pelvis_m: FloatArray
    spine_forward_bend_deg: FloatArray
    spine_side_bend_deg: FloatArray
    segment_speeds_dps: dict[str, FloatArray]


def _checked(stamps_ns: IntArray, joints: FloatArray) -> tuple[IntArray, FloatArray]:
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1:] != (_JOINTS, 3) or j.shape[0] != stamps.shape[0]:
        raise MetricsError(f"joints must be (T, {_JOINTS}, 3) with T = len(stamps) = {stamps.shape[0]}, "
                           f"got {j.shape}")
    if stamps.size > 1 and np.any(np.diff(stamps) <= 0):
        raise MetricsError("stamps must be strictly increasing")
    return stamps, j


def swing_curves(stamps_ns: IntArray, joints: FloatArray, phases: Mapping[str, int],
                 handedness: str = "right",
                 up: FloatArray | tuple[float, float, float] = CAMERA_UP) -> SwingCurves | None:
    """The :class:`SwingCurves` of (T,) int ns stamps and (T, J, 3) m joints; None until the address
    frame is recorded with a complete pose that defines the golfer axes. MetricsError as
    :func:`compute_metrics`."""
    stamps, j = _checked(stamps_ns, joints)
    sign = -1.0 if lead_side(handedness) == "left" else 1.0  # backswing = clockwise from above (RH)
    i_adr = _nearest(stamps, phases.get("address"))
    if i_adr is None or not np.isfinite(j[i_adr]).all():
        return None
    adr = j[i_adr]
    axes = golfer_axes(adr, handedness, up)
    if not axes.valid:
        return None
    axis_adr = _line(adr, _TRUNK)
    turn = {name: sign * unwrap_deg(signed_angles_deg(_line(adr, pair), line_of(j, *pair), axis_adr))
            for name, pair in (("shoulder", _SHOULDERS), ("hip", _HIPS))}
    trunk = line_of(j, *_TRUNK)
    xf = sign * signed_angles_deg(line_of(j, *_HIPS), line_of(j, *_SHOULDERS), trunk)
    tc = axes.coordinates(trunk)
    lead = lead_side(handedness)
    arm = j[:, joint(lead, "wrist")] - j[:, joint(lead, "shoulder")]
    hand = j[:, joint(lead, "hand")] - j[:, joint(lead, "wrist")]
    raw = {"pelvis": np.abs(rates(stamps, turn["hip"])), "thorax": np.abs(rates(stamps, turn["shoulder"])),
           "lead_arm": direction_speeds_deg(stamps, arm), "club": direction_speeds_deg(stamps, hand)}
    with np.errstate(invalid="ignore"):
        forward = np.degrees(np.arctan2(tc[:, 1], tc[:, 2]))
        side = np.degrees(np.arctan2(-tc[:, 0], tc[:, 2]))
    return SwingCurves(
        axes=axes, address_index=i_adr, t_s=seconds_of(stamps),
        shoulder_turn_deg=turn["shoulder"], hip_turn_deg=turn["hip"], x_factor_deg=xf,
        hand_speed_mps=running_median(stamps, grip_speeds(stamps, j)),
        grip_m=axes.coordinates(j[:, list(_HANDS)].mean(axis=1) - adr[_PELVIS]),
        head_m=axes.coordinates(j[:, _HEAD] - adr[_HEAD]),
        pelvis_m=axes.coordinates(j[:, _PELVIS] - adr[_PELVIS]),
        spine_forward_bend_deg=forward, spine_side_bend_deg=side,
        segment_speeds_dps={k: running_median(stamps, v) for k, v in raw.items()})


def _peak(values: FloatArray, lo: int, hi: int) -> int | None:
    """Index of the largest finite value in values[lo:hi + 1] (None if there is none). A running median
    flattens a peak narrower than its window into a run of equal values: the middle of that run is
    taken, so a symmetric peak is found where it is."""
    seg = values[lo:hi + 1]
    ok = np.isfinite(seg)
    if not ok.any():
        return None
    top = np.flatnonzero(seg == np.max(seg[ok]))
    return lo + int(top[len(top) // 2])


def _at(values: FloatArray, i: int | None) -> float:
    return float(values[i]) if i is not None else float("nan")


def _event_metrics(out: dict[str, float], c: SwingCurves, j: FloatArray, stamps: IntArray,
                   idx: dict[str, int | None], handedness: str, club_length_m: float) -> None:
    """The metrics that need the address curves (fills ``out`` in place)."""
    i_top, i_imp = idx["top"], idx["impact"]
    out["shoulder_turn_impact_deg"] = _at(c.shoulder_turn_deg, i_imp)
    out["hip_turn_impact_deg"] = _at(c.hip_turn_deg, i_imp)
    for ev, i in (("top", i_top), ("impact", i_imp)):
        out[f"pelvis_sway_{ev}_m"] = _at(c.pelvis_m[:, 0], i)
        out[f"head_sway_{ev}_m"] = _at(c.head_m[:, 0], i)
        out[f"head_lift_{ev}_m"] = _at(c.head_m[:, 2], i)
    out["pelvis_thrust_impact_m"] = _at(c.pelvis_m[:, 1], i_imp)
    for ev, i in (("address", c.address_index), ("impact", i_imp)):
        out[f"spine_forward_bend_{ev}_deg"] = _at(c.spine_forward_bend_deg, i)
        out[f"spine_side_bend_{ev}_deg"] = _at(c.spine_side_bend_deg, i)
    grip = j[:, list(_HANDS)].mean(axis=1)
    i_adr = c.address_index
    i_pk = _peak(c.hand_speed_mps, i_adr, len(stamps) - 1)
    out["hand_speed_peak_frame"] = float(i_pk) if i_pk is not None else float("nan")
    lead = lead_side(handedness)
    if i_top is not None and i_top > i_adr:
        out["swing_plane_backswing_deg"] = plane_inclination_deg(grip[i_adr:i_top + 1], c.axes.up)
        top = j[i_top]
        shoulder, elbow, wrist, hand = (top[joint(lead, p)] for p in ("shoulder", "elbow", "wrist", "hand"))
        arm = wrist - shoulder
        if np.isfinite(arm).all() and np.linalg.norm(arm) > 1e-9:
            out["lead_arm_angle_top_deg"] = 90.0 - _angle_between_deg(arm, c.axes.up)
        out["lead_elbow_bend_top_deg"] = _angle_between_deg(elbow - shoulder, wrist - elbow)
        out["wrist_hinge_top_deg"] = _angle_between_deg(wrist - elbow, hand - wrist)
    if i_top is not None and i_imp is not None and i_imp > i_top:
        xf_top = c.x_factor_deg[i_top]
        i_mid = _nearest(stamps, (int(stamps[i_top]) + int(stamps[i_imp])) // 2)
        i_xf = _peak(c.x_factor_deg, i_top, i_mid if i_mid is not None else i_top)
        out["x_factor_stretch_deg"] = _at(c.x_factor_deg, i_xf) - float(xf_top)
        out["swing_plane_downswing_deg"] = plane_inclination_deg(grip[i_top:i_imp + 1], c.axes.up)
        end = int(np.searchsorted(stamps, int(stamps[i_imp]) + int(SEQUENCE_AFTER_IMPACT_S * 1e9),
                                  side="right")) - 1
        times = []
        for seg in SEQUENCE:
            i = _peak(c.segment_speeds_dps[seg], i_top, end)
            out[f"{seg}_peak_speed_dps"] = _at(c.segment_speeds_dps[seg], i)
            times.append(float("nan") if i is None else (int(stamps[i]) - int(stamps[i_imp])) * 1e-9)
            out[f"{seg}_peak_from_impact_s"] = times[-1]
        if np.isfinite(times).all():
            out["kinematic_sequence_in_order"] = float(np.all(np.diff(times) >= 0))
    if i_imp is not None:
        if i_pk is not None:
            out["hand_speed_peak_from_impact_s"] = (int(stamps[i_pk]) - int(stamps[i_imp])) * 1e-9
        lever = grip - j[:, joint(lead, "shoulder")]
        head_speed = np.radians(direction_speeds_deg(stamps, lever)) * (
            np.linalg.norm(lever, axis=1) + club_length_m)
        out["club_head_speed_impact_mps"] = float(running_median(stamps, head_speed)[i_imp])


def compute_metrics(stamps_ns: np.ndarray, joints: np.ndarray, phases: Mapping[str, int], *,
                    handedness: str = "right",
                    up: FloatArray | tuple[float, float, float] = CAMERA_UP,
                    club_length_m: float = CLUB_LENGTH_M) -> dict[str, float]:
    """Every metric in :data:`METRIC_NAMES` (NaN where not yet known).

    stamps_ns: (T,) int ns, strictly increasing; joints: (T, J, 3) float64 m, skeleton joint order
    (NaN rows for frames without a fit); phases: {phase name: event image stamp ns}; handedness:
    'right' or 'left' (names the lead side); up: (3,) the upward direction in the joints' frame;
    club_length_m: grip -> club head, m, for the club-head speed estimate.
    Raises MetricsError (a ValueError) on mismatched shapes, non-increasing stamps or an unknown
    handedness.
    """
    lead_side(handedness)
    stamps, joints = _checked(stamps_ns, joints)
    out = dict.fromkeys(METRIC_NAMES, float("nan"))
    out["backswing_s"] = _seconds(phases, "address", "top")
    out["downswing_s"] = _seconds(phases, "top", "impact")
    out["swing_s"] = _seconds(phases, "address", "finish")
    out["tempo_ratio"] = out["backswing_s"] / out["downswing_s"]

    speed = running_median(stamps, grip_speeds(stamps, joints))
    if speed.size:
        out["hand_speed_mps"] = float(speed[-1])
        if np.isfinite(speed).any():
            out["hand_speed_peak_mps"] = float(np.nanmax(speed))
    i_imp = _nearest(stamps, phases.get("impact"))
    if i_imp is not None:
        out["hand_speed_impact_mps"] = float(speed[i_imp])

    i_adr, i_top = _nearest(stamps, phases.get("address")), _nearest(stamps, phases.get("top"))
    if i_adr is not None and i_top is not None:
        adr, top = joints[i_adr], joints[i_top]
        if np.isfinite(adr).all() and np.isfinite(top).all():
            axis_adr = adr[_TRUNK[1]] - adr[_TRUNK[0]]
            axis_top = top[_TRUNK[1]] - top[_TRUNK[0]]
            s_adr, s_top = _line(adr, _SHOULDERS), _line(top, _SHOULDERS)
            h_adr, h_top = _line(adr, _HIPS), _line(top, _HIPS)
            out["shoulder_turn_top_deg"] = abs(_signed_angle_deg(s_adr, s_top, axis_adr))
            out["hip_turn_top_deg"] = abs(_signed_angle_deg(h_adr, h_top, axis_adr))
            out["x_factor_top_deg"] = abs(_signed_angle_deg(h_top, s_top, axis_top))
    curves = swing_curves(stamps, joints, phases, handedness, up)
    if curves is not None:
        _event_metrics(out, curves, joints, stamps, {"top": i_top, "impact": i_imp}, handedness,
                       club_length_m)
    return out
