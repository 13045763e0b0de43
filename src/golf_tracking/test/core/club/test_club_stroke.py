"""Putting strokes: the hands' rise (stroke cue), the putt's key postures on the true club of rendered
putts, the streaming detectors by stroke, and bad input."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from golf_tracking.core.club import ClubError
from golf_tracking.core.club.stroke import PuttConfig, PuttDetector, StrokeCue, StrokePhases, putt_keys
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

H = 120


@cache
def _club(mocap: str, view: str) -> tuple[np.ndarray, dict[str, int]]:
    """True (F, 2, 2) hands / club head px of a rendered 160x120, 30 fps swing and its key frames."""
    cfg = SynthConfig(view=view, width=160, height=H, seed=0, max_subframes=1)
    syn = Synthesizer(data_path("cmu_golf", mocap), cfg)
    return np.array([f.club_px for f in syn.frames()]), dict(syn.phase_frames)


def _stream(club: np.ndarray, stroke: str = "auto") -> tuple[StrokePhases, list]:
    sp = StrokePhases(30.0, H, stroke=stroke)
    events = []
    for i, (hands, head) in enumerate(club):
        events += sp.update(i, 1000 + i, hands, head)
    return sp, events + sp.finish_stream()


@pytest.mark.parametrize("view", ["face-on", "down-the-line"])
def test_putt_key_postures_on_the_true_club(view: str) -> None:
    club, truth = _club("64_13.bvh", view)
    keys = putt_keys(club[:, 0] + 0.5 * (club[:, 1] - club[:, 0]), 30.0, H)
    assert keys is not None
    got = dict(zip(("address", "top", "impact", "finish"), keys))
    assert abs(got["top"] - truth["top"]) <= 1, (got, truth)
    # measured on the true club: face-on impact +2, finish +3 frames (the truth follows the hands, the
    # putter's shaft lags them), down the line address +2 (the takeaway runs along the line of sight)
    for phase, tol in (("address", 2), ("impact", 2), ("finish", 3)):
        assert abs(got[phase] - truth[phase]) <= tol, (phase, got, truth)
    assert keys == tuple(sorted(keys))


def test_stroke_cue_tells_a_putt_from_a_swing() -> None:
    putt, _ = _club("64_13.bvh", "face-on")
    swing, _ = _club("64_08.bvh", "face-on")
    cues = []
    for club in (putt, swing):
        cue = StrokeCue()
        for hands, head in club:
            cue.update(hands, head)
        cues.append(cue.rise)
    assert cues[0] < 0.05 and cues[1] > 0.5  # measured 0.013 and 0.73 shaft lengths
    cue = StrokeCue()
    for k, (hands, head) in enumerate(putt):  # one mistaken frame high up does not make a swing
        cue.update(hands - [0.0, 100.0] if k == 30 else hands, head)
    assert cue.rise < 0.05
    assert np.isnan(StrokeCue().update(np.array([np.nan, 1.0]), np.array([1.0, 1.0])))


def test_streaming_publishes_the_rules_of_the_stroke() -> None:
    putt, truth = _club("64_13.bvh", "down-the-line")
    sp, events = _stream(putt)
    assert sp.stroke == "putt" and [e.phase for e in events] == ["address", "top", "impact", "finish"]
    assert abs(events[1].index - truth["top"]) <= 1
    assert all(e.detected_index >= e.index for e in events)
    assert sp.mu_for(truth["top"]) == pytest.approx(sp.putt_config.key_times[1], abs=0.05)
    swing, truth = _club("64_08.bvh", "face-on")
    sp, events = _stream(swing)
    assert sp.stroke == "swing" and [e.phase for e in events] == ["address", "top", "impact", "finish"]
    assert abs(events[2].index - truth["impact"]) <= 1
    _, forced = _stream(putt, stroke="swing")  # the swing rules find no full swing in a putt
    assert forced == []


def test_no_putt_in_a_still_short_or_lost_track() -> None:
    still = np.tile([[100.0, 200.0]], (60, 1)) + np.random.default_rng(0).normal(0, 0.3, (60, 2))
    assert putt_keys(still, 30.0, H) is None
    assert putt_keys(still[:5], 30.0, H) is None
    assert putt_keys(np.full((60, 2), np.nan), 30.0, H) is None
    det = PuttDetector(30.0, H)
    assert all(det.update(i, i, p) == [] for i, p in enumerate(still)) and det.finish_stream() == []
    assert det.mu_for(3) == 0.0


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ClubError, match="still_fraction"):
        PuttConfig(still_fraction=0.0)
    with pytest.raises(ClubError, match="confirm_s"):
        PuttConfig(confirm_s=float("nan"))
    with pytest.raises(ClubError, match="fps"):
        PuttDetector(0.0, H)
    with pytest.raises(ClubError, match="stroke"):
        StrokePhases(30.0, H, stroke="chip")
    with pytest.raises(ClubError, match="address_frames"):
        StrokeCue(address_frames=0)
