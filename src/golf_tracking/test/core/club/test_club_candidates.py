"""Shaft hypotheses and the thin bar along a line on drawn bars; the configuration's settings and the
package's error type."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from golf_tracking.core.club import (
    ClubConfig,
    ClubError,
    EvidenceConfig,
    FollowConfig,
    PhaseConfig,
    RefineConfig,
    body_distance,
    detect_shaft_candidates,
    follow_shaft,
    shaft_evidence,
)
from golf_tracking.core.config import settings_of


def _bar_scene(angle_deg: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Textured plate, a grey 'body' blob and a 3-px bright bar leaving it.

    Returns (frame, plate, mask, [hands, head])."""
    rng = np.random.default_rng(seed)
    plate = cv2.GaussianBlur(rng.integers(40, 200, (240, 320, 3), dtype=np.uint8), (0, 0), 1.5)
    frame = plate.copy()
    mask = np.zeros((240, 320), np.uint8)
    cv2.ellipse(frame, (160, 150), (25, 60), 0, 0, 360, (60, 60, 90), -1)
    cv2.ellipse(mask, (160, 150), (25, 60), 0, 0, 360, 255, -1)
    hands = np.array([175.0, 120.0])
    a = math.radians(angle_deg)
    head = hands + 100.0 * np.array([math.cos(a), math.sin(a)])
    cv2.line(
        frame,
        tuple(int(round(v * 16)) for v in hands),
        tuple(int(round(v * 16)) for v in head),
        (230, 230, 235),
        3,
        cv2.LINE_AA,
        4,
    )
    cv2.line(mask, tuple(int(round(v)) for v in hands), tuple(int(round(v)) for v in head), 255, 3)
    return frame, plate, mask, np.stack([hands, head])


@pytest.mark.parametrize("angle", [-60.0, 10.0, 75.0])
def test_bar_is_the_best_hypothesis(angle: float) -> None:
    frame, plate, mask, truth = _bar_scene(angle)
    cands = detect_shaft_candidates(frame, mask, background=plate)
    assert len(cands) >= 1
    seg = cands.segments[0]
    d = seg[2:] - seg[:2]
    got = math.degrees(math.atan2(d[1], d[0]))
    assert abs((got - angle + 90) % 180 - 90) < 1.0  # line angle (orientation is the tracker's job)
    # both ends of the hypothesis lie on the bar near its true ends
    ends = [min(np.linalg.norm(seg[:2] - t), np.linalg.norm(seg[2:] - t)) for t in truth]
    assert max(ends) < 12.0  # the anti-aliased round tip fades over a few px


def test_evidence_and_body_distance() -> None:
    frame, plate, mask, truth = _bar_scene(10.0)
    ev = shaft_evidence(frame, mask, plate)
    mid = ((truth[0] + truth[1]) / 2).round().astype(int)
    assert ev[mid[1], mid[0]] > 100  # the bar is bright evidence
    assert ev[150, 160] < 30  # the inside of the body blob is not
    dist = body_distance(mask)
    assert dist is not None
    assert dist[150, 160] == 0 and dist[int(truth[1, 1]), int(truth[1, 0])] > 60
    assert body_distance(np.zeros((20, 20), np.uint8)) is None


def test_config_and_input_validation() -> None:
    with pytest.raises(ClubError, match="lookahead"):
        ClubConfig(lookahead=-1)
    with pytest.raises(ClubError, match="extend_fraction"):
        FollowConfig(extend_fraction=0.0)
    with pytest.raises(ClubError, match="extend_jump_px"):
        FollowConfig(extend_jump_px=-1.0)
    with pytest.raises(ClubError, match="max_pair_width_px"):
        EvidenceConfig(max_pair_width_px=0.0)
    with pytest.raises(ClubError, match="hang_min_deg"):
        RefineConfig(hang_min_deg=0.0)
    with pytest.raises(ClubError, match="hang_gap_px"):
        RefineConfig(hang_gap_px=-1.0)
    with pytest.raises(ClubError, match="uint8"):
        shaft_evidence(np.zeros((10, 10), np.float32), None)
    with pytest.raises(ClubError, match="does not match"):
        shaft_evidence(np.zeros((10, 10), np.uint8), np.zeros((11, 10), np.uint8))
    with pytest.raises(ClubError, match="key_times"):
        PhaseConfig(key_times=(0.0, 0.8, 0.7, 1.0))
    assert issubclass(ClubError, ValueError)  # callers that catch ValueError keep working


