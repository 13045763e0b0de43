"""Swing phases from the hands' image trajectory (rendered swing, true club hands), streaming order,
re-arming, the mu interpolation, and bad input."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from golf_tracking.core.club import PHASES, ClubError, PhaseConfig, PhaseDetector, mu_from_keys
from golf_tracking.core.club.phases import robust_peak, robust_vertex, still_fraction
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SWING_SPEEDS, SynthConfig, Synthesizer

DATA = data_path("cmu_golf")
SWINGS = [("64_08.bvh", "face-on"), ("variant_rig/64_05.bvh", "down-the-line")]

#: true 'hands' px per frame of a rendered 30 fps swing, stamps, true key frames, image height
Swing = tuple[np.ndarray, np.ndarray, dict[str, int], int]


@cache
def _rendered(mocap: str, view: str) -> Swing:
    syn = Synthesizer(DATA / mocap, SynthConfig(view=view, width=320, height=240, fps=30, seed=0))
    hands = np.array([fr.club_px[0] for fr in syn.frames()])
    return hands, syn.stamps_ns, dict(syn.phase_frames), 240


@pytest.fixture(scope="module", params=SWINGS, ids=[view for _, view in SWINGS])
def swing(request: pytest.FixtureRequest) -> Swing:
    """A rendered swing of each view (see ``Swing``)."""
    return _rendered(*request.param)


def _run(
    hands: np.ndarray, stamps: np.ndarray, height: int, config: PhaseConfig | None = None
) -> tuple[PhaseDetector, list]:
    det = PhaseDetector(30.0, height, config)
    events = []
    for i, (h, s) in enumerate(zip(hands, stamps, strict=True)):
        got = det.update(i, int(s), h)
        for ev in got:
            assert ev.detected_index == i  # decided while streaming, stamped with the deciding frame
        events += got
    return det, events + det.finish_stream()


def test_key_postures_within_one_frame(swing: Swing) -> None:
    hands, stamps, truth, height = swing
    _, events = _run(hands, stamps, height)
    got = {ev.phase: ev.index for ev in events}
    assert [ev.phase for ev in events] == list(PHASES)  # each once, in order
    for ph in PHASES:
        assert abs(got[ph] - truth[ph]) <= 1, (ph, got[ph], truth[ph])
        assert events[PHASES.index(ph)].stamp_ns == int(stamps[got[ph]])
    assert all(ev.detected_index >= ev.index for ev in events)


def test_top_under_tracking_noise(swing: Swing) -> None:
    """Hands with 1.5 px of tracking noise (10 seeds): the top, the middle of the hands' plateau, stays
    within 2 frames and within 1.2 on average (measured 1.1 face-on, 0.7 down the line; the highest
    frame alone, top_plateau=0, gives 1.4 with a 3-frame miss face-on)."""
    hands, stamps, truth, height = swing
    errs = []
    for seed in range(10):
        noisy = hands + np.random.default_rng(seed).normal(0.0, 1.5, hands.shape)
        _, events = _run(noisy, stamps, height)
        errs.append(abs({ev.phase: ev.index for ev in events}["top"] - truth["top"]))
    assert max(errs) <= 2 and np.mean(errs) <= 1.2, errs


def test_mu_is_monotone_and_hits_the_key_times(
    swing: Swing,
) -> None:
    hands, stamps, _, height = swing
    det = PhaseDetector(30.0, height)
    live = []
    for i, (h, s) in enumerate(zip(hands, stamps, strict=True)):
        det.update(i, int(s), h)
        live.append(det.mu_for(i))  # what the node publishes for frame i
    det.finish_stream()
    live_a = np.array(live)
    assert np.all((live_a >= 0) & (live_a <= 1))
    assert np.all(np.diff(live_a[: det.keys.get("impact", det.history[2]).index]) >= -0.05)
    final = np.array([det.mu_for(i) for i in range(len(hands))])  # after the swing: the full spline
    assert np.all(np.diff(final) >= -1e-9)
    kt = det.config.key_times
    for ev in det.history:
        assert final[ev.index] == pytest.approx(kt[PHASES.index(ev.phase)], abs=1e-9)


def test_no_swing_no_events_and_rearm() -> None:
    rng = np.random.default_rng(0)
    still = np.array([160.0, 120.0]) + rng.normal(0, 0.3, (60, 2))
    det = PhaseDetector(30.0, 240)
    ev = [e for i, h in enumerate(still) for e in det.update(i, i, h)] + det.finish_stream()
    assert ev == []
    assert det.mu_for(10) == det.config.key_times[0]
    assert np.isnan(det.mu_for(1000))


def test_mu_from_keys() -> None:
    kf = np.array([10.0, 40.0, 55.0, 75.0])
    km = np.array([0.0, 0.45, 0.7, 1.0])
    f = np.arange(0.0, 90.0)
    mu = mu_from_keys(f, kf, km)
    assert np.all(np.diff(mu) >= 0)
    assert np.allclose(mu_from_keys(kf, kf, km), km)
    assert mu[0] == 0.0 and mu[-1] == 1.0
    assert np.allclose(mu_from_keys(f, kf[:2], km[:2])[10:41], np.linspace(0, 0.45, 31))
    with pytest.raises(ValueError, match="increasing"):
        mu_from_keys(f, np.array([1.0, 1.0, 2.0]), np.array([0.0, 0.5, 1.0]))


def test_bad_configuration() -> None:
    with pytest.raises(ClubError, match="key_times"):
        PhaseConfig(key_times=(0.0, 0.8, 0.7, 1.0))
    with pytest.raises(ValueError, match="fps"):
        PhaseDetector(0.0, 240)
    with pytest.raises(ValueError, match="image_height"):
        PhaseDetector(30.0, 0)
    with pytest.raises(ValueError, match="top_plateau"):
        PhaseConfig(top_plateau=-0.1)
    with pytest.raises(ValueError, match="top_fit_s"):
        PhaseConfig(top_fit_s=-0.1)
    with pytest.raises(ValueError, match="lateral_ratio"):
        PhaseConfig(lateral_ratio=(0.5, 0.3))
    with pytest.raises(ValueError, match="still_fraction"):
        PhaseConfig(still_fraction_lateral=0.0)
    with pytest.raises(ValueError, match="finish_tolerance"):
        PhaseConfig(finish_tolerance=1.0)


@pytest.mark.parametrize("mocap", ["64_08.bvh", "variant_rig/64_04.bvh"])
def test_impact_on_the_shaft_angle_at_60fps(mocap: str) -> None:
    """With the shaft angle, impact is the shaft's return to its address angle: within 1 frame of the
    truth at 60 fps face-on, where the hands' low point alone is 2 frames off on these two swings."""
    syn = Synthesizer(DATA / mocap, SynthConfig(view="face-on", width=320, height=240, fps=60, seed=0))
    club = np.array([syn.camera.project(syn.geometry(float(t)).club_cam) for t in syn.times])  # (N, 2, 2)
    angle = np.unwrap(np.arctan2(club[:, 1, 1] - club[:, 0, 1], club[:, 1, 0] - club[:, 0, 0]))
    got = {}
    for with_angle in (False, True):
        det = PhaseDetector(60.0, 240)
        events = []
        for i, s in enumerate(syn.stamps_ns):
            a = float(angle[i]) if with_angle else float("nan")
            events += det.update(i, int(s), club[i, 0], a)
        events += det.finish_stream()
        got[with_angle] = {ev.phase: ev.index for ev in events}
    truth = syn.phase_frames
    assert abs(got[False]["impact"] - truth["impact"]) >= 2
    assert abs(got[True]["impact"] - truth["impact"]) <= 1
    for ph in ("address", "top", "finish"):  # the angle only moves impact
        assert got[True][ph] == got[False][ph]


