"""Lines of sight against the body's ellipsoids, and bilinear reads of distance maps.

Geometry in the ``camera_optical`` frame (m); rays are lines of sight through the camera centre (unit
directions); pixels have a pixel-centre origin. The ray-side and ellipsoid-side products are split
(:func:`ray_products`, :func:`ellipsoid_quadrics`) so the silhouette term can broadcast a window's rays
against every candidate ellipsoid in a few component-wise numpy calls.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray

__all__ = [
    "bilinear",
    "ellipsoid_quadrics",
    "nearest_gap",
    "ray_ellipsoid_distance",
    "ray_ellipsoid_distances",
    "ray_ellipsoid_hits",
    "ray_gap",
    "ray_products",
]


def ellipsoid_quadrics(centers: FloatArray, rotations: FloatArray, radii: FloatArray) -> FloatArray:
    """Per ellipsoid, the quadric of its unit-sphere map, component axis first: (14, *L, K) from
    centers c (*L, K, 3) m, rotations R (*L, K, 3, 3), radii r (*L, K, 3) m.

    With M = diag(1/r) R^T (camera frame -> unit-sphere frame) and A = M^T M (symmetric): A00, A11, A22,
    2 A01, 2 A02, 2 A12 (6), w = A c (3), c^T A c (1), c (3), |c|^2 (1)."""
    # A = R diag(1/r^2) R^T on components (stacked 3x3 matmuls are slow at these sizes)
    rs = rotations * (1.0 / (radii * radii))[..., None, :]
    r = [[rotations[..., j, i] for i in range(3)] for j in range(3)]
    s = [[rs[..., j, i] for i in range(3)] for j in range(3)]

    def a(j: int, k: int) -> FloatArray:
        return np.asarray(s[j][0] * r[k][0] + s[j][1] * r[k][1] + s[j][2] * r[k][2])

    a00, a11, a22, a01, a02, a12 = a(0, 0), a(1, 1), a(2, 2), a(0, 1), a(0, 2), a(1, 2)
    c0, c1, c2 = centers[..., 0], centers[..., 1], centers[..., 2]
    out = np.empty((14,) + centers.shape[:-1])
    out[0], out[1], out[2] = a00, a11, a22
    out[3], out[4], out[5] = 2.0 * a01, 2.0 * a02, 2.0 * a12
    out[6] = a00 * c0 + a01 * c1 + a02 * c2
    out[7] = a01 * c0 + a11 * c1 + a12 * c2
    out[8] = a02 * c0 + a12 * c1 + a22 * c2
    out[9] = out[6] * c0 + out[7] * c1 + out[8] * c2
    out[10], out[11], out[12] = c0, c1, c2
    out[13] = c0 * c0 + c1 * c1 + c2 * c2
    return out


def ray_products(d: FloatArray) -> FloatArray:
    """(10, ...) products of ray direction components d (3, ...): d0^2, d1^2, d2^2, d0 d1, d0 d2, d1 d2,
    d0, d1, d2, |d|^2 (the ray side of :func:`ray_gap`)."""
    out = np.empty((10,) + d.shape[1:])
    out[0], out[1], out[2] = d[0] * d[0], d[1] * d[1], d[2] * d[2]
    out[3], out[4], out[5] = d[0] * d[1], d[0] * d[2], d[1] * d[2]
    out[6:9] = d
    out[9] = out[0] + out[1] + out[2]
    return out


def ray_gap(p: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Smooth ray-ellipsoid distance: ``(gap, z)``, gap (m) from the ray's closest approach (in the
    ellipsoid's unit-sphere frame) in front of the camera, z > 0 where it is in front. p: (10, ...) from
    :func:`ray_products`, q: (14, ...) from :func:`ellipsoid_quadrics`; both broadcast.

    The ray z d is z M d - M c in the unit-sphere frame; its closest approach to the origin is at
    z = (d^T A c) / (d^T A d), at distance qn with qn^2 = c^T A c - z d^T A c. The gap is (qn - 1)
    scaled back to metres by |z d - c| / qn (the ellipsoid's radius in that direction). On components,
    because numpy's stacked 3x3 products cost far more per element than plain ones."""
    aa = q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3] + q[4] * p[4] + q[5] * p[5]
    ab = q[6] * p[6] + q[7] * p[7] + q[8] * p[8]
    z = ab / aa
    qn = np.sqrt(np.maximum(q[9] - z * ab, 1e-18))
    dc = q[10] * p[6] + q[11] * p[7] + q[12] * p[8]
    e2 = z * (z * p[9] - 2.0 * dc) + q[13]  # |z d - c|^2, m^2
    return np.maximum(qn - 1.0, 0.0) * np.sqrt(np.maximum(e2, 0.0)) / qn, z


