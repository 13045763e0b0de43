"""Club tracker: the streaming contract (one final estimate per frame, in order, after the look-ahead),
the DP's rules on drawn hypotheses, the output hands' rules, and the accuracy targets on rendered
swings."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from golf_tracking.core.club import (
    Candidates,
    ClubConfig,
    ClubEstimate,
    ClubTracker,
    GateConfig,
    PhaseDetector,
    RefineConfig,
    TrackFrame,
    body_distance,
    crown_hands,
    track_frames,
)
from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import ForegroundModel
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

MOCAP = data_path("cmu_golf", "64_08.bvh")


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


def test_reacquired_club_is_followed_through_a_fast_rotation() -> None:
    """After a stretch without the shaft (a weak decoy inside the body instead), the club reappears
    120 deg away and turns 25 deg per frame (a 30 fps downswing): the track re-acquires it and follows
    it at once, although a re-acquisition carries no angular velocity."""
    mask = np.zeros((480, 640), np.uint8)
    cv2.ellipse(mask, (320, 300), (40, 100), 0, 0, 360, 255, -1)
    dist = body_distance(mask)
    hands = np.array([358.0, 300.0])  # on the body's edge

    def shaft(deg: float) -> np.ndarray:
        a = math.radians(deg)
        return np.concatenate([hands, hands + 180.0 * np.array([math.cos(a), math.sin(a)])])

    decoy = Candidates(np.array([[330.0, 290.0, 345.0, 300.0]]), np.array([25.0]))
    angles = [60.0] * 8 + [None] * 8 + [-60.0 + 25.0 * k for k in range(5)] + [65.0] * 4
    cfg = ClubConfig(grip_extension=0.0)
    for fresh_gate, expect in ((cfg.gates.fresh_gate_deg, True), (1e-3, False)):
        tracker = ClubTracker(ClubConfig(grip_extension=0.0, gates=GateConfig(fresh_gate_deg=fresh_gate)))
        est = []
        for i, deg in enumerate(angles):
            if deg is None:
                cands = decoy
            else:  # the decoy stays: following it is cheap, so a re-acquisition must pay off at once
                cands = Candidates(np.stack([shaft(deg), decoy.segments[0]]), np.array([360.0, 25.0]))
            est += tracker.push_candidates(i, i, cands, mask, dist)
        est += tracker.flush()
        shown = {i: deg for i, deg in enumerate(angles) if deg is not None}  # frames with the shaft
        ok = [
            abs((math.degrees(e.angle) - shown[e.index] + 180) % 360 - 180) < 3.0
            and float(np.linalg.norm(e.hands - hands)) < 3.0
            for e in est[17:21]
        ]
        assert all(ok) == expect, (fresh_gate, ok)  # the wide first step is what makes it follow


# Two views, two seeds (neither the most favourable render): the 640x480 swing of 64_08 through the
# tracker. Hands bounds are what the tracker achieves (3.2 / 4.1 px measured; see docs/BENCHMARKS.md);
# before the re-acquisition, foreground and along-shaft fit of the hands it gave 9.8 / 8.8 px, and
# 6.5 / 4.2 before the hands on the silhouette's crown.
#: (estimates, true club per frame ((2, 2) px [grip, head]), hands bound px, true key frames)
Rendered = tuple[list[ClubEstimate], list[np.ndarray], float, dict[str, int]]

CASES = {"face-on-seed0": ("face-on", 0, 4.5), "down-the-line-seed7": ("down-the-line", 7, 5.5)}


def _render(
    mocap: Path, view: str, seed: int, fps: float = 30.0
) -> tuple[Synthesizer, list[np.ndarray], list[np.ndarray], np.ndarray]:
    """A 640x480 render (30 fps unless told): the synthesizer, its BGR frames, the foreground masks the
    suite makes of them, and the true club ((N, 2, 2) px, [grip, head] per frame)."""
    syn = Synthesizer(mocap, SynthConfig(view=view, width=640, height=480, fps=fps, seed=seed))
    frames, truth = [], []
    for fr in syn.frames():
        frames.append(fr.image)
        truth.append(fr.club_px)
    fg = ForegroundModel(background=syn.background)
    return syn, frames, [fg.apply(f) for f in frames], np.array(truth)


@pytest.fixture(scope="module", params=sorted(CASES))
def rendered_track(request: pytest.FixtureRequest) -> Rendered:
    view, seed, bound = CASES[request.param]
    syn, frames, masks, truth = _render(MOCAP, view, seed)
    return track_frames(frames, masks, background=syn.background), list(truth), bound, dict(syn.phase_frames)


def test_rendered_swing_meets_targets(
    rendered_track: Rendered,
) -> None:
    est, truth, bound, _ = rendered_track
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
    assert np.median(hands) <= bound
    conf = np.array([e.confidence for e in est])
    assert np.all((conf >= 0) & (conf <= 1))


def _phases(est: list[ClubEstimate], fps: float = 30.0) -> dict[str, int]:
    """{phase: frame index} of a 480-line track's estimates through the streaming detector."""
    det = PhaseDetector(fps, 480)
    events = []
    for e in est:
        events += det.update(e.index, e.stamp_ns, e.hands, e.angle)
    events += det.finish_stream()
    return {ev.phase: ev.index for ev in events}