def test_finish_under_tracking_noise(swing: Swing) -> None:
    """Hands with 1 px of noise (10 seeds; 2 px at 640x480): the finish, the first frame within 4 % of
    the peak speed of the slowest, is within 1 frame in 10 / 10 (64_08 face-on) and 8 / 10 (64_05 down
    the line) runs; the slowest frame itself (finish_tolerance=0) picks any frame of the resting tail:
    9 / 10 and 3 / 10."""
    hands, stamps, truth, height = swing
    hit = {}
    for tol in (0.0, PhaseConfig().finish_tolerance):
        ok = []
        for seed in range(10):
            noisy = hands + np.random.default_rng(seed).normal(0.0, 1.0, hands.shape)
            _, events = _run(noisy, stamps, height, PhaseConfig(finish_tolerance=tol))
            got = {ev.phase: ev.index for ev in events}
            ok.append(abs(got["finish"] - truth["finish"]) <= 1)
        hit[tol] = float(np.mean(ok))
    assert hit[PhaseConfig().finish_tolerance] >= 0.8, hit
    assert hit[PhaseConfig().finish_tolerance] >= hit[0.0], hit


@pytest.mark.parametrize("mocap", ["64_08.bvh", "variant_rig/64_04.bvh"])
def test_address_ignores_a_start_transient_at_60fps(mocap: str) -> None:
    """The tracker's first frames before it locks on (hands 40 px off, at 320x240) are the fastest
    'hands' of the stream: the still threshold is relative to the peak speed within 0.2 s of the hands'
    impact, so address stays within 2 frames at 60 fps down the line (a global peak put it 12 and 8
    frames late)."""
    syn = Synthesizer(DATA / mocap, SynthConfig(view="down-the-line", width=320, height=240, fps=60, seed=0))
    hands = np.array([syn.camera.project(syn.geometry(float(t)).club_cam)[0] for t in syn.times])
    got = {}
    for transient in (False, True):
        h = hands.copy()
        if transient:
            h[:2] += np.array([-20.0, 35.0])
        det = PhaseDetector(60.0, 240)
        events = [e for i, s in enumerate(syn.stamps_ns) for e in det.update(i, int(s), h[i])]
        got[transient] = {ev.phase: ev.index for ev in events + det.finish_stream()}
    assert abs(got[True]["address"] - syn.phase_frames["address"]) <= 2
    assert got[True] == got[False]


