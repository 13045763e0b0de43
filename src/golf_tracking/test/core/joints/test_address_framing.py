"""Automatic address initialisation for golfers of other sizes and framings: a zoomed-in view whose
image bottom cuts the feet off, a golfer off centre."""

from __future__ import annotations

import numpy as np
import pytest

from golf_msgs_py.contract import JOINTS_2D
from golf_tracking.core.joints.address_init import address_templates, fit_address
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

MOCAP = data_path("cmu_golf", "variant_rig", "64_05.bvh")


def _first_frame(**kw: object) -> tuple[np.ndarray, np.ndarray]:
    cfg = SynthConfig(width=320, height=240, seed=3, noise=0.0, distractors=False, **kw)  # type: ignore[arg-type]
    f = next(Synthesizer(MOCAP, cfg).frames())
    return f.mask, f.joints_px[[JOINT_INDEX[n] for n in JOINTS_2D]]


def test_feet_below_the_image_are_reported_outside_and_the_knees_found() -> None:
    # Zoomed in (focal 1.4 x the default) on a golfer 6 % larger: the feet leave the image at the bottom,
    # so the silhouette's box is not the body's height (scaled to it, the knees came out 25 px high at
    # 640x480).
    focal = 450.0
    mask, truth = _first_frame(focal=focal, body_scale=1.06)
    assert mask[-1].any() and (truth[3:, 1] > 239.5).all()  # the ankles are outside
    fit = fit_address(mask, address_templates(JOINTS_2D, width=320, height=240, focal_px=focal))
    assert np.isnan(fit.uv[3:]).all()  # not guessed at the border
    err = np.linalg.norm(fit.uv[:3] - truth[:3], axis=1)
    assert err.max() < 4.0, err


@pytest.mark.parametrize("view", ["face-on", "down-the-line"])
def test_a_small_golfer_off_centre_is_found(view: str) -> None:
    # zoomed out (focal 0.7 x) on a golfer 12 % smaller, seen from 4.6 m: small and not centred
    focal = 210.0
    mask, truth = _first_frame(focal=focal, body_scale=0.88, view=view, distance=4.6, aim_height=0.6)
    fit = fit_address(mask, address_templates(JOINTS_2D, width=320, height=240, focal_px=focal))
    err = np.linalg.norm(fit.uv - truth, axis=1)
    assert np.isfinite(fit.uv).all() and err.max() < 2.5, err
