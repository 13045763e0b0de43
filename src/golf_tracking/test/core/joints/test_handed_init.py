"""The address fit with both golfers' templates: the joints' labels of a left-handed golfer face-on
(whose silhouette a right-handed template seen from behind matches too), a right-handed golfer kept
on the right-handed fit, down the line, and bad input."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from golf_tracking.core.joints.address_init import address_templates
from golf_tracking.core.joints.handed_init import fit_address_handed
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

NAMES = ("head", "left_knee", "right_knee", "left_ankle", "right_ankle")


@cache
def _templates() -> dict[str, list]:
    return {h: address_templates(NAMES, width=320, height=240, handedness=h) for h in ("right", "left")}


def _address(handedness: str, view: str) -> tuple[np.ndarray, np.ndarray]:
    """The true mask (H, W) uint8 and the joints' true px (5, 2) at address of a rendered 64_05."""
    syn = Synthesizer(data_path("cmu_golf", "variant_rig", "64_05.bvh"),
                      SynthConfig(view=view, width=320, height=240, seed=0, handedness=handedness))
    a = syn.phase_frames["address"]
    f = next(f for f in syn.frames() if f.index == a)
    return f.mask, f.joints_px[[JOINT_INDEX[n] for n in NAMES]]


@pytest.mark.parametrize(("handedness", "view"), [("left", "face-on"), ("right", "face-on"),
                                                   ("left", "down-the-line")])
def test_joints_labelled_for_either_golfer(handedness: str, view: str) -> None:
    mask, truth = _address(handedness, view)
    fit = fit_address_handed(mask, _templates())
    err = np.linalg.norm(fit.fit.uv - truth, axis=1)
    # face-on the right-handed templates alone put the left-hander's knees and ankles on the wrong
    # legs (48 px at 640x480); down the line either template set labels them alike
    assert np.median(err) < 3.0 and err.max() < 8.0, err
    if view == "face-on":
        assert fit.handedness == handedness and np.cos(np.radians(fit.fit.azimuth_deg)) > 0.7
    assert set(fit.ious) == {"right", "left"} and max(fit.ious.values()) > 0.75
    one = fit_address_handed(mask, {"right": _templates()["right"]})
    assert one.handedness == "right" and list(one.ious) == ["right"]


def test_bad_templates_are_refused() -> None:
    mask, _ = _address("right", "face-on")
    with pytest.raises(ValueError, match="templates"):
        fit_address_handed(mask, {})
    with pytest.raises(ValueError, match="templates"):
        fit_address_handed(mask, {"both": _templates()["right"]})
    with pytest.raises(ValueError, match="silhouette"):
        fit_address_handed(np.zeros_like(mask), _templates())