def test_node_settings_are_declared_by_the_configs() -> None:
    """The settings the club_tracker node exposes, with the node's ranges, and their defaults."""
    club = {s.name: s for s in settings_of(ClubConfig)}
    assert sorted(club) == ["grip_extension", "lookahead", "max_gap"]
    assert (club["lookahead"].default, club["lookahead"].lo, club["lookahead"].hi) == (3, 0, 30)
    assert (club["grip_extension"].lo, club["grip_extension"].hi) == (0.0, 0.5)
    assert (club["max_gap"].lo, club["max_gap"].hi) == (1, 1000)
    cfg = ClubConfig(lookahead=5, grip_extension=0.1, max_gap=7)
    assert (cfg.lookahead, cfg.grip_extension, cfg.max_gap) == (5, 0.1, 7)
    assert ClubConfig().grip_extension == club["grip_extension"].default
    phase = {s.name: s for s in settings_of(PhaseConfig)}
    assert sorted(phase) == ["key_times", "nominal_swing_s"]
    assert (phase["nominal_swing_s"].lo, phase["nominal_swing_s"].hi) == (0.2, 20.0)
    assert PhaseConfig().key_times == phase["key_times"].default


def test_follow_shaft_recovers_the_whole_bar_from_a_piece() -> None:
    frame, _, _, truth = _bar_scene(30.0)
    # the scene's bar is 3 px wide in a 240-px image (a 6-px shaft at 480): the profile's sides must
    # clear it (the default, 4 px at 480, suits the rendered 2-3 px shafts)
    cfg = ClubConfig(follow=FollowConfig(ridge_half_px=8.0))
    hands, head = truth
    u = (head - hands) / np.linalg.norm(head - hands)
    # a piece in the middle of the bar, 2 deg off and 1 px across (what LSD gives over texture)
    a = hands + 40 * u + np.array([-u[1], u[0]]) * 1.0
    rot = np.array([[math.cos(0.035), -math.sin(0.035)], [math.sin(0.035), math.cos(0.035)]])
    b = a + rot @ (30 * u)
    got = follow_shaft(frame, a, b, cfg)
    assert got is not None
    assert np.linalg.norm(got[0] - hands) < 4.0  # followed out to the hands end
    # an occluder across the bar near the hands (a limb, not bar-coloured) is jumped: the bar
    # reappears beyond it (and the walk still stops at the bar's end, not in the body beyond)
    occl = frame.copy()
    c = (hands + 15 * u).round().astype(int)
    cv2.circle(occl, (int(c[0]), int(c[1])), 7, (70, 110, 200), -1)
    got = follow_shaft(occl, a, b, cfg)
    assert got is not None and np.linalg.norm(got[0] - hands) < 4.0
    # a stretch of the bar of almost the background's colour (a grey shaft against a pale sky) is
    # followed only where the foreground mask has it as a thin bar
    sky = np.full((240, 320, 3), 200, np.uint8)
    faint = np.full((240, 320, 3), 200, np.uint8)
    bar_mask = np.zeros((240, 320), np.uint8)
    for img, lo, colour in ((faint, 0, (206, 206, 206)), (faint, 40, (240, 240, 240)), (bar_mask, 0, 255)):
        p0, p1 = hands + lo * u, hands + 100.0 * u
        cv2.line(img, tuple(int(round(v)) for v in p0), tuple(int(round(v)) for v in p1), colour, 3)
    assert follow_shaft(sky, a, b, cfg) is None  # (no bar at all on a plain plate)
    got = follow_shaft(faint, a, b, cfg)
    assert got is not None and float((got[0] - hands) @ u) > 30.0  # stops where the contrast fades
    got = follow_shaft(faint, a, b, cfg, bar_mask)
    assert got is not None and np.linalg.norm(got[0] - hands) < 4.0
    # not on a bar (inside the uniform body blob): nothing to follow
    assert follow_shaft(frame, np.array([150.0, 150.0]), np.array([150.0, 190.0]), cfg) is None
    off = ClubConfig(follow=FollowConfig(ridge_half_px=8.0, extend_px=0.0))
    assert follow_shaft(frame, a, b, off) is None


def test_follow_shaft_stops_where_the_bar_changes_colour() -> None:
    """At the takeaway face-on a finger (a thin skin-coloured bar) continues the shaft's line past the
    hands: the walk went on along it (7-15 px past the true hands). The hands end goes back over an
    off-colour tail to where the shaft's own colour resumes."""
    frame, _, _, truth = _bar_scene(30.0)
    cfg = ClubConfig(follow=FollowConfig(ridge_half_px=8.0))
    hands, head = truth
    u = (head - hands) / np.linalg.norm(head - hands)
    finger = hands - 4.0 * u  # 8 px at 480 lines (and the 3-px line's round caps)
    p0, p1 = (tuple(int(round(v)) for v in q) for q in (finger, hands))
    cv2.line(frame, p0, p1, (120, 155, 210), 3)
    a, b = hands + 40 * u, hands + 70 * u
    got = follow_shaft(frame, a, b, cfg, colour_trim=False)
    assert got is not None and float((hands - got[0]) @ u) > 3.0  # ran on along the finger
    got = follow_shaft(frame, a, b, cfg)
    assert got is not None and np.linalg.norm(got[0] - hands) < 3.0
    # a tail longer than extend_colour_trim_px is left alone (a shaft of two colours, not a finger)
    short = ClubConfig(follow=FollowConfig(ridge_half_px=8.0, extend_colour_trim_px=4.0))
    got = follow_shaft(frame, a, b, short)
    assert got is not None and float((hands - got[0]) @ u) > 3.0