def _top_errors_under_runs(swing: Swing, top_fit_s: float) -> list[int]:
    """Top errors (frames) with 5 frames displaced by 8-24 px, starting 2 frames before to 2 after the
    true top: 9 runs."""
    hands, stamps, truth, height = swing
    top = truth["top"]
    errs = []
    for shift in ([-20.0, 12.0], [15.0, 10.0], [0.0, -8.0]):
        for start in (-2, 0, 2):
            run = hands.copy()
            run[top + start : top + start + 5] += np.array(shift) * height / 240.0
            _, events = _run(run, stamps, height, PhaseConfig(top_fit_s=top_fit_s))
            errs.append(abs({ev.phase: ev.index for ev in events}["top"] - top))
    return errs


def test_top_survives_a_run_of_tracking_errors(swing: Swing) -> None:
    """The club tracker's errors at the top come in runs (a shaft piece or an arm edge taken for the
    shaft for a few frames). The robust quadratic's vertex (top_fit_s) against the plateau's middle
    alone: measured mean error 3.4 -> 1.7 frames face-on (where the runs fall on the fast rise) and
    2.0 -> 0.3 down the line."""
    fitted, plateau = _top_errors_under_runs(swing, 0.35), _top_errors_under_runs(swing, 0.0)
    assert np.mean(fitted) <= 0.6 * np.mean(plateau), (fitted, plateau)


def test_top_survives_a_run_of_tracking_errors_down_the_line() -> None:
    """Down the line the runs fall on the top's plateau: with the robust vertex all 9 are within 1
    frame."""
    errs = _top_errors_under_runs(_rendered(*SWINGS[1]), PhaseConfig().top_fit_s)
    assert max(errs) <= 1, errs


