"""Key postures from the grip's path: thresholds relative to the swing, so the same swing sampled at
twice the frame rate gives the same postures at twice the frame index."""

from __future__ import annotations

import numpy as np

from golf_tracking.core.landmarks.cues import phases_from_hands


def _swing(step: float = 1.0, noise: float = 0.5) -> np.ndarray:
    """A grip path (N, 2) px sampled every ``step`` of a 30 fps frame: at rest until 10, takeaway to
    the top (y 100) at 30, a pause, down to impact (y 300) at 40, up to the finish (y 120) at 50, then
    at rest."""
    t = np.arange(0.0, 80.0, step)
    y = np.interp(t, [0, 10, 30, 32, 40, 50, 80], [300, 300, 100, 100, 300, 120, 120])
    x = np.interp(t, [0, 10, 30, 40, 50, 80], [200, 200, 120, 200, 280, 280])
    rng = np.random.default_rng(5)
    return np.c_[x, y] + rng.normal(0.0, noise, (t.size, 2))


def test_the_four_postures_of_a_clean_swing() -> None:
    ph = phases_from_hands(_swing())
    assert abs(ph["address"] - 10) <= 1
    assert 30 <= ph["top"] <= 32
    assert abs(ph["impact"] - 40) <= 1
    assert abs(ph["finish"] - 50) <= 2


def test_the_frame_rate_does_not_set_the_thresholds() -> None:
    fast = phases_from_hands(_swing(step=0.5))
    slow = phases_from_hands(_swing())
    for k in ("address", "top", "impact", "finish"):
        assert abs(fast[k] / 2.0 - slow[k]) <= 2, k


def test_a_clip_that_ends_in_the_follow_through_has_no_finish() -> None:
    ph = phases_from_hands(_swing()[:48])
    assert "finish" not in ph and abs(ph["impact"] - 40) <= 1
