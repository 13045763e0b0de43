"""Piecewise time warp, slerp resampling and the smooth re-timing warp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.keyposes import KeyPostures
from golf_tracking.core.mocap.swings import load_swing
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.timewarp import (
    SwingTiming,
    TimeWarp,
    frames_at,
    mean_key_times,
    mu_of_frames,
    normalised_clip,
    resample_positions,
    resample_rotations,
)
from golf_tracking.core.paths import data_path

KEYS = KeyPostures(10, 50, 70, 110)
KT = np.array([0.0, 0.4, 0.6, 1.0])


def test_warp_puts_keys_at_key_times() -> None:
    np.testing.assert_allclose(frames_at(KEYS, KT, KT), [10, 50, 70, 110])
    np.testing.assert_allclose(frames_at(KEYS, KT, np.array([0.2, 0.5, 0.8])), [30, 60, 90])
    np.testing.assert_allclose(mu_of_frames(KEYS, KT, frames_at(KEYS, KT, np.linspace(0, 1, 9))),
                               np.linspace(0, 1, 9), atol=1e-12)
    with pytest.raises(ModelError, match="key_times"):
        frames_at(KEYS, np.array([0.0, 0.7, 0.6, 1.0]), KT)


def test_mean_key_times() -> None:
    kt = mean_key_times([KeyPostures(0, 40, 60, 100), KeyPostures(0, 60, 80, 100)])
    np.testing.assert_allclose(kt, [0.0, 0.5, 0.7, 1.0])


def test_slerp_midpoint_and_knots() -> None:
    ang = np.array([0.0, 90.0, 180.0 - 1e-9])
    r = Rotation.from_euler("z", ang[:, None], degrees=True).as_matrix()
    out = resample_rotations(r, np.array([0.0, 0.5, 1.0, 1.5]))
    expect = Rotation.from_euler("z", [[0.0], [45.0], [90.0], [135.0]], degrees=True).as_matrix()
    np.testing.assert_allclose(out, expect, atol=1e-9)
    p = np.arange(12, dtype=float).reshape(4, 3)
    got = resample_positions(p, np.array([0.0, 2.5, 3.0]))
    np.testing.assert_allclose(got, [p[0], 0.5 * (p[2] + p[3]), p[3]])


def test_normalised_clip_hits_key_frames() -> None:
    s = load_swing(data_path("cmu_golf", "variant_rig", "64_07.bvh"))
    kt = np.array([0.0, 0.45, 0.7, 1.0])
    c = normalised_clip(s.clip, s.keys, kt, 201)
    assert c.num_frames == 201
    for k, frame in zip((0, 90, 140, 200), s.keys.as_array()):  # mu = k / 200
        np.testing.assert_allclose(c.joint_rotations[k], s.clip.joint_rotations[frame], atol=1e-9)
        np.testing.assert_allclose(c.root_positions[k], s.clip.root_positions[frame], atol=1e-12)
    with pytest.raises(ModelError, match="n must be"):
        normalised_clip(s.clip, s.keys, kt, 1)


SOURCE_KEYS_S = np.array([1.0, 1.85, 2.30, 2.78])  # a practice-speed swing: tempo 1.9, downswing 0.45 s


def tour_warp(before: float = 0.3, after: float = 0.3) -> tuple[TimeWarp, SwingTiming]:
    src = SwingTiming(*np.diff(SOURCE_KEYS_S))
    timing = src.retimed(tempo=3.0, downswing=0.28)
    return TimeWarp.between_keys(SOURCE_KEYS_S, timing, before, after), timing


def test_retimed_timing_hits_the_requested_tempo_and_downswing() -> None:
    src = SwingTiming(*np.diff(SOURCE_KEYS_S))
    t = src.retimed(tempo=3.0, downswing=0.28)
    assert t.tempo == pytest.approx(3.0) and t.downswing == pytest.approx(0.28)
    assert t.backswing == pytest.approx(0.84)
    # the follow-through keeps its length relative to the backswing
    assert t.follow / t.backswing == pytest.approx(src.follow / src.backswing)
    assert src.retimed(follow=0.5).follow == 0.5 and src.retimed() == src
    kp = SwingTiming.of_keys(KeyPostures(120, 222, 276, 334), 120.0)
    np.testing.assert_allclose([kp.backswing, kp.downswing, kp.follow], [0.85, 0.45, 58 / 120])
    with pytest.raises(ModelError, match="tempo"):
        src.retimed(tempo=-1.0)
    with pytest.raises(ModelError, match="downswing"):
        SwingTiming(0.8, 0.0, 0.5)


def test_retiming_warp_reaches_each_key_posture_at_its_new_time() -> None:
    warp, timing = tour_warp()
    new_keys = 0.3 + np.concatenate([[0.0], np.cumsum([timing.backswing, timing.downswing, timing.follow])])
    np.testing.assert_allclose(warp(new_keys), SOURCE_KEYS_S, atol=1e-12)
    np.testing.assert_allclose(warp(np.array([0.0, new_keys[3] + 0.3])), [0.7, 3.08], atol=1e-12)
    # the margins keep the source's speed; the downswing is played faster on average
    np.testing.assert_allclose(warp.rate(np.array([0.0, new_keys[3] + 0.3])), [1.0, 1.0], atol=1e-12)
    mean_rate = np.mean(warp.rate(np.linspace(new_keys[1], new_keys[2], 101)))
    assert mean_rate == pytest.approx(0.45 / 0.28, rel=0.01)
    # without margins the first and last knots are the key postures
    bare, _ = tour_warp(0.0, 0.0)
    assert bare.new_knots.shape == (4,) and bare(0.0) == pytest.approx(1.0)


def test_retiming_warp_is_monotonic_and_smooth() -> None:
    warp, _ = tour_warp()
    t_end = float(warp.new_knots[-1])
    for dt in (1e-2, 1e-3, 1e-4):
        t = np.arange(-0.1, t_end + 0.1, dt)
        w = warp(t)
        assert np.all(np.diff(w) > 0.0), dt
        # C1: second differences shrink like dt^2 (a kink would leave them ~ slope jump * dt). Bound:
        # a Hermite cubic on a segment of length h with end slopes <= 3 x its secant s has |w''| <= 18 s / h
        seg = np.diff(warp.new_knots)
        bound = float(np.max(18.0 * np.diff(warp.source_knots) / seg / seg))
        assert np.max(np.abs(np.diff(w, 2))) <= bound * dt * dt * (1 + 1e-6), dt
    assert np.all(warp.rate(np.linspace(0.0, t_end, 2001)) > 0.0)


def test_time_warp_rejects_bad_knots() -> None:
    with pytest.raises(ModelError, match="strictly increasing"):
        TimeWarp(np.array([0.0, 1.0, 1.0]), np.array([0.0, 1.0, 2.0]))
    with pytest.raises(ModelError, match="K>=2"):
        TimeWarp(np.array([0.0]), np.array([0.0]))
    with pytest.raises(ModelError, match="before_s"):
        TimeWarp.between_keys(SOURCE_KEYS_S, SwingTiming(0.8, 0.3, 0.5), -0.1, 0.0)