def test_bridge_without_a_detection_ahead_follows_the_output_hands(
    rendered_track: Rendered,
) -> None:
    """Frames bridged with no detection in the look-ahead (64_08 face-on seed 0: 42-48, the shaft
    behind the head into the downswing) extrapolate the emitted hands, not the DP's own hands, which
    drifted 30-90 px above the fists (median 49 px there) and made that stretch the top (9 frames
    off). Measured: median 15 px over those frames face-on (1 px, one frame, down the line seed 7), top
    0 frames off in both renders."""
    est, truth, _, phases = rendered_track
    gap = [e for e in est if not e.detected and e.confidence < 0.5 and e.valid]
    assert gap  # the precondition: both renders have frames bridged with no detection ahead
    err = [float(np.linalg.norm(e.hands - truth[e.index][0])) for e in gap]
    assert np.median(err) <= 20.0, err
    got = _phases(est)
    assert abs(got["top"] - phases["top"]) <= 1, (got, phases)


def test_face_on_top_of_the_backswing() -> None:
    """64_05 face-on, 30 fps, seed 0 (640x480): at the top the shaft behind the head gives LSD only
    short pieces. The track used to be lost from the top to impact (hands 79 px off over the top's
    +-5 frames, 37 px over the swing; top 29 and impact 22 frames off); the hands placed from a
    prediction that overshoots past the head now stop on the silhouette's edge, and hands near the
    top of the silhouette go to its crown (measured 0.7 px over the top, top 1 and impact 0 frames
    off). At address the track started on the plate's horizon showing through the shirt (hands 36-51
    px off in frames 0-8, address 6 frames off); the start now ranks hypotheses by the bar they lie
    on (measured 1-3 px, median 2), and the takeaway's hands no longer run on along a finger (frames
    9-20: 5-37 px before, median 1 now; over the swing 7.1 -> 3.1 px; address 1 frame off)."""
    syn, frames, masks, club = _render(data_path("cmu_golf", "variant_rig", "64_05.bvh"), "face-on", 0)
    truth = club[:, 0]
    est = track_frames(frames, masks, background=syn.background)
    err = np.array([np.linalg.norm(e.hands - g) for e, g in zip(est, truth, strict=True)])
    top = syn.phase_frames["top"]
    assert np.median(err[top - 5 : top + 6]) <= 2.0 and np.max(err[top - 5 : top + 6]) <= 8.0
    assert np.max(err[:9]) <= 6.0 and np.median(err[9:21]) <= 4.0
    assert np.median(err) <= 4.5
    got = _phases(est)
    for ph in ("address", "top", "impact"):
        assert abs(got[ph] - syn.phase_frames[ph]) <= 1, (ph, got, syn.phase_frames)


