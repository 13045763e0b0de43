"""core.metrics.swing coaching metrics on synthetic swings with known answers.

The swings are built in the golfer frame (x toward the target, y away from the ball, z up: a
right-handed golfer faces -y) and seen through a seeded random camera rotation, with ``up`` = the
golfer's z in that camera, so every answer also holds for a camera that is not level.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.metrics.kinematics import golfer_axes, lead_side, trail_side
from golf_tracking.core.metrics.swing import CLUB_LENGTH_M, METRIC_INFO, METRIC_NAMES, compute_metrics
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES, MIRROR_INDEX

J = len(JOINT_NAMES)
FPS = 60.0
ADDRESS = {
    "pelvis": (0.0, 0.0, 1.0), "lower_neck": (0.0, -0.25, 1.45), "head": (0.0, -0.35, 1.6),
    "left_hip": (0.12, 0.0, 1.0), "right_hip": (-0.12, 0.0, 1.0),
    "left_shoulder": (0.2, -0.25, 1.4), "right_shoulder": (-0.2, -0.25, 1.4),
    "left_ankle": (0.2, 0.0, 0.08), "right_ankle": (-0.2, 0.0, 0.08),
    "left_elbow": (0.15, -0.4, 1.15), "right_elbow": (-0.1, -0.4, 1.15),
    "left_wrist": (0.05, -0.45, 0.9), "right_wrist": (0.0, -0.45, 0.9),
    "left_hand": (0.03, -0.47, 0.82), "right_hand": (0.0, -0.47, 0.82),
}
TRUNK = np.array(ADDRESS["lower_neck"]) - np.array(ADDRESS["pelvis"])
UPPER = ("lower_neck", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
         "left_wrist", "right_wrist", "left_hand", "right_hand")


def _rot(axis: np.ndarray, deg: float) -> np.ndarray:
    a = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    t = math.radians(deg)
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


def _address() -> np.ndarray:
    pose = np.tile(np.array(ADDRESS["pelvis"]), (J, 1))
    for name, p in ADDRESS.items():
        pose[JOINT_INDEX[name]] = p
    return pose


def _camera(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A seeded random rotation and translation golfer -> camera."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q, np.array([0.1, -0.2, 4.0])


def _view(world: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(T, J, 3) golfer-frame joints -> camera-frame joints and the camera's up."""
    rot, t = _camera(seed)
    return world @ rot.T + t, rot[:, 2]


def _stamps(n: int) -> np.ndarray:
    return 1_000_000_000 + np.round(np.arange(n) * 1e9 / FPS).astype(np.int64)


def _turn(pose: np.ndarray, names: tuple[str, ...], deg: float) -> None:
    """Rotate the named joints about the address trunk axis through the pelvis, in place."""
    rot = _rot(TRUNK, deg)
    centre = np.array(ADDRESS["pelvis"])
    for n in names:
        pose[JOINT_INDEX[n]] = centre + rot @ (pose[JOINT_INDEX[n]] - centre)


def _three_postures(shoulder_top: float, hip_top: float, shoulder_imp: float, hip_imp: float,
                    shift_top: np.ndarray, shift_imp: np.ndarray) -> np.ndarray:
    """Address, top, impact. Turns in the backswing direction (clockwise seen from above for a
    right-hander, i.e. negative about z); the whole body translated by shift_*."""
    adr = _address()
    out = [adr]
    for s_deg, h_deg, shift in ((shoulder_top, hip_top, shift_top), (shoulder_imp, hip_imp, shift_imp)):
        p = adr.copy()
        _turn(p, UPPER, -s_deg)
        _turn(p, ("left_hip", "right_hip"), -h_deg)
        out.append(p + shift)
    return np.stack(out)


def _median_peak(total: float, sigma_s: float) -> float:
    """Peak of the running median (9 frames at 60 fps) of a Gaussian speed profile moving ``total``
    with std ``sigma_s``: the median of a window centred on a symmetric peak is its 5th largest value,
    the profile 2 frames off the centre (central differences of the path read 1-2 % lower)."""
    return total / (sigma_s * math.sqrt(2 * math.pi)) * math.exp(-((2 / FPS) ** 2) / (2 * sigma_s**2))


def _phases(s: np.ndarray, *frames: int) -> dict[str, int]:
    return {p: int(s[f]) for p, f in zip(("address", "top", "impact", "finish"), frames)}


