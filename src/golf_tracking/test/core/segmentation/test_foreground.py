"""ForegroundModel on rendered swings (the suite's synthesizer) and on controlled scenes: the IoU target,
noise-adaptive threshold, illumination drift, blob removal, learned backgrounds, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.errors import SegmentationError
from golf_tracking.core.segmentation.foreground import ForegroundConfig, ForegroundModel, mask_iou
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

MOCAP = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def rendered() -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Every 3rd frame of a face-on 320x240 swing at the default noise: plate, images, true masks."""
    syn = Synthesizer(MOCAP, SynthConfig(view="face-on", width=320, height=240, seed=4))
    images, masks = [], []
    for fr in syn.frames():
        if fr.index % 3 == 0:
            images.append(fr.image)
            masks.append(fr.mask)
    return syn.background, images, masks


def test_rendered_swing_meets_iou_target(
    rendered: tuple[np.ndarray, list[np.ndarray], list[np.ndarray]],
) -> None:
    plate, images, truth = rendered
    model = ForegroundModel(background=plate)
    ious = [mask_iou(model.apply(im), gt) for im, gt in zip(images, truth, strict=True)]
    assert np.median(ious) >= 0.90
    assert min(ious) >= 0.6


def _scene(rng: np.random.Generator, h: int = 120, w: int = 160) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    plate = rng.integers(60, 200, (h, w, 3)).astype(np.uint8)
    frame = plate.copy()
    truth = np.zeros((h, w), bool)
    truth[30:90, 60:100] = True
    frame[truth] = (20, 220, 40)
    return plate, frame, truth


def test_noise_sigma_is_estimated_and_threshold_adapts() -> None:
    rng = np.random.default_rng(1)
    plate, frame, truth = _scene(rng)
    for sigma in (2.0, 6.0):
        noisy = np.clip(frame + rng.normal(0, sigma, frame.shape), 0, 255).astype(np.uint8)
        model = ForegroundModel(background=plate)
        mask = model.apply(noisy)
        assert model.last_sigma == pytest.approx(sigma, rel=0.25)
        assert mask_iou(mask, truth) > 0.97


def test_illumination_drift_is_compensated() -> None:
    rng = np.random.default_rng(2)
    plate, frame, truth = _scene(rng)
    bright = np.clip(frame.astype(np.float64) * 1.15, 0, 255).astype(np.uint8)
    model = ForegroundModel(background=plate)
    assert mask_iou(model.apply(bright), truth) > 0.97
    assert np.allclose(model.last_gain, 1.15, atol=0.02)
    plain = ForegroundModel(ForegroundConfig(gain_compensation=False), background=plate)
    assert mask_iou(plain.apply(bright), truth) < 0.8  # without it the whole field lights up


def test_small_blobs_are_removed() -> None:
    rng = np.random.default_rng(3)
    plate, frame, truth = _scene(rng)
    frame[5:9, 5:9] = 255  # a 16-px speck
    mask = ForegroundModel(background=plate).apply(frame)
    assert not mask[5:9, 5:9].any()
    assert mask_iou(mask, truth) > 0.97


def test_mono_frames_and_empty_scene() -> None:
    rng = np.random.default_rng(4)
    plate, frame, truth = _scene(rng)
    g_plate, g_frame = plate[:, :, 1].copy(), frame[:, :, 1].copy()
    assert mask_iou(ForegroundModel(background=g_plate).apply(g_frame), truth) > 0.95
    assert not ForegroundModel(background=plate).apply(plate).any()


@pytest.mark.parametrize("learn", ["median", "mog2"])
def test_background_learned_without_a_plate(learn: str) -> None:
    rng = np.random.default_rng(5)
    plate = rng.integers(60, 200, (80, 100, 3)).astype(np.uint8)
    model = ForegroundModel(ForegroundConfig(learn=learn, learn_step=4.0))
    last = np.zeros((80, 100), bool)
    for k in range(40):
        frame = np.clip(plate + rng.normal(0, 2, plate.shape), 0, 255).astype(np.uint8)
        last = np.zeros((80, 100), bool)
        if k >= 10:  # the scene alone first, then a square moving across it
            x = 2 * (k - 10)
            last[30:50, x : x + 20] = True
            frame[last] = (240, 20, 20)
        mask = model.apply(frame)
    # MOG2 is still converging after 10 frames of history (it also marks part of the trail)
    assert mask_iou(mask, last) > (0.8 if learn == "median" else 0.6)


def test_bad_input_is_rejected_clearly() -> None:
    plate = np.zeros((20, 30, 3), np.uint8)
    model = ForegroundModel(background=plate)
    with pytest.raises(SegmentationError, match="does not match the background"):
        model.apply(np.zeros((21, 30, 3), np.uint8))
    with pytest.raises(SegmentationError, match="uint8"):
        model.apply(np.zeros((20, 30, 3), np.float32))
    with pytest.raises(RuntimeError, match="no background plate"):
        ForegroundModel().apply(plate)
    with pytest.raises(ValueError, match="learn"):
        ForegroundConfig(learn="magic")
    with pytest.raises(ValueError, match="threshold_sigmas"):
        ForegroundConfig(threshold_sigmas=0.0)
    with pytest.raises(SegmentationError, match="shapes differ"):
        mask_iou(np.zeros((2, 2)), np.zeros((3, 2)))
    assert mask_iou(np.zeros((2, 2)), np.zeros((2, 2))) == 1.0