def test_crown_moves_only_hands_high_in_the_silhouette() -> None:
    """A blob whose highest point is the fists: hands near them go 4 px below its crown; hands lower in
    the silhouette, or with the crown off, stay."""
    mask = np.zeros((480, 640), np.uint8)
    cv2.rectangle(mask, (250, 200), (350, 460), 255, -1)  # body
    cv2.circle(mask, (300, 190), 14, 255, -1)  # fists on top
    cfg = ClubConfig()
    fr = TrackFrame(0, 0, Candidates.empty(), mask, body_distance(mask))
    got = crown_hands(fr, np.array([305.0, 200.0]), cfg, 1.0)
    assert abs(got[1] - (176.0 + 4.0)) <= 1.5 and abs(got[0] - 300.0) <= 2.0
    low = np.array([300.0, 320.0])
    assert np.array_equal(crown_hands(fr, low, cfg, 1.0), low)
    off = ClubConfig(refine=RefineConfig(crown_fraction=0.0))
    assert np.array_equal(crown_hands(fr, np.array([305.0, 200.0]), off, 1.0), np.array([305.0, 200.0]))


def test_static_piece_inside_the_body_does_not_hold_the_downswing() -> None:
    """The top: a well-seen shaft whose hands are still. Then the downswing blur: no shaft, only a
    20-px edge inside the body on the top's shaft line, 100 px below the hands, in every frame. The
    DP places the hands from its (still) prediction on that edge's line, which costs less than a
    miss, so the track stands still. When the shaft reappears, fast and sticking out of the body, a
    re-acquisition has to beat that cheap path: without ``inside_placed_cost`` it never does (hands
    144-192 px off to the end), with it the shaft is taken within a frame (measured 48 px on the
    first frame, 4 px, i.e. the grip extension, after)."""
    mask = np.zeros((480, 640), np.uint8)
    cv2.ellipse(mask, (320, 300), (60, 150), 0, 0, 360, 255, -1)
    dist = body_distance(mask)
    top = np.array([300.0, 180.0])

    def seg(h: np.ndarray, deg: float, length: float) -> np.ndarray:
        a = math.radians(deg)
        return np.concatenate([h, h + length * np.array([math.cos(a), math.sin(a)])])

    u = np.array([math.cos(math.radians(80.0)), math.sin(math.radians(80.0))])
    piece = np.concatenate([top + 100.0 * u, top + 120.0 * u])
    truth: list[np.ndarray | None] = []
    frames = []
    for i in range(30):
        if i < 10:
            truth.append(top)
            frames.append(Candidates(seg(top, 80.0, 150.0)[None], np.array([250.0])))
        elif i < 16:
            truth.append(None)
            frames.append(Candidates(piece[None], np.array([20.0])))
        else:  # 25 px and -30 deg per frame
            k = i - 16
            h = np.array([262.0 + 25.0 * k, 300.0])
            truth.append(h)
            shaft = seg(h, 175.0 - 30.0 * k, 100.0)
            frames.append(Candidates(np.stack([shaft, piece]), np.array([240.0, 20.0])))
    for cost, expect in ((GateConfig().inside_placed_cost, True), (0.0, False)):
        tracker = ClubTracker(ClubConfig(gates=GateConfig(inside_placed_cost=cost)))
        est = []
        for i, c in enumerate(frames):
            est += tracker.push_candidates(i, i, c, mask, dist)
        est += tracker.flush()
        known = {i: h for i, h in enumerate(truth) if h is not None}  # frames with the shaft
        err = [float(np.linalg.norm(e.hands - known[e.index])) for e in est[17:23]]
        assert (max(err) <= 6.0) == expect, (cost, err)
        assert (min(err) > 100.0) == (not expect), (cost, err)


def test_face_on_downswing_is_not_held_by_a_collar_edge() -> None:
    """64_04 face-on, 30 fps, seed 3 (640x480): from the top the track placed the hands on short
    edges inside the body (the collar, the chest; hands 77-130 px up their lines) and held them at
    the collar through the downswing (frames 40-52 median 77 px, max 96 px off; the hands' low point
    at 53 against the true impact 48; no phase found). Measured now: 19 px median there, low point
    at 48, 3.4 px median over the swing."""
    syn, frames, masks, club = _render(data_path("cmu_golf", "variant_rig", "64_04.bvh"), "face-on", 3)
    truth = club[:, 0]
    est = track_frames(frames, masks, background=syn.background)
    err = np.array([np.linalg.norm(e.hands - g) for e, g in zip(est, truth, strict=True)])
    assert np.median(err[40:53]) <= 30.0, err[40:53]
    top, impact = syn.phase_frames["top"], syn.phase_frames["impact"]
    low = top + int(np.argmax([e.hands[1] for e in est[top : impact + 8]]))
    assert abs(low - impact) <= 1, (low, impact)
    assert np.median(err) <= 4.5


