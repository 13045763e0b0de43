"""Ellipsoid + club renderer against independent brute-force ray casting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.errors import GeometryError
from golf_tracking.core.geometry.render import (
    CLUB_PART,
    Appearance,
    ClubPose,
    Ellipsoids,
    Renderer,
    ellipsoid_bboxes,
    render,
)

CAM = PinholeCamera(300.0, 310.0, 159.5, 119.5, 320, 240)
BG = np.full((240, 320, 3), 80, np.uint8)


def random_ellipsoids(seed: int, k: int = 12) -> Ellipsoids:
    rng = np.random.default_rng(seed)
    centers = np.c_[rng.uniform(-0.6, 0.6, k), rng.uniform(-0.5, 0.5, k), rng.uniform(2.5, 4.0, k)]
    rot = Rotation.random(k, random_state=seed).as_matrix()
    radii = np.c_[rng.uniform(0.03, 0.1, k), rng.uniform(0.03, 0.1, k), rng.uniform(0.08, 0.3, k)]
    return Ellipsoids(centers, rot, radii)


def brute_force(cam: PinholeCamera, ell: Ellipsoids) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel nearest hit (depth, part) over the whole image, no bounding boxes."""
    grid = cam.pixel_grid().reshape(-1, 2)
    d = np.c_[(grid[:, 0] - cam.cx) / cam.fx, (grid[:, 1] - cam.cy) / cam.fy, np.ones(len(grid))]
    depth = np.full(len(grid), np.inf)
    part = np.full(len(grid), -1)
    for k in range(len(ell)):
        a = (d @ ell.rotations[k]) / ell.radii[k]
        b = (ell.rotations[k].T @ ell.centers[k]) / ell.radii[k]
        qa, qb, qc = (a * a).sum(1), -2 * a @ b, b @ b - 1
        disc = qb * qb - 4 * qa * qc
        z = np.where(disc >= 0, (-qb - np.sqrt(np.maximum(disc, 0))) / (2 * qa), np.inf)
        better = z < depth
        depth[better] = z[better]
        part[better] = k
    return depth.reshape(cam.height, cam.width), part.reshape(cam.height, cam.width)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mask_depth_and_parts_match_brute_force(seed: int) -> None:
    ell = random_ellipsoids(seed)
    res = render(CAM, ell, Appearance.uniform(len(ell)), BG)
    depth, part = brute_force(CAM, ell)
    # pixels whose ray grazes an ellipsoid can differ by rounding; allow a handful
    assert np.count_nonzero(res.mask != np.isfinite(depth)) <= 3
    assert res.mask.sum() > 2000
    both = res.mask & np.isfinite(depth)
    assert np.count_nonzero(res.part_id[both] != part[both]) <= 3
    # float32 per-pixel arithmetic: ~1e-6 relative inside, up to ~3e-4 on grazing edge pixels (sqrt)
    err = np.abs(res.depth[both] - depth[both]) / depth[both]
    assert np.median(err) < 1e-5 and err.max() < 5e-4
    assert np.all(np.isinf(res.depth[~res.mask]))
    assert np.array_equal(res.image[~res.mask], BG[~res.mask])


def test_bboxes_are_tight() -> None:
    ell = random_ellipsoids(4, k=6)
    boxes, ok = ellipsoid_bboxes(CAM, ell)
    _, part = brute_force(CAM, Ellipsoids(ell.centers, ell.rotations, ell.radii))
    checked = 0
    for k in range(len(ell)):
        # render each alone to get its full (unoccluded) footprint
        d1, _ = brute_force(
            CAM, Ellipsoids(ell.centers[k : k + 1], ell.rotations[k : k + 1], ell.radii[k : k + 1])
        )
        vs, us = np.nonzero(np.isfinite(d1))
        if us.size == 0:
            continue
        assert ok[k]
        u0, v0, u1, v1 = boxes[k]
        assert u0 <= us.min() and us.max() < u1 and v0 <= vs.min() and vs.max() < v1
        assert us.min() - u0 <= 1 and u1 - 1 - us.max() <= 1 and vs.min() - v0 <= 1 and v1 - 1 - vs.max() <= 1
        checked += 1
    assert checked == len(ell), checked  # every ellipsoid is in view: the check cannot vanish


def test_sphere_depth_and_shading() -> None:
    ell = Ellipsoids(np.array([[0.0, 0.0, 3.0]]), np.eye(3)[None], np.full((1, 3), 0.3))
    r = Renderer(CAM)  # default light comes from up-left-front (camera frame -x, -y, -z)
    res = r.render(ell, Appearance.uniform(1, color=(200, 200, 200), texture=0.0), BG)
    assert res.depth[119, 159] == pytest.approx(2.7, abs=1e-3)
    # apparent radius of a sphere: f r / sqrt(z^2 - r^2)
    area = res.mask.sum()
    expect = np.pi * (300.0 * 0.3 / np.sqrt(9 - 0.09)) * (310.0 * 0.3 / np.sqrt(9 - 0.09))
    assert area == pytest.approx(expect, rel=0.02)
    lit = res.image[119 - 15, 159 - 15].astype(float).mean()
    dark = res.image[119 + 15, 159 + 15].astype(float).mean()
    assert lit > dark + 40


