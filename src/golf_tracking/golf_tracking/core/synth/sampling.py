"""Resampling of a mocap clip at video times: root position linearly, rotations by quaternion slerp
(:class:`ClipSampler`), and the gap filling of a measured club track. Times in s from the clip's first
frame, positions m, rotations (3, 3)."""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.so3 import matrix_to_quaternion, quaternion_to_matrix, slerp
from golf_tracking.core.mocap.skeleton import MotionClip

__all__ = ["ClipSampler", "fill_gaps", "sample_clip"]


def fill_gaps(track: FloatArray) -> FloatArray | None:
    """(F, ...) trajectory with NaN samples filled by linear interpolation over time (constant at the
    ends); None when a coordinate is never observed."""
    x = np.asarray(track, dtype=np.float64).reshape(track.shape[0], -1).copy()
    t = np.arange(x.shape[0], dtype=np.float64)
    for c in range(x.shape[1]):
        ok = np.isfinite(x[:, c])
        if not ok.any():
            return None
        if not ok.all():
            x[~ok, c] = np.interp(t[~ok], t[ok], x[ok, c])
    return x.reshape(track.shape)


class ClipSampler:
    """Pose of a clip at arbitrary times (s from its first frame, clamped to the clip): root position
    linearly, root and joint rotations by quaternion slerp between the two nearest mocap frames.
    The clip's rotations are converted to quaternions once."""

    def __init__(self, clip: MotionClip) -> None:
        self.clip = clip
        self._root_q = matrix_to_quaternion(clip.root_rotations)  # (F, 4)
        self._joint_q = matrix_to_quaternion(clip.joint_rotations)  # (F, J, 4)

    def __call__(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Root positions (N, 3) m, root rotations (N, 3, 3), joint rotations (N, J, 3, 3)."""
        clip = self.clip
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        f = np.clip(t * clip.frame_rate, 0.0, clip.num_frames - 1.0)
        i0 = np.minimum(np.floor(f).astype(np.int64), max(clip.num_frames - 2, 0))
        i1 = np.minimum(i0 + 1, clip.num_frames - 1)
        a = (f - i0)[:, None]
        pos = clip.root_positions[i0] * (1 - a) + clip.root_positions[i1] * a
        root = quaternion_to_matrix(slerp(self._root_q[i0], self._root_q[i1], a))
        joints = quaternion_to_matrix(slerp(self._joint_q[i0], self._joint_q[i1], a[:, :, None]))
        return pos, root, joints


def sample_clip(clip: MotionClip, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pose at arbitrary times (s from the clip's first frame; clamped): see :class:`ClipSampler`."""
    return ClipSampler(clip)(times)
