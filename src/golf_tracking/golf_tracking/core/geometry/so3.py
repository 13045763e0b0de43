"""Rotations: SO(3) exponential and logarithm (rotation vectors, rad) and unit quaternions (xyzw).

One implementation of each conversion for the whole suite; the tests hold them against
``scipy.spatial.transform.Rotation``. Every function is vectorised over leading axes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from golf_tracking.core.arrays import FloatArray

__all__ = ["exp_so3", "log_so3", "matrix_to_quaternion", "quaternion_to_matrix", "slerp"]


def exp_so3(w: FloatArray) -> FloatArray:
    """Rodrigues: rotation vectors (..., 3) rad -> rotation matrices (..., 3, 3)."""
    w = np.asarray(w, dtype=np.float64)
    th2 = np.sum(w * w, axis=-1)
    th = np.sqrt(th2)
    small = th2 < 1e-12
    ths = np.where(small, 1.0, th)
    # Taylor series near 0 keeps the derivative exact for finite differences around the identity.
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    k = np.zeros(w.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = -z, y
    k[..., 1, 0], k[..., 1, 2] = z, -x
    k[..., 2, 0], k[..., 2, 1] = -y, x
    eye = np.broadcast_to(np.eye(3), k.shape)
    return np.asarray(eye + a[..., None, None] * k + b[..., None, None] * (k @ k))


def log_so3(r: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) -> rotation vectors (..., 3) rad, angle in [0, pi]."""
    r = np.asarray(r, dtype=np.float64)
    tr = np.clip((np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(tr)
    v = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], -1)
    s = np.sin(th)
    out = np.where((s > 1e-6)[..., None], v * (th / np.where(s > 1e-6, 2 * s, 1.0))[..., None], 0.5 * v)
    near_pi = th > np.pi - 1e-3
    if np.any(near_pi):
        # axis from the symmetric part: R + I = 2 n n^T at theta = pi
        rr = r[near_pi]
        m = (rr + np.eye(3)) / 2.0
        i = np.argmax(np.diagonal(m, axis1=-2, axis2=-1), axis=-1)
        n = m[np.arange(len(i)), :, i] / np.sqrt(np.maximum(m[np.arange(len(i)), i, i], 1e-12))[:, None]
        sign = np.sign(np.sum(n * v[near_pi], axis=-1))
        sign[sign == 0] = 1.0
        out[near_pi] = n * (th[near_pi] * sign)[:, None]
    return np.asarray(out)


def matrix_to_quaternion(r: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) xyzw, sign-normalised to w >= 0."""
    q = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat()
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)
    return np.asarray(q.reshape(r.shape[:-2] + (4,)))


def quaternion_to_matrix(q: FloatArray) -> FloatArray:
    """Unit quaternions (..., 4) xyzw -> rotation matrices (..., 3, 3)."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def slerp(q0: FloatArray, q1: FloatArray, a: FloatArray) -> FloatArray:
    """Shortest-arc slerp of unit quaternions (..., 4) xyzw with weights ``a`` in [0, 1] of shape (..., 1)
    (or broadcastable to it: the last axis is the quaternion's)."""
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-9
    ss = np.where(small, 1.0, s)
    w0 = np.where(small, 1.0 - a, np.sin((1.0 - a) * theta) / ss)
    w1 = np.where(small, a, np.sin(a * theta) / ss)
    q = w0 * q0 + w1 * q1
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True))