def test_names_have_units_and_meanings() -> None:
    assert len(METRIC_NAMES) >= 25 and len(set(METRIC_NAMES)) == len(METRIC_NAMES)
    assert METRIC_NAMES[:10] == ("backswing_s", "downswing_s", "swing_s", "tempo_ratio", "hand_speed_mps",
                                 "hand_speed_peak_mps", "hand_speed_impact_mps", "shoulder_turn_top_deg",
                                 "hip_turn_top_deg", "x_factor_top_deg")
    for name, (unit, meaning) in METRIC_INFO.items():
        assert meaning and unit in ("", "s", "m", "m/s", "deg", "deg/s", "frame"), name


def test_lead_side_follows_handedness() -> None:
    assert (lead_side("right"), trail_side("right")) == ("left", "right")
    assert (lead_side("left"), trail_side("left")) == ("right", "left")
    with pytest.raises(MetricsError, match="handedness"):
        lead_side("ambidextrous")


def test_golfer_axes_of_a_tilted_camera() -> None:
    cam, up = _view(_address()[None])
    rot, _ = _camera(0)
    axes = golfer_axes(cam[0], "right", up)
    np.testing.assert_allclose(axes.target, rot[:, 0], atol=1e-12)
    np.testing.assert_allclose(axes.facing, -rot[:, 1], atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_turns_sways_and_lifts_at_top_and_impact(seed: int) -> None:
    shift_top, shift_imp = np.array([-0.05, 0.0, 0.02]), np.array([0.08, -0.03, 0.04])
    world = _three_postures(90.0, 45.0, -20.0, -40.0, shift_top, shift_imp)
    cam, up = _view(world, seed)
    s = _stamps(3)
    m = compute_metrics(s, cam, _phases(s, 0, 1, 2), up=up)
    assert m["shoulder_turn_top_deg"] == pytest.approx(90.0, abs=1e-9)
    assert m["hip_turn_top_deg"] == pytest.approx(45.0, abs=1e-9)
    assert m["shoulder_turn_impact_deg"] == pytest.approx(-20.0, abs=1e-9)
    assert m["hip_turn_impact_deg"] == pytest.approx(-40.0, abs=1e-9)
    for ev, shift in (("top", shift_top), ("impact", shift_imp)):
        assert m[f"pelvis_sway_{ev}_m"] == pytest.approx(shift[0], abs=1e-12)
        assert m[f"head_sway_{ev}_m"] == pytest.approx(shift[0], abs=1e-9)
        assert m[f"head_lift_{ev}_m"] == pytest.approx(shift[2], abs=1e-9)
    # thrust is toward the ball = -y for this golfer
    assert m["pelvis_thrust_impact_m"] == pytest.approx(-shift_imp[1], abs=1e-12)


def test_spine_bends() -> None:
    world = _three_postures(0.0, 0.0, 0.0, 0.0, np.zeros(3), np.zeros(3))
    # impact: the upper body leans away from the target (-x) by 12 deg, about the facing axis (-y)
    centre = np.array(ADDRESS["pelvis"])
    lean = _rot(np.array([0.0, -1.0, 0.0]), 12.0)
    for n in UPPER:
        k = JOINT_INDEX[n]
        world[2, k] = centre + lean @ (world[2, k] - centre)
    cam, up = _view(world, 3)
    s = _stamps(3)
    m = compute_metrics(s, cam, _phases(s, 0, 1, 2), up=up)
    fwd = math.degrees(math.atan2(0.25, 0.45))
    assert m["spine_forward_bend_address_deg"] == pytest.approx(fwd, abs=1e-9)
    assert m["spine_side_bend_address_deg"] == pytest.approx(0.0, abs=1e-9)
    # the leaned trunk: (0.45 sin 12, -0.25, 0.45 cos 12) -> side = atan2(0.45 sin 12, 0.45 cos 12) = 12
    assert m["spine_side_bend_impact_deg"] == pytest.approx(12.0, abs=1e-9)
    assert m["spine_forward_bend_impact_deg"] == pytest.approx(
        math.degrees(math.atan2(0.25, 0.45 * math.cos(math.radians(12.0)))), abs=1e-9)


def test_lead_arm_elbow_and_wrist_at_the_top() -> None:
    world = _three_postures(0.0, 0.0, 0.0, 0.0, np.zeros(3), np.zeros(3))
    top = world[1]
    sh = top[JOINT_INDEX["left_shoulder"]]
    # upper arm 35 deg above horizontal along -x, forearm bent 20 deg further up, hand hinged 70 deg
    d_up = np.array([-math.cos(math.radians(35)), 0.0, math.sin(math.radians(35))])
    d_fore = _rot(np.array([0.0, 1.0, 0.0]), -20.0) @ d_up
    d_hand = _rot(np.array([0.0, 1.0, 0.0]), -70.0) @ d_fore
    top[JOINT_INDEX["left_elbow"]] = sh + 0.3 * d_up
    top[JOINT_INDEX["left_wrist"]] = sh + 0.3 * d_up + 0.28 * d_fore
    top[JOINT_INDEX["left_hand"]] = top[JOINT_INDEX["left_wrist"]] + 0.08 * d_hand
    cam, up = _view(world, 4)
    s = _stamps(3)
    m = compute_metrics(s, cam, _phases(s, 0, 1, 2), up=up)
    arm = 0.3 * d_up + 0.28 * d_fore
    assert m["lead_arm_angle_top_deg"] == pytest.approx(
        math.degrees(math.asin(arm[2] / np.linalg.norm(arm))), abs=1e-9)
    assert m["lead_elbow_bend_top_deg"] == pytest.approx(20.0, abs=1e-9)
    assert m["wrist_hinge_top_deg"] == pytest.approx(70.0, abs=1e-9)


def _circle_swing(n: int, omega: float, incline_deg: float) -> np.ndarray:
    """Both hands on a circle of radius 0.6 m about the lead shoulder at omega rad/s, in a plane through
    the target line inclined incline_deg to the ground; the rest of the body still."""
    adr = _address()
    world = np.repeat(adr[None], n, axis=0)
    sh = adr[JOINT_INDEX["left_shoulder"]]
    tilt = _rot(np.array([1.0, 0.0, 0.0]), 90.0 - incline_deg)  # the ring starts vertical
    t = np.arange(n) / FPS
    ring = np.stack([np.cos(omega * t), np.zeros(n), -np.sin(omega * t)], axis=1) * 0.6
    grip = sh + ring @ tilt.T
    for side in ("left", "right"):
        world[:, JOINT_INDEX[f"{side}_hand"]] = grip
    return world


def test_swing_planes_and_club_head_speed() -> None:
    n, omega = 40, 6.0
    world = _circle_swing(n, omega, 60.0)
    cam, up = _view(world, 5)
    s = _stamps(n)
    m = compute_metrics(s, cam, _phases(s, 2, 15, 30, 38), up=up)
    # the hand path's plane is the ring's: 60 deg to the ground (about the target line, +/- sign alike)
    assert m["swing_plane_backswing_deg"] == pytest.approx(60.0, abs=1e-6)
    assert m["swing_plane_downswing_deg"] == pytest.approx(60.0, abs=1e-6)
    # a circle of radius r about the lead shoulder at omega: the club head moves at omega (r + L)
    chord = 2 * math.sin(omega / FPS) / (2 / FPS)  # the central difference of a circle, sin(w dt)/dt
    assert m["club_head_speed_impact_mps"] == pytest.approx(chord * (0.6 + CLUB_LENGTH_M), rel=1e-6)
    assert m["hand_speed_impact_mps"] == pytest.approx(chord * 0.6, rel=1e-6)


def test_peak_hand_speed_frame() -> None:
    """The grip moves along the target line with a Gaussian speed profile (sigma 50 ms) peaking at
    frame 27 -- narrower than the running median, which flattens its top."""
    n, peak = 50, 27
    t = np.arange(n) / FPS
    x = 0.4 * 0.5 * (1.0 + np.vectorize(math.erf)((t - peak / FPS) / (0.05 * math.sqrt(2))))
    world = np.repeat(_address()[None], n, axis=0)
    for side in ("left", "right"):
        world[:, JOINT_INDEX[f"{side}_hand"], 0] += x
    cam, up = _view(world, 9)
    s = _stamps(n)
    m = compute_metrics(s, cam, _phases(s, 5, 20, 30), up=up)
    assert m["hand_speed_peak_frame"] == peak
    assert m["hand_speed_peak_from_impact_s"] == pytest.approx((peak - 30) / FPS, abs=1e-9)
    assert m["hand_speed_peak_mps"] == pytest.approx(_median_peak(0.4, 0.05), rel=0.02)


def test_x_factor_stretch_in_the_early_downswing() -> None:
    s = _stamps(5)  # address, top, two early-downswing frames, impact
    frames = []
    for sh, hip in ((0.0, 0.0), (90.0, 45.0), (88.0, 35.0), (70.0, 20.0), (-20.0, -40.0)):
        p = _address()
        _turn(p, UPPER, -sh)
        _turn(p, ("left_hip", "right_hip"), -hip)
        frames.append(p)
    cam, up = _view(np.stack(frames), 6)
    m = compute_metrics(s, cam, {"address": int(s[0]), "top": int(s[1]), "impact": int(s[4])}, up=up)
    assert m["x_factor_top_deg"] == pytest.approx(45.0, abs=0.5)  # about the top's own trunk axis
    # peak of (shoulder - hip) over frames top..midway (frames 1-3 here: 45, 53, 50) minus the top's
    assert m["x_factor_stretch_deg"] == pytest.approx(53.0 - 45.0, abs=1.0)


def _sequence_swing(peaks_s: dict[str, float], n: int = 90) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis, thorax, lead arm and lead hand each turning 90 deg with a Gaussian angular speed
    (sigma 40 ms) peaking at peaks_s[segment] s; returns stamps and camera-frame joints."""
    t = np.arange(n) / FPS
    adr = _address()
    world = np.repeat(adr[None], n, axis=0)

    def angle(centre: float) -> np.ndarray:
        return 90.0 * 0.5 * (1.0 + np.vectorize(math.erf)((t - centre) / (0.04 * math.sqrt(2))))

    hips, chest, arm, hand = (angle(peaks_s[k]) for k in ("pelvis", "thorax", "lead_arm", "club"))
    arm0 = adr[JOINT_INDEX["left_wrist"]] - adr[JOINT_INDEX["left_shoulder"]]
    hand0 = adr[JOINT_INDEX["left_hand"]] - adr[JOINT_INDEX["left_wrist"]]
    # rotation axes normal to the arm and the hand: their directions turn at the full angular speed
    arm_axis, hand_axis = np.cross(arm0, [1.0, 0.0, 0.0]), np.cross(hand0, [1.0, 0.0, 0.0])
    for i in range(n):
        _turn(world[i], ("left_hip", "right_hip"), hips[i])
        _turn(world[i], ("left_shoulder", "right_shoulder"), chest[i])
        wrist = world[i, JOINT_INDEX["left_shoulder"]] + _rot(arm_axis, arm[i]) @ arm0
        world[i, JOINT_INDEX["left_wrist"]] = wrist
        world[i, JOINT_INDEX["left_hand"]] = wrist + _rot(hand_axis, hand[i]) @ hand0
    cam, _ = _view(world, 7)
    return _stamps(n), cam


@pytest.mark.parametrize("order, in_order", [(("pelvis", "thorax", "lead_arm", "club"), 1.0),
                                             (("thorax", "pelvis", "lead_arm", "club"), 0.0)])
def test_kinematic_sequence(order: tuple[str, ...], in_order: float) -> None:
    peaks = {seg: 0.6 + 0.1 * k for k, seg in enumerate(order)}  # 0.6, 0.7, 0.8, 0.9 s
    s, cam = _sequence_swing(peaks)
    rot, _ = _camera(7)
    impact = 0.85
    phases = {"address": int(s[3]), "top": int(s[24]), "impact": int(s[int(round(impact * FPS))])}
    m = compute_metrics(s, cam, phases, up=rot[:, 2])
    for seg, at in peaks.items():
        assert m[f"{seg}_peak_from_impact_s"] == pytest.approx(at - impact, abs=0.5 / FPS), seg
        assert m[f"{seg}_peak_speed_dps"] == pytest.approx(_median_peak(90.0, 0.04), rel=0.02), seg
    assert m["kinematic_sequence_in_order"] == in_order


def test_a_left_handed_swing_is_the_mirror_image() -> None:
    world = _three_postures(85.0, 40.0, -15.0, -35.0, np.array([-0.04, 0.01, 0.01]),
                            np.array([0.06, -0.02, 0.03]))
    mirrored = world[:, MIRROR_INDEX] * np.array([-1.0, 1.0, 1.0])
    s = _stamps(3)
    phases = _phases(s, 0, 1, 2)
    cam_r, up = _view(world, 8)
    cam_l, _ = _view(mirrored, 8)
    right = compute_metrics(s, cam_r, phases, handedness="right", up=up)
    left = compute_metrics(s, cam_l, phases, handedness="left", up=up)
    known = [k for k, v in right.items() if math.isfinite(v)]
    assert len(known) >= 20
    for k in known:
        assert left[k] == pytest.approx(right[k], abs=1e-9), k
    wrong = compute_metrics(s, cam_l, phases, handedness="right", up=up)
    assert wrong["pelvis_sway_impact_m"] == pytest.approx(-right["pelvis_sway_impact_m"], abs=1e-9)
