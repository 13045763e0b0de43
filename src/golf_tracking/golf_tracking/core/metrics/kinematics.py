"""Golfer axes, body lines and their angular speeds from a 3-D joint trajectory (numpy only).

Everything here works in the frame the joints come in (the suite publishes ``camera_optical``, metres)
and needs one extra direction, ``up`` (unit, pointing away from the ground in that frame): the fitter
assumes a level camera, so for the suite's joints it is ``CAMERA_UP`` = camera -y. The golfer's other
axes come from the address pose:

* ``target``: horizontal (normal to ``up``) unit vector from the trail ankle to the lead ankle at
  address, i.e. along the stance line toward the target. Lead / trail sides follow the handedness
  (a right-handed golfer's lead side is the left one, a left-handed golfer's the right one).
* ``facing``: horizontal unit vector normal to ``target``, from the golfer toward the ball. With the
  contract's ``golfer`` frame (x toward the target, z up) a right-hander faces -y: ``facing = target x up``;
  a left-hander is the mirror image: ``facing = up x target``.

Angles are degrees, times seconds, angular speeds degrees per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import FloatArray, IntArray
from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.mocap.skeleton import JOINT_INDEX

__all__ = [
    "CAMERA_UP", "HANDEDNESS", "GolferAxes", "direction_speeds_deg", "golfer_axes", "joint", "lead_side",
    "line_of", "plane_inclination_deg", "rates", "seconds_of", "signed_angles_deg", "trail_side",
    "unwrap_deg",
]

#: ``up`` in the camera optical frame (y down) of a level camera.
CAMERA_UP: tuple[float, float, float] = (0.0, -1.0, 0.0)
HANDEDNESS: tuple[str, ...] = ("right", "left")


def lead_side(handedness: str) -> str:
    """'left' for a right-handed golfer, 'right' for a left-handed one; MetricsError otherwise."""
    if handedness not in HANDEDNESS:
        raise MetricsError(f"handedness must be one of {HANDEDNESS}, got {handedness!r}")
    return "left" if handedness == "right" else "right"


def trail_side(handedness: str) -> str:
    """The side opposite :func:`lead_side`."""
    return "right" if lead_side(handedness) == "left" else "left"


def joint(side: str, part: str) -> int:
    """Index of ``{side}_{part}`` (e.g. ``joint('left', 'ankle')``) in the skeleton joint order."""
    return JOINT_INDEX[f"{side}_{part}"]


def _unit(v: FloatArray) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 and np.isfinite(n) else np.full(3, np.nan)


@dataclass(frozen=True)
class GolferAxes:
    """Orthonormal golfer axes expressed in the joints' frame: each (3,) float64 unit vector, NaN when the
    address pose does not define them (missing or coincident ankles)."""

    up: FloatArray
    target: FloatArray
    facing: FloatArray

    @property
    def valid(self) -> bool:
        return bool(np.isfinite(self.target).all() and np.isfinite(self.facing).all())

    def coordinates(self, points: FloatArray) -> FloatArray:
        """(..., 3) points or displacements -> (..., 3) components along (target, facing, up)."""
        return np.asarray(points, dtype=np.float64) @ np.stack([self.target, self.facing, self.up], axis=1)


def golfer_axes(address: FloatArray, handedness: str = "right",
                up: FloatArray | tuple[float, float, float] = CAMERA_UP) -> GolferAxes:
    """The golfer axes (see the module docstring) from the (J, 3) address pose, m."""
    u = _unit(np.asarray(up, dtype=np.float64))
    pose = np.asarray(address, dtype=np.float64)
    line = pose[joint(lead_side(handedness), "ankle")] - pose[joint(trail_side(handedness), "ankle")]
    target = _unit(line - (line @ u) * u)
    facing = np.cross(target, u) if handedness == "right" else np.cross(u, target)
    return GolferAxes(u, target, _unit(facing))


def line_of(joints: FloatArray, a: int, b: int) -> FloatArray:
    """(..., 3) vector from joint a to joint b of (..., J, 3) joints."""
    return joints[..., b, :] - joints[..., a, :]


def signed_angles_deg(u: FloatArray, v: FloatArray, axis: FloatArray) -> FloatArray:
    """(...,) angle from u to v about ``axis`` (right-handed, degrees in (-180, 180]) after projecting
    both on the plane normal to the axis; u, v, axis broadcast as (..., 3). NaN where a projection
    vanishes."""
    n = np.asarray(axis, dtype=np.float64)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    pu = u - np.sum(u * n, axis=-1, keepdims=True) * n
    pv = v - np.sum(v * n, axis=-1, keepdims=True) * n
    ok = (np.linalg.norm(pu, axis=-1) > 1e-9) & (np.linalg.norm(pv, axis=-1) > 1e-9)
    out = np.degrees(np.arctan2(np.sum(np.cross(pu, pv) * n, axis=-1), np.sum(pu * pv, axis=-1)))
    return np.where(ok, out, np.nan)


def unwrap_deg(angles: FloatArray) -> FloatArray:
    """(T,) degrees made continuous over frames (NaN frames kept NaN, skipped by the unwrapping)."""
    out = np.array(angles, dtype=np.float64)
    ok = np.isfinite(out)
    out[ok] = np.degrees(np.unwrap(np.radians(out[ok])))
    return out


def seconds_of(stamps_ns: IntArray) -> FloatArray:
    """(T,) float64 s since the first stamp, from (T,) int ns."""
    s = np.asarray(stamps_ns, dtype=np.int64)
    return np.asarray((s - int(s[0])) * 1e-9 if s.size else np.zeros(0), dtype=np.float64)


def rates(stamps_ns: IntArray, values: FloatArray) -> FloatArray:
    """(T, ...) time derivative per second of (T, ...) values: central differences over the stamps,
    one-sided at the ends; NaN at NaN frames (and next to them); all NaN below two frames."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) < 2:
        return np.full(v.shape, np.nan)
    d = np.gradient(v, seconds_of(stamps_ns), axis=0)
    d[~np.isfinite(v)] = np.nan
    return d


def direction_speeds_deg(stamps_ns: IntArray, vectors: FloatArray) -> FloatArray:
    """(T,) deg/s: angular speed of the direction of (T, 3) vectors, |d x d'| / |d|^2."""
    v = np.asarray(vectors, dtype=np.float64)
    dv = rates(stamps_ns, v)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.linalg.norm(np.cross(v, dv), axis=-1) / np.sum(v * v, axis=-1)
    return np.degrees(np.where(np.isfinite(w), w, np.nan))


def plane_inclination_deg(points: FloatArray, up: FloatArray) -> float:
    """Angle (deg, 0..90) between the ground (normal ``up``) and the least-squares plane through the
    finite rows of (N, 3) points; NaN below three points or when they are (nearly) collinear."""
    p = np.asarray(points, dtype=np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 3:
        return float("nan")
    _, sv, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=False)
    if sv[1] < 1e-6 * max(sv[0], 1e-12):
        return float("nan")
    n = vt[2]
    return float(np.degrees(np.arccos(min(1.0, abs(float(n @ _unit(np.asarray(up, dtype=np.float64))))))))
