"""Club tracker: shaft hypotheses on drawn bars, the streaming contract (one final estimate per frame,
in order, after the look-ahead), and the accuracy targets on a rendered swing."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from golf_tracking.core.club.phases import PhaseDetector
from golf_tracking.core.club.tracker import (
    Candidates,
    ClubConfig,
    ClubTracker,
    _Frame,
    body_distance,
    detect_shaft_candidates,
    follow_shaft,
    shaft_evidence,
    track_frames,
)
from golf_tracking.core.segmentation.foreground import ForegroundModel
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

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
    with pytest.raises(ValueError, match="extend_fraction"):
        ClubConfig(extend_fraction=0.0)
    with pytest.raises(ValueError, match="extend_jump_px"):
        ClubConfig(extend_jump_px=-1.0)
    with pytest.raises(ValueError, match="max_pair_width_px"):
        ClubConfig(max_pair_width_px=0.0)
    with pytest.raises(ValueError, match="hang_min_deg"):
        ClubConfig(hang_min_deg=0.0)
    with pytest.raises(ValueError, match="hang_gap_px"):
        ClubConfig(hang_gap_px=-1.0)
    with pytest.raises(ValueError, match="uint8"):
        shaft_evidence(np.zeros((10, 10), np.float32), None)
    with pytest.raises(ValueError, match="does not match"):
        shaft_evidence(np.zeros((10, 10), np.uint8), np.zeros((11, 10), np.uint8))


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
    for fresh_gate, expect in ((cfg.fresh_gate_deg, True), (1e-3, False)):
        tracker = ClubTracker(ClubConfig(grip_extension=0.0, fresh_gate_deg=fresh_gate))
        est = []
        for i, deg in enumerate(angles):
            if deg is None:
                cands = decoy
            else:  # the decoy stays: following it is cheap, so a re-acquisition must pay off at once
                cands = Candidates(np.stack([shaft(deg), decoy.segments[0]]), np.array([360.0, 25.0]))
            est += tracker.push_candidates(i, i, cands, mask, dist)
        est += tracker.flush()
        ok = [
            abs((math.degrees(e.angle) - angles[e.index] + 180) % 360 - 180) < 3.0
            and float(np.linalg.norm(e.hands - hands)) < 3.0
            for e in est[17:21]
        ]
        assert all(ok) == expect, (fresh_gate, ok)  # the wide first step is what makes it follow


def test_follow_shaft_recovers_the_whole_bar_from_a_piece() -> None:
    frame, _, _, truth = _bar_scene(30.0)
    # the scene's bar is 3 px wide in a 240-px image (a 6-px shaft at 480): the profile's sides must
    # clear it (the default, 4 px at 480, suits the rendered 2-3 px shafts)
    cfg = ClubConfig(ridge_half_px=8.0)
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
    assert follow_shaft(frame, a, b, ClubConfig(ridge_half_px=8.0, extend_px=0.0)) is None


def test_follow_shaft_stops_where_the_bar_changes_colour() -> None:
    """At the takeaway face-on a finger (a thin skin-coloured bar) continues the shaft's line past the
    hands: the walk went on along it (7-15 px past the true hands). The hands end now goes back over
    an off-colour tail to where the shaft's own colour resumes."""
    frame, _, _, truth = _bar_scene(30.0)
    cfg = ClubConfig(ridge_half_px=8.0)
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
    got = follow_shaft(frame, a, b, ClubConfig(ridge_half_px=8.0, extend_colour_trim_px=4.0))
    assert got is not None and float((hands - got[0]) @ u) > 3.0


# Two views, two seeds (neither the most favourable render): the 640x480 swing of 64_08 through the
# tracker. Hands bounds are what the tracker achieves (3.2 / 4.1 px measured; see docs/BENCHMARKS.md);
# before the re-acquisition, foreground and along-shaft fit of the hands (2026-12-13, second session)
# it gave 9.8 / 8.8 px, and 6.5 / 4.2 before the hands on the silhouette's crown (2026-12-22).
CASES = {"face-on-seed0": ("face-on", 0, 4.5), "down-the-line-seed7": ("down-the-line", 7, 5.5)}


def _render(
    mocap: Path, view: str, seed: int
) -> tuple[Synthesizer, list[np.ndarray], list[np.ndarray], np.ndarray]:
    """A 640x480 30 fps render: the synthesizer, its BGR frames, the foreground masks the suite makes
    of them, and the true club ((N, 2, 2) px, [grip, head] per frame)."""
    syn = Synthesizer(mocap, SynthConfig(view=view, width=640, height=480, fps=30, seed=seed))
    frames, truth = [], []
    for fr in syn.frames():
        frames.append(fr.image)
        truth.append(fr.club_px)
    fg = ForegroundModel(background=syn.background)
    return syn, frames, [fg.apply(f) for f in frames], np.array(truth)


@pytest.fixture(scope="module", params=sorted(CASES))
def rendered_track(request: pytest.FixtureRequest) -> tuple[list, list[np.ndarray], float, dict[str, int]]:
    view, seed, bound = CASES[request.param]
    syn, frames, masks, truth = _render(MOCAP, view, seed)
    return track_frames(frames, masks, background=syn.background), list(truth), bound, dict(syn.phase_frames)


