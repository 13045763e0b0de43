"""motion_optimizer's camera tilt from the background plate's horizon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from golf_msgs_py.image import array_to_image
from golf_tracking.core.fit import FitConfig
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.horizon import FOOT_DEPRESSION
from golf_tracking.nodes.motion_optimizer import plate_horizon, with_scene_tilt

CAM = PinholeCamera.centered(160, 120, 150.0)


def _plate(foot_row: int) -> np.ndarray:
    img = np.full((120, 160, 3), 230, np.uint8)
    img[foot_row - 10 : foot_row] = (45, 85, 55)
    img[foot_row:] = (90, 160, 110)
    return img


def test_plate_message_gives_the_tilt() -> None:
    row = plate_horizon(array_to_image(_plate(30), "bgr8", 0, "camera_optical"))
    assert row == pytest.approx(29.5)
    cfg = with_scene_tilt(FitConfig(), CAM, row)
    assert cfg.camera_tilt == pytest.approx(math.atan2(29.5 - 59.5, 150.0) - FOOT_DEPRESSION)


def test_no_horizon_or_a_given_tilt_leaves_the_config() -> None:
    grass = np.full((120, 160, 3), (55, 140, 75), np.uint8)
    assert plate_horizon(array_to_image(grass, "bgr8", 0, "camera_optical")) is None
    assert with_scene_tilt(FitConfig(), CAM, None).camera_tilt is None
    assert with_scene_tilt(FitConfig(camera_tilt=0.1), CAM, 30.0).camera_tilt == 0.1
    # with a 1 px focal any horizon off the centre is a pitch beyond the fit's range: no tilt
    tiny = PinholeCamera.centered(160, 120, 1.0)
    assert with_scene_tilt(FitConfig(), tiny, 119.0).camera_tilt is None