@pytest.mark.parametrize(
    ("swing", "view", "fps", "seed", "frames", "off", "finish_moves"),
    [
        # the DP's hands slide down the hanging shaft and its head past the club's: the bar is found
        # from the hypothesis' own end (hands 55-80 px down the shaft over 69-77 without it)
        ("64_05", "face-on", 30.0, 0, (69, 78), RefineConfig(hang_top_px=0.0), True),
        # the shaft against the head and a pale sky is a faint bar: the hands go up the line to the
        # silhouette's top (without it, and the first rule on, 48-50 px down it over 65-69)
        ("64_07", "face-on", 30.0, 7, (65, 70), RefineConfig(hang_walk_px=0.0), True),
        # the shaft's stretch over the sky is a gap in the mask: the walk goes across it (without the
        # walk 26-46 px down the line over 60-66; the finish is within 1 frame either way)
        ("64_04", "face-on", 30.0, 7, (60, 67), RefineConfig(hang_walk_px=0.0), False),
        # down the line at 60 fps a gap between the head and the fists: the hands go up to the fists
        # (without the walk 30-43 px down the line over 122-128)
        ("64_04", "down-the-line", 60.0, 0, (122, 129), RefineConfig(hang_walk_px=0.0), False),
    ],
)
def test_finish_hands_stay_at_the_top_of_the_hanging_shaft(
    swing: str,
    view: str,
    fps: float,
    seed: int,
    frames: tuple[int, int],
    off: RefineConfig,
    finish_moves: bool,
) -> None:
    """640x480: at the finish the hands rest by the head and the shaft hangs down behind the
    shoulders; the shaft's angle was right but the output hands slid 25-80 px down its line, which
    moved the finish (face-on 64_05 seed 0: 3 frames off; 64_07 seed 7: 8 frames). Measured now: at
    most 7 px over those frames, the finish 0 frames off face-on (3 and 8 with the rule switched off,
    ``finish_moves``)."""
    mocap = data_path("cmu_golf", "variant_rig", f"{swing}.bvh")
    syn, images, masks, club = _render(mocap, view, seed, fps)
    truth = club[:, 0]
    lo, hi = frames
    for cfg, ok in ((ClubConfig(), True), (ClubConfig(refine=off), False)):
        est = track_frames(images, masks, cfg, background=syn.background)
        err = [float(np.linalg.norm(est[i].hands - truth[i])) for i in range(lo, hi)]
        assert (max(err) <= 10.0) == ok, (ok, np.round(err))
        assert (float(np.median(err)) >= 25.0) == (not ok), (ok, np.round(err))
        if finish_moves:
            finish = _phases(est, fps)["finish"]
            assert (abs(finish - syn.phase_frames["finish"]) <= 1) == ok, (ok, finish, syn.phase_frames)


def test_face_on_downswing_is_not_resumed_on_a_faint_edge() -> None:
    """64_04 face-on, 30 fps, seed 0 (640x480): after misses at the top the gates are wide and the
    angle extrapolated over the gap still spins with the backswing; a faint short edge inside the body
    that lies on that angle resumed the track (hands 61-66 px off in frames 37-38, the hands' low
    point and with it impact 4 frames late). After ``resume_after`` misses a hypothesis weaker than
    ``resume_min_score_px`` does not resume it: measured 10-13 px there, impact 0 frames off."""
    syn, frames, masks, club = _render(data_path("cmu_golf", "variant_rig", "64_04.bvh"), "face-on", 0)
    truth = club[:, 0]
    off = ClubConfig(gates=GateConfig(resume_min_score_px=0.0))
    for cfg, ok in ((ClubConfig(), True), (off, False)):
        est = track_frames(frames, masks, cfg, background=syn.background)
        err = [float(np.linalg.norm(est[i].hands - truth[i])) for i in range(37, 39)]
        assert (max(err) <= 20.0) == ok, (ok, np.round(err))
        impact = _phases(est)["impact"]
        assert (abs(impact - syn.phase_frames["impact"]) <= 1) == ok, (ok, impact, syn.phase_frames)