def test_texture_is_attached_to_the_body() -> None:
    # a spheroid turned by 180 deg about its own axis has the same shape but a different local frame
    rot = Rotation.from_euler("xyz", [0.3, 0.2, 0.1]).as_matrix()
    flip = rot @ Rotation.from_euler("z", 180, degrees=True).as_matrix()
    c, rad = np.array([[0.0, 0.0, 3.0]]), np.array([[0.2, 0.2, 0.5]])
    app = Appearance.uniform(1, texture=0.2)
    a = render(CAM, Ellipsoids(c, rot[None], rad), app, BG)
    b = render(CAM, Ellipsoids(c, flip[None], rad), app, BG)
    assert np.array_equal(a.mask, b.mask)
    diff = np.abs(a.image.astype(int) - b.image.astype(int))[a.mask]
    assert diff.mean() > 3
    # moving camera and body together changes nothing
    shift = np.array([0.05, 0.0, 0.0])
    a2 = render(CAM, Ellipsoids(c + shift, rot[None], rad), app, BG)
    assert a2.mask.sum() == pytest.approx(a.mask.sum(), rel=0.02)


def test_club_mask_occlusion_and_blur() -> None:
    grip = np.array([[-0.3, -0.2, 3.0]])
    head = np.array([[0.4, 0.3, 3.0]])
    club = ClubPose(grip, head)
    empty = Ellipsoids(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)))
    res = render(CAM, empty, Appearance.uniform(0), BG, club)
    vs, us = np.nonzero(res.mask)
    assert us.size > 100 and np.all(res.part_id[res.mask] == CLUB_PART)
    q0, q1 = CAM.project(grip[0]), CAM.project(head[0])
    dirn = (q1 - q0) / np.linalg.norm(q1 - q0)
    rel = np.c_[us, vs] - q0
    perp = np.abs(rel[:, 0] * dirn[1] - rel[:, 1] * dirn[0])
    assert perp.max() < 6.0  # head piece is the thickest part
    assert res.mask[int(round(q0[1])), int(round(q0[0]))] and res.mask[int(round(q1[1])), int(round(q1[0]))]
    np.testing.assert_allclose(res.depth[res.mask], 3.0, atol=1e-6)
    # a sphere in front of the club hides it there
    ball = Ellipsoids(np.array([[0.05, 0.05, 2.0]]), np.eye(3)[None], np.full((1, 3), 0.1))
    occ = render(CAM, ball, Appearance.uniform(1), BG, club)
    hidden = (occ.part_id == 0) & res.mask
    assert hidden.sum() > 10
    assert np.count_nonzero(occ.part_id == CLUB_PART) == np.count_nonzero(res.mask & ~hidden)
    # motion blur: five sub-frames spread the club over a wider, fainter band
    spread = ClubPose(
        grip + np.linspace(-0.2, 0.2, 5)[:, None] * [0, 1, 0],
        head + np.linspace(-0.4, 0.4, 5)[:, None] * [0, 1, 0],
    )
    blur = render(CAM, empty, Appearance.uniform(0), BG, spread)
    touched = np.any(blur.image != BG, axis=2)
    assert touched.sum() > 3 * np.any(res.image != BG, axis=2).sum()
    assert blur.mask.sum() == pytest.approx(res.mask.sum(), rel=0.1)  # mask: frame instant only


def test_bad_inputs() -> None:
    with pytest.raises(GeometryError, match="radii must be positive"):
        Ellipsoids(np.zeros((1, 3)), np.eye(3)[None], np.zeros((1, 3)))
    with pytest.raises(GeometryError, match=r"centers \(K,3\)"):
        Ellipsoids(np.zeros((2, 3)), np.eye(3)[None], np.ones((2, 3)))
    with pytest.raises(GeometryError, match="S odd"):
        ClubPose(np.zeros((2, 3)), np.ones((2, 3)))
    ell = random_ellipsoids(0, 2)
    with pytest.raises(GeometryError, match="background must be"):
        render(CAM, ell, Appearance.uniform(2), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(GeometryError, match="appearance has 3 parts"):
        render(CAM, ell, Appearance.uniform(3), BG)


def test_ellipsoid_behind_or_around_camera_is_skipped() -> None:
    ell = Ellipsoids(
        np.array([[0.0, 0.0, -2.0], [0.0, 0.0, 0.05]]), np.tile(np.eye(3), (2, 1, 1)), np.full((2, 3), 0.2)
    )
    res = render(CAM, ell, Appearance.uniform(2), BG)
    assert not res.mask.any()
