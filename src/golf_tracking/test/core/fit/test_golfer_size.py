"""The golfer's size: a given standing height as a strong prior on the body scale, and the club head
(the only length the images hold) not observed where the tracked shaft ends on the body."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.fit import FitConfig, FitError, FrameInput, MotionFitter, default_poser, default_table
from golf_tracking.core.fit.observations import ObservationBuilder, main_silhouette, on_body
from golf_tracking.core.fit.priors import size_prior
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.mocap.proportions import standing_height
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, Skeleton
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

MODEL_HEIGHT = standing_height(Skeleton())


def test_size_prior_and_bad_heights() -> None:
    assert size_prior(1.1, 0.0, MODEL_HEIGHT, 0.015) == (pytest.approx(np.log(1.1)), 0.0)
    mean, sigma = size_prior(1.1, 1.82, MODEL_HEIGHT, 0.015)
    assert mean == pytest.approx(np.log(1.82 / MODEL_HEIGHT)) and sigma == 0.015
    for bad in (0.5, 3.0, -1.0):
        with pytest.raises(FitError, match="height"):
            FitConfig(height=bad)


def _inputs(syn: Synthesizer, n: int, names: tuple[str, ...], seed: int) -> list[FrameInput]:
    rng = np.random.default_rng(seed)
    out = []
    for f in list(syn.frames())[:n]:
        uv = np.full((len(names), 2), np.nan)
        for i, name in enumerate(names):
            p = f.joints_px[JOINT_INDEX[name]] if name in JOINT_INDEX else \
                {"hands": f.club_px[0], "club_head": f.club_px[1]}[name]
            uv[i] = p + rng.normal(size=2)
        out.append(FrameInput(f.stamp_ns, f.image, f.mask, uv, np.ones(len(names)), f.club_px, f.mu))
    return out


def test_a_given_height_sets_the_fitted_size() -> None:
    # a tall golfer (1.90 m, the model skeleton stands 1.52 m) at the default distance: with the height
    # told, the scale the fit settles on over its first windows is the height's
    syn = Synthesizer(data_path("cmu_golf", "64_08.bvh"),
                      SynthConfig(width=320, height=240, golfer_height=1.90, seed=4, focal_error=0.05))
    poser = default_poser()
    table = default_table(poser)
    inputs = _inputs(syn, 14, table.names, 4)
    told = MotionFitter(poser, syn.nominal_camera, table, FitConfig(height=1.90))
    untold = MotionFitter(poser, syn.nominal_camera, table, FitConfig())
    told_scale = [told.process(x).scale for x in inputs][-1]
    untold_scale = [untold.process(x).scale for x in inputs][-1]
    true_scale = 1.90 / MODEL_HEIGHT
    assert abs(told_scale / true_scale - 1) < 0.02
    assert abs(told_scale / true_scale - 1) < abs(untold_scale / true_scale - 1)


def test_on_body_needs_the_point_inside_the_body() -> None:
    body = np.zeros((20, 30), bool)
    body[5:15, 10:20] = True
    origin = (100, 200)  # the region's top-left pixel (row, column)
    assert on_body(body, origin, np.array([215.0, 110.0]))
    assert not on_body(body, origin, np.array([211.0, 110.0]))  # within 2 px of the edge
    assert not on_body(body, origin, np.array([15.0, 10.0]))  # outside the region
    assert not on_body(body, origin, np.array([np.nan, 110.0]))


def test_a_club_head_ending_on_the_body_is_not_observed() -> None:
    # Face-on with the club head below the image, the tracked shaft ends where it crosses the knee: that
    # head is not the club's end and must not size the golfer (it made him 26 % too large).
    cam = PinholeCamera.centered(160, 120, 150.0)
    mask = np.zeros((120, 160), bool)
    mask[20:110, 60:100] = True  # the body
    mask[60:120, 40:42] = True  # a shaft leaving the image at the bottom
    table = default_table(default_poser())
    row = table.names.index("club_head")
    uv = np.full((len(table.names), 2), 50.0)
    conf = np.ones(len(table.names))
    builder = ObservationBuilder(cam, FitConfig(), club_head_row=row)
    for head, seen in (([80.0, 90.0], False), ([41.0, 100.0], True)):
        uv[row] = head
        obs = builder.observe(FrameInput(0, None, mask, uv.copy(), conf.copy()), None, 0.0)
        assert (obs.joint_conf[row] > 0) == seen
        assert obs.joint_conf[np.arange(len(conf)) != row].min() == 1.0
    # beside the feet (the silhouette's bottom 12 %) the head is the club's end at address: kept, unless
    # the image cuts the feet off (then the body's bottom is the image's)
    uv[row] = [80.0, 105.0]
    obs = builder.observe(FrameInput(0, None, mask, uv.copy(), conf.copy()), None, 0.0)
    assert obs.joint_conf[row] == 1.0
    cut = mask.copy()
    cut[100:120, 60:100] = True
    obs = builder.observe(FrameInput(0, None, cut, uv.copy(), conf.copy()), None, 0.0)
    assert obs.joint_conf[row] == 0.0
    body, _ = main_silhouette(mask, 0.15, 3)
    assert body.any()
    # without the row (an observation table without a club head) nothing is dropped
    uv[row] = [80.0, 90.0]
    obs = ObservationBuilder(cam, FitConfig()).observe(FrameInput(0, None, mask, uv, conf), None, 0.0)
    assert obs.joint_conf[row] == 1.0


def test_the_club_head_moves_out_to_the_clubs_end_while_sizing() -> None:
    cam = PinholeCamera.centered(160, 120, 150.0)
    table = default_table(default_poser())
    head, hands = table.names.index("club_head"), table.names.index("hands")
    uv = np.full((len(table.names), 2), 30.0)
    uv[hands], uv[head] = [80.0, 40.0], [60.0, 100.0]
    conf = np.ones(len(table.names))
    builder = ObservationBuilder(cam, FitConfig(club_head_reach=0.8), head, hands)
    sized = builder.observe(FrameInput(0, None, None, uv.copy(), conf), None, 0.0, sizing=True)
    np.testing.assert_allclose(sized.joint_uv[head], [55.0, 115.0])  # grip + (head - grip) / 0.8
    np.testing.assert_array_equal(np.delete(sized.joint_uv, head, 0), np.delete(uv, head, 0))
    later = builder.observe(FrameInput(1, None, None, uv.copy(), conf), None, 0.0, sizing=False)
    np.testing.assert_array_equal(later.joint_uv, uv)
    uv[hands] = np.nan  # no grip: nothing to measure the shaft from
    lost = builder.observe(FrameInput(2, None, None, uv.copy(), conf), None, 0.0, sizing=True)
    np.testing.assert_array_equal(lost.joint_uv[head], [60.0, 100.0])
