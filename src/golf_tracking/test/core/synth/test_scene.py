"""Synthetic outdoor background: seeded, camera-consistent, and not static."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.geometry.camera import PinholeCamera, standard_view
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.scene import Scene, SceneConfig

CAM = PinholeCamera.centered(160, 120, 150.0)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene(CAM, standard_view("face-on", target=(0.0, 0.0, 1.1)), SceneConfig(seed=3, noise=3.0))


def test_plate_is_seeded_and_textured(scene: Scene) -> None:
    again = Scene(CAM, scene.pose, SceneConfig(seed=3, noise=3.0))
    other = Scene(CAM, scene.pose, SceneConfig(seed=4, noise=3.0))
    assert np.array_equal(scene.plate, again.plate)
    assert not np.array_equal(scene.plate, other.plate)
    assert scene.plate.shape == (120, 160, 3) and scene.plate.dtype == np.uint8
    # grass below the horizon is green (BGR: G dominant) and textured; sky above is bluish
    grass = scene.plate[-20:].reshape(-1, 3).astype(float)
    sky = scene.plate[:10].reshape(-1, 3).astype(float)
    assert (grass[:, 1] > grass[:, 0]).mean() > 0.95 and (grass[:, 1] > grass[:, 2]).mean() > 0.95
    assert grass[:, 1].std() > 3.0
    assert sky[:, 0].mean() > sky[:, 2].mean()


def test_horizon_follows_the_camera() -> None:
    # camera 1 m high looking level: the horizon is the image row through the principal point, with
    # the tree line (0.017..0.053 rad high) just above it
    level = Scene(CAM, standard_view("face-on", height=1.0, target=(0.0, 0.0, 1.0)), SceneConfig(noise=0.0))
    green = level.plate[:, :, 1].astype(float) - level.plate[:, :, 0]
    rows_green = np.flatnonzero(np.median(green, axis=1) > 20)
    top = rows_green.min()
    assert CAM.cy - 0.06 * CAM.fy <= top <= CAM.cy - 0.015 * CAM.fy
    assert np.all(np.diff(rows_green) == 1)  # green from the tree line down to the bottom
    assert rows_green.max() == CAM.height - 1


def test_distractor_moves_and_noise_level(scene: Scene) -> None:
    a = scene.background(0.0)
    b = scene.background(1.0)
    moved = np.any(a != b, axis=2)
    assert 5 < moved.sum() < 0.05 * moved.size  # something small far away moves
    clean = Scene(CAM, scene.pose, SceneConfig(seed=3, noise=0.0, drift=0.0, distractors=False))
    assert np.array_equal(clean.background(2.0), clean.plate)
    assert np.array_equal(clean.finish(clean.plate, 2.0), clean.plate)
    # noise std in grey levels (mid-grey image so nothing saturates)
    quiet = Scene(CAM, scene.pose, SceneConfig(seed=3, noise=3.0, drift=0.0))
    grey = np.full((120, 160, 3), 128, np.uint8)
    noises = [quiet.finish(grey, 0.04 * k).astype(float) - 128 for k in range(8)]
    for n in noises:  # every channel of every frame
        np.testing.assert_allclose(n.reshape(-1, 3).std(axis=0), 3.0, rtol=0.1)
        assert np.abs(n.reshape(-1, 3).mean(axis=0)).max() < 0.3
    assert not np.array_equal(noises[0], noises[1])


def test_illumination_drifts_slowly(scene: Scene) -> None:
    g = np.array([scene.gain(t) for t in np.linspace(0, 14, 200)])
    assert g.max() - g.min() == pytest.approx(0.08, abs=0.01)
    assert np.abs(np.diff(g)).max() < 0.01  # slow: < 1 % per 70 ms


def test_bad_config() -> None:
    with pytest.raises(SynthError, match="noise level"):
        SceneConfig(noise=-1.0)
    with pytest.raises(SynthError, match="drift"):
        SceneConfig(drift=0.7)
