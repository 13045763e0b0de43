"""Club tracker: shaft hypotheses on drawn bars, the streaming contract (one final estimate per frame,
in order, after the look-ahead), and the accuracy targets on a rendered swing."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from golf_tracking.core.club import (
    Candidates,
    ClubConfig,
    ClubTracker,
    body_distance,
    detect_shaft_candidates,
    shaft_evidence,
    track_frames,
)
from golf_tracking.core.foreground import ForegroundModel
from golf_tracking.core.synth import SynthConfig, Synthesizer

MOCAP = Path(__file__).resolve().parents[1] / "golf_tracking/data/cmu_golf/64_08.bvh"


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


def test_blank_frames_give_nan_estimates_exactly_once_each() -> None:
    tracker = ClubTracker(ClubConfig(lookahead=2))
    blank = np.full((120, 160, 3), 90, np.uint8)
    out = []
    for i in range(5):
        got = tracker.push(i, 1000 + i, blank, None)
        assert len(got) == (0 if i < 2 else 1)  # latency = lookahead
        out += got
    assert tracker.pending == 2
    out += tracker.flush()
    assert [e.index for e in out] == list(range(5))
    assert all(not e.valid and e.confidence == 0.0 and np.isnan(e.hands).all() for e in out)
    assert tracker.flush() == []
    # unusable frames (None) and empty hypothesis lists keep the stream going too
    assert tracker.push_candidates(5, 1005, Candidates.empty()) == []
    assert len(tracker.push(6, 1006, None, None)) == 0
    assert [e.index for e in tracker.flush()] == [5, 6]


def test_config_and_input_validation() -> None:
    with pytest.raises(ValueError, match="lookahead"):
        ClubConfig(lookahead=-1)
    with pytest.raises(ValueError, match="max_pair_width_px"):
        ClubConfig(max_pair_width_px=0.0)
    with pytest.raises(ValueError, match="uint8"):
        shaft_evidence(np.zeros((10, 10), np.float32), None)
    with pytest.raises(ValueError, match="does not match"):
        shaft_evidence(np.zeros((10, 10), np.uint8), np.zeros((11, 10), np.uint8))


@pytest.fixture(scope="module")
def rendered_track() -> tuple[list, list[np.ndarray]]:
    syn = Synthesizer(MOCAP, SynthConfig(view="face-on", width=640, height=480, fps=30, seed=7))
    frames, truth = [], []
    for fr in syn.frames():
        frames.append(fr.image)
        truth.append(fr.club_px)
    fg = ForegroundModel(background=syn.background)
    masks = [fg.apply(f) for f in frames]
    return track_frames(frames, masks, background=syn.background), truth


def test_rendered_swing_meets_targets(rendered_track: tuple[list, list[np.ndarray]]) -> None:
    est, truth = rendered_track
    assert [e.index for e in est] == list(range(len(truth)))
    ang, hands = [], []
    for e, g in zip(est, truth, strict=True):
        if not e.valid:
            continue
        ga = math.atan2(g[1, 1] - g[0, 1], g[1, 0] - g[0, 0])
        ang.append(abs(math.degrees((e.angle - ga + math.pi) % (2 * math.pi) - math.pi)))
        hands.append(float(np.linalg.norm(e.hands - g[0])))
    assert len(ang) / len(truth) > 0.95
    assert np.median(ang) <= 3.0
    assert np.median(hands) <= 6.0
    conf = np.array([e.confidence for e in est])
    assert np.all((conf >= 0) & (conf <= 1))