@pytest.mark.parametrize(("mocap", "view"), SWINGS)
def test_address_threshold_follows_the_view(mocap: str, view: str) -> None:
    """The still threshold is a larger fraction of the peak speed face-on, where the image sees the
    takeaway sideways (the hands' backswing is wide: lateral fraction), than down the line, where
    the takeaway runs along the line of sight."""
    hands, _, truth, _ = _rendered(mocap, view)
    cfg = PhaseConfig()
    backswing = hands[: truth["top"] + 1]  # as the detector sees it: from the rest before address
    face_on = view == "face-on"
    assert (float(np.ptp(backswing[:, 0]) / np.ptp(backswing[:, 1])) > 0.5) == face_on  # the precondition
    assert still_fraction(backswing, cfg) == (cfg.still_fraction_lateral if face_on else cfg.still_fraction)


def test_face_on_address_under_noise() -> None:
    """With 1 px of white noise on the hands (10 seeds) face-on 64_08's address is within 1 frame in 10
    of 10 runs with the face-on (lateral) still fraction (measured; 8 of 10 with the down-the-line
    fraction)."""
    hands, stamps, truth, height = _rendered(*SWINGS[0])
    cfg = PhaseConfig()
    assert still_fraction(hands[: truth["top"] + 1], cfg) == cfg.still_fraction_lateral  # the precondition
    hits: dict[float, int] = {}
    for frac in (cfg.still_fraction_lateral, cfg.still_fraction):
        hits[frac] = 0
        for seed in range(10):
            noisy = hands + np.random.default_rng(seed).normal(0.0, 1.0, hands.shape)
            _, events = _run(noisy, stamps, height, PhaseConfig(still_fraction_lateral=frac))
            hits[frac] += abs({ev.phase: ev.index for ev in events}["address"] - truth["address"]) <= 1
    assert hits[cfg.still_fraction_lateral] == 10 and hits[cfg.still_fraction] <= 9, hits


def test_robust_peak_finds_the_top_of_a_slow_rise_and_fast_fall() -> None:
    """A reversal rising with curvature 0.4 px / frame^2 and falling with 3.6 (tempo 3) under 0.5 px
    of noise: the free two-sided fit finds the peak's frame, one parabola's vertex lands early."""
    x = np.arange(40, dtype=np.float64)
    x0 = 24.3
    y = np.where(x < x0, -0.4 * (x - x0) ** 2, -3.6 * (x - x0) ** 2)
    y += np.random.default_rng(3).normal(0.0, 0.5, x.size)
    for lo, hi in ((14, 34), (16, 32), (12, 36)):
        assert robust_peak(y, lo, hi, 24, tie=0.0) == 24
        assert robust_vertex(y, lo, hi, 24) <= 22
    assert robust_peak(y, 14, 18, 15) == 15  # too few frames: the fallback


@pytest.mark.parametrize("mocap, view", SWINGS, ids=[v for _, v in SWINGS])
def test_top_at_tour_tempo(mocap: str, view: str) -> None:
    """Re-timed to tempo 3 and a 0.28 s downswing, the top is within 1 frame; the one-parabola vertex
    of the same hands comes 2 frames early."""
    syn = Synthesizer(DATA / mocap, SynthConfig(view=view, width=320, height=240, fps=30, seed=0,
                                                **SWING_SPEEDS["real"]))
    hands = np.array([fr.club_px[0] for fr in syn.frames()])
    truth = dict(syn.phase_frames)["top"]
    _, events = _run(hands, syn.stamps_ns, 240)
    assert abs({ev.phase: ev.index for ev in events}["top"] - truth) <= 1
    _, events = _run(hands, syn.stamps_ns, 240, PhaseConfig(top_two_sided=False))
    assert truth - {ev.phase: ev.index for ev in events}["top"] >= 2


def test_first_frames_off_while_the_tracker_locks_on() -> None:
    """The club tracker's first two frames high above the hands (its start on a shaft-like edge): the
    swing's starting height is their median with the next frames, so the rise to the top still counts
    and every key posture is found within a frame."""
    hands, stamps, truth, height = _rendered("64_08.bvh", "face-on")
    off = hands.copy()
    off[:2, 1] -= np.array([0.14, 0.10]) * height
    _, events = _run(off, stamps, height)
    got = {ev.phase: ev.index for ev in events}
    assert set(got) == set(PHASES)
    for ph in PHASES:
        assert abs(got[ph] - truth[ph]) <= 1, (ph, got[ph], truth[ph])
