"""core.metrics.swing on synthetic trajectories with known tempo, grip speed and turns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.metrics.swing import METRIC_NAMES, compute_metrics, grip_speeds, running_median
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES

J = len(JOINT_NAMES)


def _rot(axis: np.ndarray, deg: float) -> np.ndarray:
    """Rodrigues rotation matrix about a unit axis."""
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    t = math.radians(deg)
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


def _stamps(n: int, fps: float, t0_ns: int = 1_000_000_000) -> np.ndarray:
    return t0_ns + np.round(np.arange(n) * 1e9 / fps).astype(np.int64)


def test_tempo_from_phase_stamps() -> None:
    rng = np.random.default_rng(0)
    fps, n = 60.0, 150
    s = _stamps(n, fps)
    back, down = rng.integers(40, 60), rng.integers(12, 20)
    phases = {"address": int(s[10]), "top": int(s[10 + back]), "impact": int(s[10 + back + down]),
              "finish": int(s[-5])}
    m = compute_metrics(s, rng.normal(size=(n, J, 3)), phases)
    assert m["backswing_s"] == pytest.approx(back / fps, abs=1e-6)
    assert m["downswing_s"] == pytest.approx(down / fps, abs=1e-6)
    assert m["tempo_ratio"] == pytest.approx(back / down, rel=1e-5)
    assert m["swing_s"] == pytest.approx((n - 15) / fps, abs=1e-6)


def test_grip_speed_on_a_circle() -> None:
    """Hands on a circle of radius r at angular speed w: |v| = r w (central differences are within
    the chord's sin(x)/x of it)."""
    rng = np.random.default_rng(1)
    fps, n, r, w = 120.0, 90, 0.7, 9.0
    s = _stamps(n, fps)
    t = (s - s[0]) * 1e-9
    joints = np.repeat(rng.normal(size=(1, J, 3)), n, axis=0)
    centre = np.array([0.1, -0.3, 3.0])
    grip = centre + r * np.stack([np.cos(w * t), np.sin(w * t), np.zeros(n)], axis=1)
    offset = np.array([0.0, 0.0, 0.02])  # the two hands straddle the grip point
    joints[:, JOINT_INDEX["left_hand"]] = grip + offset
    joints[:, JOINT_INDEX["right_hand"]] = grip - offset
    v = grip_speeds(s, joints)
    expect = r * w * math.sin(w / fps) / (w / fps)
    assert np.allclose(v[1:-1], expect, rtol=1e-6)
    impact = int(s[40])
    m = compute_metrics(s, joints, {"impact": impact})
    assert m["hand_speed_impact_mps"] == pytest.approx(expect, rel=1e-6)
    assert m["hand_speed_peak_mps"] == pytest.approx(r * w, rel=2e-2)
    assert m["hand_speed_mps"] == pytest.approx(r * w, rel=2e-2)


def test_a_one_frame_glitch_is_not_the_peak() -> None:
    """A fitted grip that jumps 0.3 m for one frame (the fit re-anchoring its time) makes two raw
    central differences of ~9 m/s; the running median keeps the peak at the true speed r w."""
    rng = np.random.default_rng(4)
    fps, n, r, w = 30.0, 60, 0.6, 6.0
    s = _stamps(n, fps)
    t = (s - s[0]) * 1e-9
    joints = np.repeat(rng.normal(size=(1, J, 3)), n, axis=0)
    grip = np.array([0.0, 0.0, 3.5]) + r * np.stack([np.cos(w * t), np.sin(w * t), np.zeros(n)], axis=1)
    grip[30, 2] += 0.3
    for hand in ("left_hand", "right_hand"):
        joints[:, JOINT_INDEX[hand]] = grip
    raw = grip_speeds(s, joints)
    assert raw.max() > 1.5 * r * w
    m = compute_metrics(s, joints, {"impact": int(s[30])})
    assert m["hand_speed_peak_mps"] == pytest.approx(r * w, rel=0.02)
    assert m["hand_speed_impact_mps"] == pytest.approx(r * w, rel=0.02)


def test_running_median() -> None:
    s = _stamps(9, 30.0)
    v = np.array([1.0, 2.0, 100.0, np.nan, np.nan, np.nan, np.nan, np.nan, 5.0])
    got = running_median(s, v)  # 0.15 s at 30 fps: 5 frames, shorter at the ends, NaNs skipped
    assert got[:4].tolist() == [2.0, 2.0, 2.0, 51.0]
    assert math.isnan(got[5]) and got[7] == 5.0 and got[8] == 5.0
    assert running_median(s[:2], v[:2]).tolist() == [1.0, 2.0]


@pytest.mark.parametrize("shoulder_deg, hip_deg", [(92.0, 47.0), (75.0, 30.0)])
def test_turns_and_x_factor_about_a_tilted_trunk(shoulder_deg: float, hip_deg: float) -> None:
    """Address: trunk tilted forward 40 deg, shoulder and hip lines square to it. Top: the shoulders
    turned by shoulder_deg and the hips by hip_deg about the trunk axis."""
    rng = np.random.default_rng(2)
    tilt = _rot(np.array([1.0, 0.0, 0.0]), 40.0)
    up = tilt @ np.array([0.0, -1.0, 0.0])  # camera frame: y down
    across = tilt @ np.array([1.0, 0.0, 0.0])
    pelvis = np.array([0.0, 0.0, 4.0])
    adr = rng.normal(scale=0.3, size=(J, 3)) + pelvis
    adr[JOINT_INDEX["pelvis"]] = pelvis
    adr[JOINT_INDEX["lower_neck"]] = pelvis + 0.5 * up
    chest = pelvis + 0.45 * up
    for side, sign in (("left", -1.0), ("right", 1.0)):
        adr[JOINT_INDEX[f"{side}_shoulder"]] = chest + sign * 0.2 * across
        adr[JOINT_INDEX[f"{side}_hip"]] = pelvis + sign * 0.12 * across
    top = adr.copy()
    for side in ("left", "right"):
        for part, deg, centre in (("shoulder", shoulder_deg, chest), ("hip", hip_deg, pelvis)):
            k = JOINT_INDEX[f"{side}_{part}"]
            top[k] = centre + _rot(up, deg) @ (adr[k] - centre)
    s = _stamps(2, 30.0)
    m = compute_metrics(s, np.stack([adr, top]), {"address": int(s[0]), "top": int(s[1])})
    assert m["shoulder_turn_top_deg"] == pytest.approx(shoulder_deg, abs=1e-6)
    assert m["hip_turn_top_deg"] == pytest.approx(hip_deg, abs=1e-6)
    assert m["x_factor_top_deg"] == pytest.approx(shoulder_deg - hip_deg, abs=1e-6)


def test_unknown_until_the_events_and_frames_exist() -> None:
    s = _stamps(5, 30.0)
    joints = np.zeros((5, J, 3))
    m = compute_metrics(s, joints, {})
    assert set(m) == set(METRIC_NAMES)
    known = {"hand_speed_mps", "hand_speed_peak_mps"}
    assert all(math.isnan(v) for k, v in m.items() if k not in known)
    assert m["hand_speed_mps"] == 0.0
    # An event outside the recorded frames (the top is still to come) is not looked up.
    late = {"address": int(s[0]), "top": int(s[-1]) + 10**9}
    m = compute_metrics(s, joints, late)
    assert math.isnan(m["shoulder_turn_top_deg"]) and m["backswing_s"] > 1.0
    one = compute_metrics(s[:1], joints[:1], {})
    assert math.isnan(one["hand_speed_mps"])
    empty = compute_metrics(s[:0], joints[:0], {"impact": int(s[0])})
    assert math.isnan(empty["hand_speed_impact_mps"])


def test_frames_without_a_fit_stay_nan() -> None:
    s = _stamps(6, 30.0)
    joints = np.zeros((6, J, 3))
    joints[2] = np.nan
    v = grip_speeds(s, joints)
    assert np.isnan(v[[1, 2, 3]]).all() and np.isfinite(v[[0, 4, 5]]).all()
    m = compute_metrics(s, joints, {"address": int(s[2]), "top": int(s[4])})
    assert math.isnan(m["shoulder_turn_top_deg"])


def test_bad_input_is_named() -> None:
    s = _stamps(4, 30.0)
    with pytest.raises(MetricsError, match="joints must be"):
        compute_metrics(s, np.zeros((4, J - 1, 3)), {})
    with pytest.raises(MetricsError, match="joints must be"):
        compute_metrics(s, np.zeros((3, J, 3)), {})
    with pytest.raises(MetricsError, match="strictly increasing"):
        compute_metrics(s[::-1], np.zeros((4, J, 3)), {})
