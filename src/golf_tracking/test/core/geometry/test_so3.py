"""SO(3) exponential / logarithm, quaternions and slerp against scipy.spatial.transform.Rotation.

Seeded random rotations over the whole range of angles, plus the two places where the closed forms
switch branches: angles near 0 (Taylor series, small-sine branch) and near pi (axis from the
symmetric part).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.geometry.so3 import (
    exp_so3,
    log_so3,
    matrix_to_quaternion,
    quaternion_to_matrix,
    slerp,
)

NEAR_ZERO = (0.0, 1e-12, 1e-9, 1e-7, 1e-6, 1e-4, 1e-3)
NEAR_PI = (np.pi - 1e-2, np.pi - 1e-3, np.pi - 1e-4, np.pi - 1e-6, np.pi - 1e-9, np.pi)


def _axes(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rotvecs(seed: int) -> np.ndarray:
    """(N, 3) rotation vectors, rad: uniform angles in [0, pi) and the near-0 and near-pi angles, each on
    random axes."""
    rng = np.random.default_rng(seed)
    angles = np.concatenate([rng.uniform(0.0, np.pi, 200), np.repeat(NEAR_ZERO + NEAR_PI, 8)])
    return _axes(rng, len(angles)) * angles[:, None]


@pytest.mark.parametrize("seed", [0, 1])
def test_exp_matches_scipy(seed: int) -> None:
    w = _rotvecs(seed)
    np.testing.assert_allclose(exp_so3(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_log_matches_scipy(seed: int) -> None:
    w = _rotvecs(seed)
    angle = np.linalg.norm(w, axis=1)
    r = Rotation.from_rotvec(w).as_matrix()
    got = log_so3(r)
    ref = Rotation.from_matrix(r).as_rotvec()
    below = angle < np.pi - 2e-3  # the general branch (log_so3 switches at pi - 1e-3)
    assert below.sum() > 200 and (~below).sum() >= 32  # both branches are exercised
    np.testing.assert_allclose(got[below], ref[below], atol=1e-7)
    # near pi the angle is ill-conditioned in the matrix (d angle ~ sqrt(d trace)), but close
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), np.linalg.norm(ref, axis=1), atol=1e-6)
    # and n, -n are the same rotation at pi: compare the rotations they give. The branch there takes
    # the axis from (R + I) / 2, whose antisymmetric part sin(angle) K / 2 it keeps, so its error
    # grows like pi - angle (exact at pi); that is the bound held here.
    near = ~below
    err = np.abs(exp_so3(got[near]) - r[near]).max(axis=(1, 2))
    assert np.all(err <= (np.pi - angle[near]) + 1e-6), err.max()


def test_log_near_zero_is_accurate_relative_to_the_angle() -> None:
    rng = np.random.default_rng(2)
    for angle in NEAR_ZERO[1:]:
        w = _axes(rng, 16) * angle
        got = log_so3(Rotation.from_rotvec(w).as_matrix())
        np.testing.assert_allclose(got, w, rtol=1e-6, atol=1e-15, err_msg=f"angle {angle}")


def test_log_exp_roundtrip_keeps_angle_in_0_pi() -> None:
    w = _rotvecs(3)
    back = log_so3(exp_so3(w))
    angle = np.linalg.norm(w, axis=1)
    assert np.all(np.linalg.norm(back, axis=1) <= np.pi + 1e-12)
    below = angle < np.pi - 2e-3
    np.testing.assert_allclose(back[below], w[below], atol=1e-7)
    np.testing.assert_allclose(exp_so3(back[below]), exp_so3(w[below]), atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_quaternions_match_scipy(seed: int) -> None:
    rot = Rotation.from_rotvec(_rotvecs(seed))
    q = matrix_to_quaternion(rot.as_matrix())
    ref = rot.as_quat()  # xyzw
    ref *= np.where(ref[:, 3:] < 0, -1.0, 1.0)
    np.testing.assert_allclose(q, ref, atol=1e-12)
    assert np.all(q[:, 3] >= 0.0)
    np.testing.assert_allclose(quaternion_to_matrix(ref), rot.as_matrix(), atol=1e-12)
    # the sign of a quaternion does not change its rotation
    np.testing.assert_allclose(quaternion_to_matrix(-ref), rot.as_matrix(), atol=1e-12)


def test_quaternions_vectorise_over_leading_axes() -> None:
    r = Rotation.from_rotvec(_rotvecs(4)[:24]).as_matrix().reshape(2, 3, 4, 3, 3)
    q = matrix_to_quaternion(r)
    assert q.shape == (2, 3, 4, 4)
    np.testing.assert_allclose(quaternion_to_matrix(q), r, atol=1e-12)
    np.testing.assert_allclose(exp_so3(log_so3(r)), r, atol=1e-6)


@pytest.mark.parametrize("seed", [0, 1])
def test_slerp_is_the_shortest_arc(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r0 = Rotation.from_rotvec(_rotvecs(seed))
    # second rotations at every angle from the first, near 0 and near pi included
    r1 = r0 * Rotation.from_rotvec(_rotvecs(seed + 10)[rng.permutation(len(r0))])
    a = rng.uniform(0.0, 1.0, (len(r0), 1))
    # flip the sign of some second quaternions: slerp must take the shorter way regardless
    q1 = r1.as_quat() * np.where(rng.uniform(size=(len(r0), 1)) < 0.5, -1.0, 1.0)
    got = quaternion_to_matrix(slerp(r0.as_quat(), q1, a))
    step = (r0.inv() * r1).as_rotvec()  # angle in [0, pi]: the shortest arc
    ref = (r0 * Rotation.from_rotvec(a * step)).as_matrix()
    far = np.linalg.norm(step, axis=1) > np.pi - 1e-6  # two shortest arcs at pi: either is right
    assert (~far).sum() > 200
    np.testing.assert_allclose(got[~far], ref[~far], atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)


def test_slerp_end_points_and_midpoint() -> None:
    r = Rotation.from_rotvec(_rotvecs(5)[:50])
    q0 = r.as_quat()
    q1 = (r * Rotation.from_rotvec([0.0, 0.0, 1.0])).as_quat()
    ends = np.array([0.0, 1.0, 0.5])
    refs = (r, r * Rotation.from_rotvec([0.0, 0.0, 1.0]), r * Rotation.from_rotvec([0.0, 0.0, 0.5]))
    for a, ref in zip(ends, refs):
        got = quaternion_to_matrix(slerp(q0, q1, np.full((50, 1), a)))
        np.testing.assert_allclose(got, ref.as_matrix(), atol=1e-12)
