"""Piecewise time warp and slerp resampling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.keyposes import KeyPostures
from golf_tracking.core.mocap.swings import load_swing
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.timewarp import (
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