def test_rendered_swing_meets_targets(
    rendered_track: tuple[list, list[np.ndarray], float, dict[str, int]],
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


def _phases(est: list) -> dict[str, int]:
    """{phase: frame index} of a 30 fps, 480-line track's estimates through the streaming detector."""
    det = PhaseDetector(30.0, 480)
    events = []
    for e in est:
        events += det.update(e.index, e.stamp_ns, e.hands, e.angle)
    events += det.finish_stream()
    return {ev.phase: ev.index for ev in events}


def test_bridge_without_a_detection_ahead_follows_the_output_hands(
    rendered_track: tuple[list, list[np.ndarray], float, dict[str, int]],
) -> None:
    """Frames bridged with no detection in the look-ahead (64_08 face-on seed 0: 42-48, the shaft
    behind the head into the downswing) extrapolate the emitted hands, not the DP's own hands, which
    drifted 30-90 px above the fists (median 49 px there) and made that stretch the top (9 frames
    off). Measured: median 15 px over those frames face-on (1 px, one frame, down the line seed 7), top
    0 frames off in both renders."""
    est, truth, _, phases = rendered_track
    gap = [e for e in est if not e.detected and e.confidence < 0.5 and e.valid]
    if gap:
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
    syn, frames, masks, club = _render(MOCAP.parent / "variant_rig/64_05.bvh", "face-on", 0)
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
    tr = ClubTracker()
    fr = _Frame(0, 0, Candidates.empty(), mask, body_distance(mask))
    got = tr._crown(fr, np.array([305.0, 200.0]))
    assert abs(got[1] - (176.0 + 4.0)) <= 1.5 and abs(got[0] - 300.0) <= 2.0
    low = np.array([300.0, 320.0])
    assert np.array_equal(tr._crown(fr, low), low)
    off = ClubTracker(ClubConfig(crown_fraction=0.0))
    assert np.array_equal(off._crown(fr, np.array([305.0, 200.0])), np.array([305.0, 200.0]))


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
    for cost, expect in ((ClubConfig().inside_placed_cost, True), (0.0, False)):
        tracker = ClubTracker(ClubConfig(inside_placed_cost=cost))
        est = []
        for i, c in enumerate(frames):
            est += tracker.push_candidates(i, i, c, mask, dist)
        est += tracker.flush()
        err = [float(np.linalg.norm(e.hands - truth[e.index])) for e in est[17:23]]
        assert (max(err) <= 6.0) == expect, (cost, err)
        assert (min(err) > 100.0) == (not expect), (cost, err)


def test_face_on_downswing_is_not_held_by_a_collar_edge() -> None:
    """64_04 face-on, 30 fps, seed 3 (640x480): from the top the track placed the hands on short
    edges inside the body (the collar, the chest; hands 77-130 px up their lines) and held them at
    the collar through the downswing (frames 40-52 median 77 px, max 96 px off; the hands' low point
    at 53 against the true impact 48; no phase found). Measured now: 19 px median there, low point
    at 48, 3.4 px median over the swing."""
    syn, frames, masks, club = _render(MOCAP.parent / "variant_rig/64_04.bvh", "face-on", 3)
    truth = club[:, 0]
    est = track_frames(frames, masks, background=syn.background)
    err = np.array([np.linalg.norm(e.hands - g) for e, g in zip(est, truth, strict=True)])
    assert np.median(err[40:53]) <= 30.0, err[40:53]
    top, impact = syn.phase_frames["top"], syn.phase_frames["impact"]
    low = top + int(np.argmax([e.hands[1] for e in est[top : impact + 8]]))
    assert abs(low - impact) <= 1, (low, impact)
    assert np.median(err) <= 4.5


@pytest.mark.parametrize(
    ("swing", "seed", "frames", "off"),
    [
        # the DP's hands slide down the hanging shaft and its head past the club's: the bar is found
        # from the hypothesis' own end (hands 55-80 px down the shaft over 69-77 without it)
        ("64_05", 0, (69, 78), ClubConfig(hang_top_px=0.0)),
        # the shaft against the head and a pale sky is a faint bar: the hands go up the line to the
        # silhouette's top (without it, and the first rule on, 48-50 px down it over 65-69)
        ("64_07", 7, (65, 70), ClubConfig(hang_walk_px=0.0)),
    ],
)
def test_face_on_finish_hands_stay_at_the_top_of_the_hanging_shaft(
    swing: str, seed: int, frames: tuple[int, int], off: ClubConfig
) -> None:
    """Face-on, 30 fps (640x480): at the finish the hands rest by the head and the shaft hangs down
    behind the shoulders; the shaft's angle was right but the output hands slid 25-80 px down its line,
    which moved the finish (64_05 seed 0: 3 frames off; 64_07 seed 7: 8 frames). Measured now: 3-7 px
    over those frames, the finish 0 frames off in both (3 and 8 with the rule switched off)."""
    syn, images, masks, club = _render(MOCAP.parent / f"variant_rig/{swing}.bvh", "face-on", seed)
    truth = club[:, 0]
    lo, hi = frames
    for cfg, ok in ((ClubConfig(), True), (off, False)):
        est = track_frames(images, masks, cfg, background=syn.background)
        err = [float(np.linalg.norm(est[i].hands - truth[i])) for i in range(lo, hi)]
        assert (max(err) <= 10.0) == ok, (ok, np.round(err))
        assert (float(np.median(err)) >= 25.0) == (not ok), (ok, np.round(err))
        finish = _phases(est)["finish"]
        assert (abs(finish - syn.phase_frames["finish"]) <= 1) == ok, (ok, finish, syn.phase_frames)
