"""Time normalisation of swings: piecewise-linear warp between the key postures and resampling.

A swing's frames between address and finish are mapped to normalised time ``mu`` in [0, 1] so that its
four key postures land at fixed normalised times ``key_times`` (address 0, finish 1), linearly in between;
the motion is then resampled at ``N`` equally spaced ``mu`` (rotations by quaternion slerp, positions
linearly).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.keyposes import KeyPostures
from golf_tracking.core.mocap.skeleton import MotionClip
from golf_tracking.core.model.errors import ModelError

__all__ = [
    "check_key_times",
    "frames_at",
    "mean_key_times",
    "mu_of_frames",
    "normalised_clip",
    "resample_positions",
    "resample_rotations",
]


def mean_key_times(keys: Sequence[KeyPostures]) -> FloatArray:
    """(4,) normalised key times: each posture's mean fraction of the address->finish duration."""
    if not keys:
        raise ModelError("mean_key_times needs at least one swing")
    k = np.array([kp.as_array() for kp in keys], dtype=np.float64)
    frac = (k - k[:, :1]) / (k[:, 3:] - k[:, :1])
    out = frac.mean(axis=0)
    out[0], out[3] = 0.0, 1.0
    return np.asarray(out)


def check_key_times(key_times: FloatArray) -> FloatArray:
    kt = np.asarray(key_times, dtype=np.float64)
    if kt.shape != (4,) or kt[0] != 0.0 or kt[3] != 1.0 or not np.all(np.diff(kt) > 0):
        raise ModelError(f"key_times must be (4,) increasing from 0 to 1, got {kt}")
    return kt


def frames_at(keys: KeyPostures, key_times: FloatArray, mu: FloatArray) -> FloatArray:
    """Fractional frame indices (...,) of normalised times ``mu`` (...,) for a swing with ``keys``."""
    kt = check_key_times(key_times)
    return np.asarray(np.interp(np.asarray(mu, dtype=np.float64), kt, keys.as_array().astype(np.float64)))


def mu_of_frames(keys: KeyPostures, key_times: FloatArray, frames: FloatArray) -> FloatArray:
    """Inverse warp: normalised time (...,) of fractional frames (...,) (clamped to [0, 1])."""
    kt = check_key_times(key_times)
    return np.asarray(np.interp(np.asarray(frames, dtype=np.float64), keys.as_array().astype(np.float64), kt))


def resample_rotations(rotations: FloatArray, t: FloatArray) -> FloatArray:
    """Slerp (F, ..., 3, 3) rotations at fractional frames t (N,) -> (N, ..., 3, 3)."""
    r = np.asarray(rotations, dtype=np.float64)
    f = r.shape[0]
    inner = r.shape[1:-2]
    flat = r.reshape(f, -1, 3, 3)
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, f - 1)
    out = np.empty((tt.shape[0], flat.shape[1], 3, 3))
    times = np.arange(f, dtype=np.float64)
    for k in range(flat.shape[1]):
        out[:, k] = Slerp(times, Rotation.from_matrix(flat[:, k]))(tt).as_matrix()
    return out.reshape(tt.shape[0], *inner, 3, 3)


def resample_positions(positions: FloatArray, t: FloatArray) -> FloatArray:
    """Linear interpolation of (F, ..., 3) at fractional frames t (N,) -> (N, ..., 3)."""
    p = np.asarray(positions, dtype=np.float64)
    f = p.shape[0]
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, f - 1)
    i0 = np.minimum(np.floor(tt).astype(np.int64), max(f - 2, 0))
    w = (tt - i0).reshape(-1, *([1] * (p.ndim - 1)))
    i1 = np.minimum(i0 + 1, f - 1)
    return np.asarray((1.0 - w) * p[i0] + w * p[i1])


def normalised_clip(clip: MotionClip, keys: KeyPostures, key_times: FloatArray, n: int = 200) -> MotionClip:
    """The clip resampled at ``n`` equally spaced normalised times in [0, 1]; ``frame_rate`` of the
    result is ``n - 1`` samples per unit mu."""
    if n < 2:
        raise ModelError(f"n must be >= 2, got {n}")
    if keys.finish >= clip.num_frames:
        raise ModelError(f"{clip.source}: finish frame {keys.finish} beyond the clip ({clip.num_frames})")
    mu = np.linspace(0.0, 1.0, n)
    t = frames_at(keys, key_times, mu)
    club = None if clip.club is None else resample_positions(clip.club, t)
    return MotionClip(
        clip.skeleton,
        resample_positions(clip.root_positions, t),
        resample_rotations(clip.root_rotations, t),
        resample_rotations(clip.joint_rotations, t),
        float(n - 1),
        clip.source,
        clip.handedness,
        club,
        clip.fit_residual_mm,
    )
