"""Camera placements: tilted standard views, their inverse, the per-run median and the plate's horizon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from golf_tracking.core.geometry.camera import PinholeCamera, median_placement, placement_of, standard_view
from golf_tracking.core.geometry.errors import GeometryError
from golf_tracking.core.geometry.horizon import FOOT_DEPRESSION, horizon_row, tilt_from_horizon
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer


@pytest.mark.parametrize("az", [0.0, 45.0, 135.0, 200.0, 315.0])
@pytest.mark.parametrize(("height", "tilt"), [(0.5, 15.0), (1.1, 0.0), (2.0, -15.0), (1.6, -10.0)])
def test_placement_of_inverts_a_tilted_standard_view(az: float, height: float, tilt: float) -> None:
    pose = standard_view(az, 3.7, height, (0.0, 0.0, 1.0), tilt_deg=tilt)
    got = placement_of(pose)
    assert got[0] == pytest.approx(az % 360.0, abs=1e-9)
    assert got[1:] == pytest.approx((height, tilt, 3.7), abs=1e-9)
    # no roll: the image x axis stays horizontal
    assert abs(pose.rotation[0, 2]) < 1e-12


def test_untilted_view_aims_at_the_target() -> None:
    pose = standard_view(30.0, 4.0, 1.6, (0.0, 0.0, 1.0))
    assert placement_of(pose)[2] == pytest.approx(-math.degrees(math.atan2(0.6, 4.0)))
    assert pose.world_to_camera([0.0, 0.0, 1.0])[:2] == pytest.approx([0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("tilt", [90.0, -95.0, math.nan])
def test_bad_tilt_is_refused(tilt: float) -> None:
    with pytest.raises(GeometryError, match="tilt"):
        standard_view(0.0, 4.0, 1.1, tilt_deg=tilt)


def test_median_placement_wraps_the_azimuth() -> None:
    rows = [[358.0, 1.0, -2.0, 4.0], [2.0, 1.2, -1.0, 4.2], [4.0, 1.1, 0.0, 4.1], [np.nan, 9.0, 9.0, 9.0]]
    az, h, t, d = median_placement(rows)  # type: ignore[misc]
    assert (az + 180.0) % 360.0 - 180.0 == pytest.approx(2.0)
    assert (h, t, d) == pytest.approx((1.1, -1.0, 4.1))
    assert median_placement(np.full((3, 4), np.nan)) is None
    assert median_placement(np.zeros((0, 4))) is None


@pytest.mark.parametrize(("az", "height", "tilt"), [(0.0, 1.1, None), (45.0, 1.6, -10.0), (180.0, 0.8, 10.0),
                                                    (270.0, 2.0, -15.0)])
def test_tilt_from_the_plates_horizon(az: float, height: float, tilt: float | None) -> None:
    cfg = SynthConfig(view=az, width=320, height=240, camera_height=height, tilt=tilt, distance=5.0,
                      frames_range=(0, 20), focal_error=0.0, seed=3)
    syn = Synthesizer(data_path("cmu_golf", "64_08.bvh"), cfg)
    row = horizon_row(syn.background)
    assert row is not None
    true_tilt = placement_of(syn.pose)[2]
    assert math.degrees(tilt_from_horizon(syn.camera, row)) == pytest.approx(true_tilt, abs=1.0)


def test_no_horizon_without_sky_over_a_tree_line() -> None:
    grass = np.zeros((120, 160, 3), np.uint8)
    grass[:] = (55, 140, 75)
    assert horizon_row(grass) is None
    sky_only = np.full((120, 160, 3), 230, np.uint8)
    assert horizon_row(sky_only) is None
    # a tree line that is not straight (a rolled camera) is no horizon either
    rolled = sky_only.copy()
    for u in range(160):
        v = 20 + u // 2
        rolled[v : v + 6, u] = (45, 85, 55)
        rolled[v + 6 :, u] = (90, 160, 110)
    assert horizon_row(rolled) is None


def test_straight_tree_line_gives_its_foot() -> None:
    img = np.full((120, 160, 3), 230, np.uint8)
    img[50:60] = (45, 85, 55)
    img[60:] = (90, 160, 110)
    assert horizon_row(img) == pytest.approx(59.5)
    cam = PinholeCamera.centered(160, 120, 150.0)
    assert tilt_from_horizon(cam, 59.5) == pytest.approx(-FOOT_DEPRESSION)


def test_bad_plate_and_row_are_refused() -> None:
    with pytest.raises(GeometryError, match="uint8"):
        horizon_row(np.zeros((10, 10), np.uint8))
    with pytest.raises(GeometryError, match="finite"):
        tilt_from_horizon(PinholeCamera.centered(160, 120, 150.0), math.nan)

