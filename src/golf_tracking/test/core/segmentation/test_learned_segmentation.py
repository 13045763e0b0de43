"""Learned person segmentation (selfie segmentation on OpenCV DNN) and its fusion with a plate mask."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import mask_iou
from golf_tracking.core.segmentation.learned import (
    DEFAULT_THRESHOLD,
    PersonSegmenter,
    SquareCrop,
    fuse,
    mask_box,
)
from golf_tracking.core.synth.synthesis import SynthConfig, SynthResult, synthesize

SWING_FILE = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def render() -> SynthResult:
    """Five 320 x 240 frames around the top of the backswing, no distractors."""
    return synthesize(SWING_FILE, SynthConfig(width=320, height=240, frames_range=(300, 320),
                                              distractors=False, seed=4))


@pytest.fixture(scope="module")
def segmenter() -> PersonSegmenter:
    return PersonSegmenter()


def test_square_crop_extract_paste_and_points() -> None:
    img = np.arange(20 * 30, dtype=np.float64).reshape(20, 30)
    crop = SquareCrop.around((25.0, 5.0, 35.0, 15.0), 1.0, min_side=1)  # reaches past the right border
    assert (crop.x0, crop.y0, crop.side) == (25, 5, 10)
    patch = crop.extract(img)
    assert patch.shape == (10, 10)
    np.testing.assert_array_equal(patch[:, :5], img[5:15, 25:30])
    assert np.all(patch[:, 5:] == 0)
    back = crop.paste(np.ones((4, 4)), (20, 30))
    assert back.shape == (20, 30) and back[5:15, 25:].all() and back.sum() == 50
    uv = crop.to_image(np.array([[0.0, 0.0], [256.0, 128.0]]), 256.0)
    np.testing.assert_allclose(uv, [[24.5, 4.5], [34.5, 9.5]])  # corners of the crop, in pixel centres


def test_mask_box() -> None:
    m = np.zeros((10, 12), np.uint8)
    assert mask_box(m) is None
    m[2:5, 3:9] = 255
    assert mask_box(m) == (3.0, 2.0, 9.0, 5.0)


def test_fuse_keeps_plate_blobs_touching_the_person_and_fills_holes() -> None:
    plate = np.zeros((40, 60), np.uint8)
    plate[5:30, 10:20] = 255          # golfer
    plate[28:30, 20:40] = 255         # shaft hanging from the golfer, unseen by the model
    plate[5:15, 50:58] = 255          # a walker away from the golfer
    plate[12:14, 12:16] = 0           # a hole where the shirt matches the plate
    prob = np.zeros((40, 60))
    prob[5:30, 10:20] = 0.99
    prob[5:15, 50:58] = 0.1
    out = fuse(plate, prob)
    assert out.dtype == np.uint8 and set(np.unique(out)) <= {0, 255}
    assert out[29, 35] == 255 and out[13, 14] == 255
    assert not out[5:15, 50:58].any()
    with pytest.raises(ValueError):
        fuse(plate, prob[:-1])


def test_segments_a_rendered_golfer(render: SynthResult, segmenter: PersonSegmenter) -> None:
    segmenter.reset()
    results = [segmenter.segment(f.image) for f in render.frames]
    assert [r.found for r in results] == [True] + [False] * (len(results) - 1)
    ious = [mask_iou(r.mask, f.mask) for r, f in zip(results, render.frames)]
    assert min(ious) > 0.75, ious
    for r, f in zip(results, render.frames):
        assert r.prob.shape == f.image.shape[:2] and r.mask.dtype == np.uint8
        assert 0.0 <= r.prob.min() and r.prob.max() <= 1.0
        assert np.array_equal(r.mask > 0, (r.mask > 0) & (r.prob > DEFAULT_THRESHOLD))
        assert r.box is not None and r.confidence > 0.8
        # the box holds the golfer's joint centres (toe tips sit at the shoe's edge: a few px slack)
        x0, y0, x1, y1 = r.box
        body = f.joints_px[f.joints_visible]
        assert body.shape[0] == len(f.joints_px)
        assert x0 - 8 <= body[:, 0].min() and body[:, 0].max() <= x1 + 8
        assert y0 - 8 <= body[:, 1].min() and body[:, 1].max() <= y1 + 8


def test_full_frame_probability_follows_the_layout(render: SynthResult, segmenter: PersonSegmenter) -> None:
    img, truth = render.frames[0].image, render.frames[0].mask
    wide = np.concatenate([img, img[:, :160]], axis=1)  # 480 x 240: fed to the landscape model
    wide_truth = np.concatenate([truth, truth[:, :160]], axis=1)
    for frame, gt in ((img, truth), (wide, wide_truth)):
        p = segmenter.probability(frame)
        assert p.shape == frame.shape[:2]
        assert p[gt].mean() > 0.5 > p[~gt].mean()


def test_nobody_in_the_frame(segmenter: PersonSegmenter) -> None:
    segmenter.reset()
    grass = np.full((120, 160, 3), (40, 140, 40), np.uint8)
    r = segmenter.segment(grass)
    assert r.box is None and r.confidence == 0.0 and r.found and not r.mask.any()
    assert segmenter.segment(grass).found  # still searching the whole frame