def ray_ellipsoid_distances(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray,
) -> FloatArray:
    """Smooth distance (m) from lines of sight through the camera centre to each ellipsoid.

    rays: (S, 3) unit directions (camera frame) or (*L, S, 3); centers (*L, K, 3), rotations
    (*L, K, 3, 3), radii (*L, K, 3). Returns (*L, K, S) float64, 0 where the ray meets the ellipsoid:
    the ray's closest approach to the ellipsoid in its unit-sphere frame, minus 1, times the ellipsoid's
    radius in the direction of that closest approach.
    """
    q = ellipsoid_quadrics(centers, rotations, radii)[..., None]  # (14, *L, K, 1)
    gap, z = ray_gap(ray_products(np.moveaxis(rays, -1, 0)[..., None, :]), q)
    # Behind the camera: the centre's distance in the unit-sphere frame (far, and smooth).
    return np.asarray(np.where(z > 0, gap, np.sqrt(np.maximum(q[9], 0.0))))


def ray_ellipsoid_distance(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray,
) -> FloatArray:
    """Distance (m) from each line of sight to the nearest ellipsoid, (*L, S); see
    :func:`ray_ellipsoid_distances` for the shapes and the distance."""
    return np.asarray(ray_ellipsoid_distances(rays, centers, rotations, radii).min(axis=-2))


def nearest_gap(p: FloatArray, q: FloatArray, axis: int = -1) -> FloatArray:
    """Distance to the nearest of each ray's candidate ellipsoids: ray products p (10, ...) and
    quadrics q (14, ...) of the candidates, broadcast; the candidates along ``axis`` of the result."""
    gap, z = ray_gap(p, q)
    return np.asarray(np.where(z > 0, gap, 1e3).min(axis=axis))


def ray_ellipsoid_hits(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray
) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """Nearest intersection of each ray (S, 3) with K ellipsoids (K, 3)/(K, 3, 3)/(K, 3).

    Returns part (S,) int64 (-1 = no hit), depth along the ray (S,) m (inf = no hit), and the hit point in
    that ellipsoid's unit-sphere frame (S, 3) (so the 3-D point is ``c + R diag(r) s``).
    """
    inv_r = 1.0 / radii
    b = np.einsum("kji,kj->ki", rotations, centers) * inv_r
    a = np.matmul(rays, rotations) * inv_r[:, None, :]  # (K, S, 3)
    aa = np.einsum("ksi,ksi->ks", a, a)
    ab = np.einsum("ksi,ki->ks", a, b)
    bb = np.einsum("ki,ki->k", b, b)[:, None]
    disc = ab * ab - aa * (bb - 1.0)
    z = np.where(disc >= 0, (ab - np.sqrt(np.maximum(disc, 0.0))) / aa, np.inf)
    z = np.where(z > 0, z, np.inf)
    k = np.argmin(z, axis=0)
    s_idx = np.arange(rays.shape[0])
    depth = z[k, s_idx]
    hit = np.isfinite(depth)
    local = np.where(hit[:, None], np.where(hit, depth, 0.0)[:, None] * a[k, s_idx] - b[k], 0.0)
    return np.where(hit, k, -1).astype(np.int64), depth, local


def bilinear(img: NDArray[np.float32], uv: FloatArray, index: NDArray[np.intp] | None = None) -> FloatArray:
    """Sample a (H, W) map, or maps (F, H, W) picked per point by ``index`` (broadcast against uv's
    leading dims), at pixels uv (..., 2) bilinearly. Outside the image: the border value plus the
    distance to the image (so a distance map keeps growing). NaN uv reads as the map's maximum."""
    h, w = img.shape[-2:]
    u = uv[..., 0]
    v = uv[..., 1]
    bad = ~(np.isfinite(u) & np.isfinite(v))
    u = np.where(bad, 0.0, u)
    v = np.where(bad, 0.0, v)
    uc = np.clip(u, 0.0, w - 1.001)
    vc = np.clip(v, 0.0, h - 1.001)
    u0 = uc.astype(np.int64)
    v0 = vc.astype(np.int64)
    fu = uc - u0
    fv = vc - v0
    flat = img.reshape(-1)
    base = v0 * w + u0 if index is None else (np.asarray(index) * h + v0) * w + u0
    f00 = flat[base]
    f01 = flat[base + 1]
    f10 = flat[base + w]
    f11 = flat[base + w + 1]
    val = (f00 * (1 - fu) + f01 * fu) * (1 - fv) + (f10 * (1 - fu) + f11 * fu) * fv
    val = val + np.hypot(u - uc, v - vc)
    if bad.any():
        val = np.where(bad, float(img.max()) if img.size else 0.0, val)
    return np.asarray(val, dtype=np.float64)
