"""Pinhole camera, extrinsics and standard views."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.geometry.camera import CameraPose, PinholeCamera, look_at, standard_view, view_azimuth
from golf_tracking.core.geometry.errors import GeometryError


def test_project_matches_hand_computed() -> None:
    cam = PinholeCamera(500.0, 520.0, 319.5, 239.5, 640, 480)
    uv = cam.project([[0.1, -0.2, 2.0], [0.0, 0.0, 4.0]])
    np.testing.assert_allclose(uv, [[319.5 + 25.0, 239.5 - 52.0], [319.5, 239.5]])


def test_project_behind_camera_is_nan_and_invalid() -> None:
    cam = PinholeCamera.centered(320, 240, 300.0)
    uv, z, valid = cam.project_with_depth([[0.0, 0.0, -1.0], [0.1, 0.0, 1.0]])
    assert valid.tolist() == [False, True]
    assert np.isnan(uv[0]).all() and np.isfinite(uv[1]).all()
    np.testing.assert_allclose(z, [-1.0, 1.0])


def test_rays_and_backproject_invert_projection() -> None:
    rng = np.random.default_rng(3)
    cam = PinholeCamera(610.0, 605.0, 322.0, 241.0, 640, 480)
    pts = np.c_[rng.uniform(-1, 1, (50, 2)), rng.uniform(1, 6, 50)]
    uv = cam.project(pts)
    np.testing.assert_allclose(cam.backproject(uv, pts[:, 2]), pts, atol=1e-12)
    r = cam.rays(uv)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0)
    np.testing.assert_allclose(r, pts / np.linalg.norm(pts, axis=1, keepdims=True), atol=1e-12)


def test_look_at_axes_and_roundtrip() -> None:
    pose = look_at([0.0, -3.5, 1.0], [0.0, 0.0, 1.0])
    # face-on: camera x = world x (toward the target), y = down (-z), z = +y (toward the golfer)
    np.testing.assert_allclose(pose.rotation, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(pose.center, [0.0, -3.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(pose.world_to_camera([0.0, 0.0, 1.0]), [0.0, 0.0, 3.5], atol=1e-12)
    p = np.random.default_rng(0).normal(size=(10, 3))
    np.testing.assert_allclose(pose.camera_to_world(pose.world_to_camera(p)), p, atol=1e-12)
    np.testing.assert_allclose(pose.inverse().world_to_camera(pose.world_to_camera(p)), p, atol=1e-12)


def test_standard_views() -> None:
    fo = standard_view("face-on", distance=3.5, height=1.0)
    dtl = standard_view("down-the-line", distance=3.5, height=1.0)
    np.testing.assert_allclose(fo.center, [0.0, -3.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(dtl.center, [-3.5, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(standard_view(90.0).rotation, dtl.rotation)
    for pose in (fo, dtl, standard_view(33.0)):
        target = pose.world_to_camera([0.0, 0.0, 0.95])
        np.testing.assert_allclose(target[:2], 0.0, atol=1e-12)  # on the optical axis
        up = pose.world_to_camera([0.0, 0.0, 1.95]) - target
        assert up[1] < 0  # world up is image up (camera -y)


def test_bad_input_errors() -> None:
    with pytest.raises(GeometryError, match="unknown view 'side'"):
        view_azimuth("side")
    with pytest.raises(GeometryError, match="focal"):
        PinholeCamera(0.0, 1.0, 0.0, 0.0, 10, 10)
    with pytest.raises(GeometryError, match="image size"):
        PinholeCamera.centered(0, 10, 100.0)
    with pytest.raises(GeometryError, match="coincide"):
        look_at([1, 2, 3], [1, 2, 3])
    with pytest.raises(GeometryError, match="parallel"):
        look_at([0, 0, 3], [0, 0, 0])
    with pytest.raises(GeometryError, match="orthonormal"):
        CameraPose(np.diag([1.0, 2.0, 1.0]), np.zeros(3))
    with pytest.raises(GeometryError, match=r"\(\.\.\., 3\)"):
        PinholeCamera.centered(10, 10, 10.0).project(np.zeros((4, 2)))
