"""The fit's camera orientations: any azimuth and tilt, in the camera module's conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from golf_tracking.core.fit import FitConfig
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.initialise import (
    LEVEL_FACE_ON,
    camera_rotation,
    camera_yaw,
    tilt_of,
    view_reference,
)
from golf_tracking.core.geometry.camera import standard_view


@pytest.mark.parametrize("az", [0.0, 45.0, 90.0, 160.0, 225.0, 300.0])
@pytest.mark.parametrize("tilt", [-15.0, 0.0, 10.0])
def test_camera_rotation_is_the_standard_views(az: float, tilt: float) -> None:
    rot = camera_rotation(math.radians(az), math.radians(tilt))
    np.testing.assert_allclose(rot, standard_view(az, 4.0, 1.1, tilt_deg=tilt).rotation, atol=1e-12)
    assert math.degrees(camera_yaw(rot)) % 360.0 == pytest.approx(az)


def test_level_face_on_is_the_default() -> None:
    np.testing.assert_allclose(camera_rotation(0.0), LEVEL_FACE_ON, atol=1e-15)
    assert tilt_of(FitConfig()) == 0.0
    assert tilt_of(FitConfig(camera_tilt=-0.2)) == -0.2
    assert FitConfig().init_yaws == 8  # every 45 degrees


@pytest.mark.parametrize("tilt", [math.nan, 1.3, -2.0])
def test_bad_camera_tilt_is_refused(tilt: float) -> None:
    with pytest.raises(FitError, match="camera_tilt"):
        FitConfig(camera_tilt=tilt)


def test_view_reference_keeps_the_fitted_azimuth_and_the_scenes_tilt() -> None:
    cfg = FitConfig(camera_tilt=math.radians(-10.0))
    guess = camera_rotation(math.radians(45.0), cfg.camera_tilt or 0.0)
    # fitted 12 deg off the guess, rolled and pitched a little: azimuth kept, tilt the scene's, no roll
    fitted = camera_rotation(math.radians(57.0), math.radians(-4.0))
    ref = view_reference(fitted, guess, cfg)
    np.testing.assert_allclose(ref, camera_rotation(math.radians(57.0), math.radians(-10.0)), atol=1e-12)
    # within 5 deg of the guess: the guess's azimuth (a tripod square to the line)
    near = view_reference(camera_rotation(math.radians(48.0)), guess, cfg)
    np.testing.assert_allclose(near, guess, atol=1e-12)
    # across 0 / 360 too, and level without a scene tilt
    wrap = view_reference(camera_rotation(math.radians(-3.0)), camera_rotation(0.0), FitConfig())
    np.testing.assert_allclose(wrap, camera_rotation(0.0), atol=1e-12)
