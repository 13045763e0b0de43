"""Ellipsoid body and club."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.skeleton import (
    JOINT_INDEX,
    JOINT_NAMES,
    MIRROR_WORLD,
    Skeleton,
    forward_kinematics,
    identity_rotations,
    mirror_rotations,
    mirror_skeleton,
)
from golf_tracking.core.model.body import (
    NUM_PARTS,
    PART_NAMES,
    ClubModel,
    body_model,
    club_points,
    ellipsoids,
    hands_frame,
)
from golf_tracking.core.model.errors import ModelError


def posed(seed: int = 0, lead: tuple[int, ...] = (4,)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rots = Rotation.random(int(np.prod(lead)) * len(JOINT_NAMES), random_state=seed).as_rotvec() * 0.3
    r = Rotation.from_rotvec(rots).as_matrix().reshape(*lead, len(JOINT_NAMES), 3, 3)
    root = Rotation.random(int(np.prod(lead)), random_state=seed + 1).as_matrix().reshape(*lead, 3, 3)
    pos, frames = forward_kinematics(Skeleton(), np.zeros((*lead, 3)), root, r)
    return pos, frames, r


def test_ellipsoids_follow_bones() -> None:
    body = body_model(Skeleton())
    pos, frames, _ = posed()
    c, r, rad = ellipsoids(body, pos, frames)
    assert c.shape == (4, NUM_PARTS, 3) and r.shape == (4, NUM_PARTS, 3, 3) and rad.shape == (4, NUM_PARTS, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    k = PART_NAMES.index("left_thigh")
    a, b = pos[:, JOINT_INDEX["left_hip"]], pos[:, JOINT_INDEX["left_knee"]]
    np.testing.assert_allclose(c[:, k], 0.5 * (a + b), atol=1e-12)
    axis = (b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True)
    np.testing.assert_allclose(r[:, k, :, 2], axis, atol=1e-12)
    assert rad[0, k, 2] == pytest.approx(0.5 * np.linalg.norm(b[0] - a[0]) + 0.02)


def test_body_scale_and_girth() -> None:
    base = body_model(Skeleton()).radii
    np.testing.assert_allclose(body_model(Skeleton().scaled(1.2)).radii, 1.2 * base, rtol=1e-9)
    thick = body_model(Skeleton(), girth=1.5).radii
    np.testing.assert_allclose(thick[:, :2], 1.5 * base[:, :2], rtol=1e-12)
    np.testing.assert_allclose(thick[:, 2], base[:, 2], rtol=1e-12)
    with pytest.raises(ModelError, match="girth"):
        body_model(Skeleton(), girth=0.0)


def test_club_rigid_in_grip_frame() -> None:
    pos, _, _ = posed(lead=(6,))
    club = ClubModel(length=1.1)
    pts = club_points(club, pos)
    assert pts.shape == (6, 2, 3)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 1] - pts[:, 0], axis=-1), 1.1, atol=1e-12)
    np.testing.assert_allclose(pts[:, 0], pos[:, JOINT_INDEX["left_hand"]], atol=1e-12)
    w = hands_frame(pos)
    d = np.asarray(club.direction_local) / np.linalg.norm(club.direction_local)
    np.testing.assert_allclose(np.einsum("nji,nj->ni", w, pts[:, 1] - pts[:, 0]) / 1.1,
                               np.broadcast_to(d, (6, 3)), atol=1e-12)
    with pytest.raises(ModelError, match="length"):
        ClubModel(length=0.0)


def test_club_mirrors_with_the_body() -> None:
    pos, _, r = posed(seed=7, lead=(3,))
    sk = Skeleton()
    root = Rotation.random(3, random_state=9).as_matrix()
    p, _ = forward_kinematics(sk, np.zeros((3, 3)), root, r)
    from golf_tracking.core.mocap.skeleton import MIRROR_BODY

    q, _ = forward_kinematics(mirror_skeleton(sk), np.zeros((3, 3)), MIRROR_WORLD @ root @ MIRROR_BODY,
                              mirror_rotations(r))
    a = club_points(ClubModel(), p)
    b = club_points(ClubModel().mirrored(), q)
    np.testing.assert_allclose(b, a @ MIRROR_WORLD, atol=1e-12)


def test_rest_pose_parts_inside_body_height() -> None:
    pos, frames = forward_kinematics(Skeleton(), np.zeros(3), np.eye(3), identity_rotations())
    c, _, rad = ellipsoids(body_model(Skeleton()), pos, frames)
    assert np.all(rad > 0.0)
    assert c[:, 2].min() > pos[:, 2].min() - 1e-9 and c[:, 2].max() < pos[:, 2].max()
