"""Tests for the ray-ellipsoid geometry and the bilinear map reads of the objective's terms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.fit.rays import bilinear, ray_ellipsoid_distance, ray_ellipsoid_hits


def _ellipsoids(seed: int = 0, k: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(k, 3)) * 0.3 + np.array([0.0, 0.0, 3.0])
    r = Rotation.random(k, random_state=seed).as_matrix()
    rad = rng.uniform(0.05, 0.25, size=(k, 3))
    return c, r, rad


def _brute_distance(d: np.ndarray, c: np.ndarray, r: np.ndarray, rad: np.ndarray) -> float:
    """Exact Euclidean distance from the ray z*d (z>0) to the ellipsoid surfaces by dense sampling."""
    u, v = np.meshgrid(np.linspace(0, np.pi, 120), np.linspace(0, 2 * np.pi, 240))
    s = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3)
    best = np.inf
    for k in range(c.shape[0]):
        pts = c[k] + (s * rad[k]) @ r[k].T
        z = np.maximum(pts @ d, 0.0)
        dist = np.linalg.norm(pts - z[:, None] * d, axis=1).min()
        best = min(best, dist)
    return best


def test_ray_distance_zero_on_hit_and_close_to_true_distance_otherwise() -> None:
    c, r, rad = _ellipsoids()
    rng = np.random.default_rng(1)
    # rays through the centres hit; rays offset laterally miss by a known-ish amount
    rays = np.concatenate([c, c + rng.normal(size=c.shape) * 0.4])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    d = ray_ellipsoid_distance(rays, c, r, rad)
    assert d.shape == (2 * c.shape[0],)
    np.testing.assert_array_equal(d[: c.shape[0]], 0.0)
    for i in range(c.shape[0], rays.shape[0]):
        exact = _brute_distance(rays[i], c, r, rad)
        if exact < 0.01:
            assert d[i] < 0.02
        else:
            # normalised-space distance scaled back: same order, within a factor of the aspect ratio
            assert exact * 0.5 <= d[i] <= exact * 2.0 + 0.01


def test_ray_distance_exact_for_sphere_and_batched_shapes() -> None:
    c = np.array([[0.0, 0.0, 4.0]])
    rad = np.full((1, 3), 0.2)
    r = np.eye(3)[None]
    ang = np.array([0.0, 0.04, 0.1])  # rays tilted in x
    rays = np.stack([np.sin(ang), np.zeros(3), np.cos(ang)], -1)
    d = ray_ellipsoid_distance(rays, c, r, rad)
    expect = np.maximum(4.0 * np.sin(ang) - 0.2, 0.0)
    np.testing.assert_allclose(d, expect, atol=1e-12)
    batched = ray_ellipsoid_distance(rays, np.stack([c, c]), np.stack([r, r]), np.stack([rad, rad]))
    assert batched.shape == (2, 3)
    np.testing.assert_allclose(batched[1], expect, atol=1e-12)


def test_hits_return_the_nearest_surface_point() -> None:
    c = np.array([[0.0, 0.0, 4.0], [0.0, 0.0, 3.0]])
    rad = np.array([[0.2, 0.2, 0.2], [0.1, 0.1, 0.3]])
    r = np.stack([np.eye(3), np.eye(3)])
    rays = np.array([[0.0, 0.0, 1.0], [0.04, 0.0, 1.0], [0.5, 0.0, 1.0]])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    part, depth, local = ray_ellipsoid_hits(rays, c, r, rad)
    assert part.tolist() == [1, 0, -1]
    assert depth[0] == pytest.approx(2.7)
    np.testing.assert_allclose(np.linalg.norm(local[:2], axis=1), 1.0)
    p3 = c[part[1]] + r[part[1]] @ (rad[part[1]] * local[1])
    np.testing.assert_allclose(p3, depth[1] * rays[1], atol=1e-12)
    assert np.isinf(depth[2])


def test_bilinear_interpolates_and_extends_outside() -> None:
    img = np.arange(12, dtype=np.float32).reshape(3, 4)
    uv = np.array([[1.5, 0.5], [0.0, 0.0], [-3.0, 0.0], [np.nan, 1.0]])
    out = bilinear(img, uv)
    assert out[0] == pytest.approx(0.5 * (1.5 + 5.5))
    assert out[1] == pytest.approx(0.0)
    assert out[2] == pytest.approx(3.0)
    assert out[3] == pytest.approx(11.0)
