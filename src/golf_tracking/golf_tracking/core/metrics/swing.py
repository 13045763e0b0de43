"""Coaching metrics of one swing from its 3-D joint trajectory and its key-posture events.

Inputs are what the suite publishes: fitted 3-D joints per frame (camera optical frame, metres, in
:data:`golf_tracking.core.mocap.skeleton.JOINT_NAMES` order; any static camera gives the same speeds and
angles) and the phase events (address, top, impact, finish) as image stamps in ns. Every metric is
NaN until the frames and events it needs exist, so the same function serves a live stream (called on
the history so far) and a finished recording.

Metrics (SI units; angles in degrees because coaches read them that way):

* ``backswing_s`` (address -> top), ``downswing_s`` (top -> impact), ``swing_s`` (address -> finish),
  and ``tempo_ratio`` = backswing / downswing (tour players are close to 3).
* ``hand_speed_mps``: speed of the grip (midpoint of the two hands) at the latest frame;
  ``hand_speed_peak_mps`` over the frames so far; ``hand_speed_impact_mps`` at the impact frame.
  Velocities are central differences over the stamps (one-sided at the ends), then a running median
  over ``SPEED_MEDIAN_S`` (5 frames at 30 fps): a fitted trajectory has one-frame glitches (the fit
  re-anchoring its time), and a peak must not be made of one. On the true swings of the example bags
  the median reads the peak 4-8 % below the raw central differences.
* ``shoulder_turn_top_deg`` / ``hip_turn_top_deg``: rotation of the shoulder line (left -> right
  shoulder) / hip line from address to the top, about the trunk axis at address (pelvis -> lower
  neck), i.e. measured in the plane the trunk turns in; ``x_factor_top_deg``: the angle between the
  shoulder line and the hip line at the top about the trunk axis at the top.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.mocap.skeleton import JOINT_INDEX

METRIC_NAMES: tuple[str, ...] = (
    "backswing_s", "downswing_s", "swing_s", "tempo_ratio",
    "hand_speed_mps", "hand_speed_peak_mps", "hand_speed_impact_mps",
    "shoulder_turn_top_deg", "hip_turn_top_deg", "x_factor_top_deg",
)

_HANDS = (JOINT_INDEX["left_hand"], JOINT_INDEX["right_hand"])
_SHOULDERS = (JOINT_INDEX["left_shoulder"], JOINT_INDEX["right_shoulder"])
_HIPS = (JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"])
_TRUNK = (JOINT_INDEX["pelvis"], JOINT_INDEX["lower_neck"])
_JOINTS = len(JOINT_INDEX)

#: Width (s) of the running median over the grip speeds.
SPEED_MEDIAN_S = 0.15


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


def compute_metrics(stamps_ns: np.ndarray, joints: np.ndarray,
                    phases: Mapping[str, int]) -> dict[str, float]:
    """Every metric in :data:`METRIC_NAMES` (NaN where not yet known).

    stamps_ns: (T,) int ns, strictly increasing; joints: (T, J, 3) float64 m, skeleton joint order
    (NaN rows for frames without a fit); phases: {phase name: event image stamp ns}.
    Raises ValueError on mismatched shapes or non-increasing stamps.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (_JOINTS, 3) or joints.shape[0] != stamps.shape[0]:
        raise MetricsError(f"joints must be (T, {_JOINTS}, 3) with T = len(stamps) = {stamps.shape[0]}, "
                           f"got {joints.shape}")
    if stamps.size > 1 and np.any(np.diff(stamps) <= 0):
        raise MetricsError("stamps must be strictly increasing")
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
    return out
