"""Pinhole camera: intrinsics, world <-> camera extrinsics and the standard golf views.

Conventions (see docs/ARCHITECTURE.md, "Camera and synthetic scenes"):

* ``camera_optical`` frame: x right, y down, z forward (along the optical axis), metres.
* ``golfer`` world frame (REP-103): x toward the target, y away from the face-on camera, z up, metres,
  origin on the ground between the feet at address. A right-handed golfer at address faces -y.
* Pixels ``(u, v)``: u right, v down, origin at the *centre* of the top-left pixel, so a centred
  principal point is ``((W - 1) / 2, (H - 1) / 2)``.
* Extrinsics map world to camera: ``p_cam = R @ p_world + t``. ``R`` rows are the camera axes
  expressed in world coordinates; the camera centre in the world is ``-R.T @ t``.
* View azimuth (degrees, about world +z): 0 = face-on (camera at -y, looking at the golfer's chest);
  90 = down-the-line (camera at -x, behind the golfer, looking along the target line toward +x).
  In general the camera sits at ``target + d * (-sin az, -cos az, 0) + height``.
* Tilt (degrees): pitch of the optical axis above the horizontal (positive = looking up, negative =
  looking down); by default the axis goes through the target point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.errors import GeometryError

__all__ = [
    "MIN_DEPTH",
    "VIEW_AZIMUTHS",
    "CameraPose",
    "PinholeCamera",
    "look_at",
    "median_placement",
    "placement_of",
    "standard_view",
    "view_azimuth",
]

#: Camera depth below which a point counts as behind the camera (m).
MIN_DEPTH = 1e-6

#: Named standard views -> azimuth in degrees (see the module docstring).
VIEW_AZIMUTHS: dict[str, float] = {"face-on": 0.0, "down-the-line": 90.0}


@dataclass(frozen=True)
class PinholeCamera:
    """Ideal pinhole intrinsics (no distortion), pixels.

    ``fx, fy`` focal lengths (px), ``cx, cy`` principal point (px, pixel-centre origin),
    ``width, height`` image size (px).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0 and math.isfinite(self.fx) and math.isfinite(self.fy)):
            raise GeometryError(f"focal lengths must be positive and finite, got fx={self.fx}, fy={self.fy}")
        if (
            int(self.width) != self.width
            or int(self.height) != self.height
            or self.width < 1
            or self.height < 1
        ):
            raise GeometryError(f"image size must be positive integers, got {self.width}x{self.height}")
        if not (math.isfinite(self.cx) and math.isfinite(self.cy)):
            raise GeometryError(f"principal point must be finite, got ({self.cx}, {self.cy})")

    @classmethod
    def centered(cls, width: int, height: int, focal: float) -> PinholeCamera:
        """Square pixels, principal point at the image centre."""
        return cls(float(focal), float(focal), (width - 1) / 2.0, (height - 1) / 2.0, int(width), int(height))

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> PinholeCamera:
        """Centred camera with the given horizontal field of view (degrees)."""
        if not 0.0 < hfov_deg < 180.0:
            raise GeometryError(f"horizontal field of view must be in (0, 180) degrees, got {hfov_deg}")
        return cls.centered(width, height, (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0))

    @property
    def K(self) -> FloatArray:
        """(3, 3) float64 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) px."""
        return int(self.width), int(self.height)

    def scaled_focal(self, factor: float) -> PinholeCamera:
        """Same camera with both focal lengths multiplied by ``factor`` (a wrong focal guess)."""
        return PinholeCamera(self.fx * factor, self.fy * factor, self.cx, self.cy, self.width, self.height)

    def project(self, points_cam: ArrayLike) -> FloatArray:
        """Project camera-frame points (..., 3) m to pixels (..., 2) px.

        Points at or behind the camera plane give NaN; use :meth:`project_with_depth` for the mask.
        """
        uv, _, valid = self.project_with_depth(points_cam)
        return np.where(valid[..., None], uv, np.nan)

    def project_with_depth(self, points_cam: ArrayLike) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Project (..., 3) camera-frame points: returns uv (..., 2) px, depth z (...,) m, and
        valid (...,) bool (in front of the camera; uv is finite only there)."""
        p = np.asarray(points_cam, dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise GeometryError(f"points must have shape (..., 3), got {p.shape}")
        z = p[..., 2]
        valid = z > MIN_DEPTH
        zs = np.where(valid, z, 1.0)
        uv = np.empty(p.shape[:-1] + (2,))
        uv[..., 0] = self.fx * p[..., 0] / zs + self.cx
        uv[..., 1] = self.fy * p[..., 1] / zs + self.cy
        uv[~valid] = np.nan
        return uv, z, valid

    def in_image(self, uv: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """(...,) bool: pixel inside the image (pixel-centre convention), shrunk by ``margin`` px."""
        q = np.asarray(uv, dtype=np.float64)
        u, v = q[..., 0], q[..., 1]
        lo = -0.5 + margin
        with np.errstate(invalid="ignore"):
            return (u >= lo) & (v >= lo) & (u < self.width - 0.5 - margin) & (v < self.height - 0.5 - margin)

    def rays(self, uv: ArrayLike) -> FloatArray:
        """Unit line-of-sight directions (..., 3) in the camera frame through pixels (..., 2)."""
        q = np.asarray(uv, dtype=np.float64)
        if q.shape[-1:] != (2,):
            raise GeometryError(f"pixels must have shape (..., 2), got {q.shape}")
        d = np.empty(q.shape[:-1] + (3,))
        d[..., 0] = (q[..., 0] - self.cx) / self.fx
        d[..., 1] = (q[..., 1] - self.cy) / self.fy
        d[..., 2] = 1.0
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def backproject(self, uv: ArrayLike, depth: ArrayLike) -> FloatArray:
        """Camera-frame points (..., 3) m at camera depth z = ``depth`` (...,) m behind pixels (..., 2)."""
        q = np.asarray(uv, dtype=np.float64)
        z = np.asarray(depth, dtype=np.float64)
        out = np.empty(np.broadcast_shapes(q.shape[:-1], z.shape) + (3,))
        out[..., 0] = (q[..., 0] - self.cx) / self.fx * z
        out[..., 1] = (q[..., 1] - self.cy) / self.fy * z
        out[..., 2] = z
        return out

    def pixel_grid(self) -> FloatArray:
        """(H, W, 2) float64 pixel-centre coordinates (u, v)."""
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        return np.stack([u, v], axis=-1)


@dataclass(frozen=True, eq=False)
class CameraPose:
    """World (``golfer``) -> ``camera_optical`` extrinsics: ``p_cam = rotation @ p_world + translation``.

    ``rotation`` (3, 3) float64 orthonormal, det +1; ``translation`` (3,) float64 m.
    """

    rotation: FloatArray
    translation: FloatArray

    def __post_init__(self) -> None:
        r = np.array(self.rotation, dtype=np.float64)
        t = np.array(self.translation, dtype=np.float64).reshape(-1)
        if r.shape != (3, 3) or t.shape != (3,):
            raise GeometryError(f"rotation must be (3, 3) and translation (3,), got {r.shape}, {t.shape}")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise GeometryError("rotation must be a proper orthonormal matrix")
        r.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "translation", t)

    @property
    def center(self) -> FloatArray:
        """(3,) camera centre in the world frame, m."""
        return -self.rotation.T @ self.translation

    @property
    def matrix(self) -> FloatArray:
        """(4, 4) homogeneous world -> camera transform."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation
        return m

    def world_to_camera(self, points_world: ArrayLike) -> FloatArray:
        """Points (..., 3) world m -> (..., 3) camera m."""
        p = np.asarray(points_world, dtype=np.float64)
        return p @ self.rotation.T + self.translation

    def camera_to_world(self, points_cam: ArrayLike) -> FloatArray:
        """Points (..., 3) camera m -> (..., 3) world m."""
        p = np.asarray(points_cam, dtype=np.float64)
        return (p - self.translation) @ self.rotation

    def rotate_to_camera(self, rotations_world: ArrayLike) -> FloatArray:
        """Orientations (..., 3, 3) (body -> world) -> (..., 3, 3) (body -> camera)."""
        return np.einsum("ij,...jk->...ik", self.rotation, np.asarray(rotations_world, dtype=np.float64))

    def inverse(self) -> CameraPose:
        """Camera -> world as a CameraPose (p_world = R.T p_cam - R.T t)."""
        return CameraPose(self.rotation.T, -self.rotation.T @ self.translation)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> CameraPose:
    """Camera at ``eye`` (world, m) with its optical axis through ``target``, image 'up' along ``up``.

    Raises ValueError when eye == target or the view direction is parallel to ``up``.
    """
    e = np.asarray(eye, dtype=np.float64)
    g = np.asarray(target, dtype=np.float64)
    u = np.asarray(up, dtype=np.float64)
    fwd = g - e
    n = np.linalg.norm(fwd)
    if not n > 1e-9:
        raise GeometryError("look_at: eye and target coincide")
    z = fwd / n
    x = np.cross(z, u)
    nx = np.linalg.norm(x)
    if not nx > 1e-9:
        raise GeometryError("look_at: view direction is parallel to the up vector")
    x /= nx
    y = np.cross(z, x)  # image down
    r = np.stack([x, y, z])
    return CameraPose(r, -r @ e)


def view_azimuth(view: str | float) -> float:
    """Azimuth in degrees for a view name ('face-on', 'down-the-line') or a number."""
    if isinstance(view, str):
        try:
            return VIEW_AZIMUTHS[view]
        except KeyError:
            raise GeometryError(
                f"unknown view {view!r}; expected one of {sorted(VIEW_AZIMUTHS)} or an azimuth"
            ) from None
    az = float(view)
    if not math.isfinite(az):
        raise GeometryError(f"azimuth must be finite, got {view}")
    return az


def standard_view(
    view: str | float = "face-on",
    distance: float = 3.5,
    height: float = 1.0,
    target: ArrayLike = (0.0, 0.0, 0.95),
    tilt_deg: float | None = None,
) -> CameraPose:
    """Camera pose for a standard golf view.

    ``view``: 'face-on', 'down-the-line' or an azimuth in degrees (module docstring);
    ``distance``: horizontal distance from the target point (m); ``height``: camera height above the
    ground (m); ``target``: world point the optical axis goes through (default: about the golfer's hips).
    ``tilt_deg``: pitch of the optical axis above the horizontal, degrees in (-90, 90) (positive = up);
    given, the axis is aimed horizontally at the target's vertical and then pitched, so it no longer
    goes through the target unless the tilt matches its elevation. The image is never rolled.
    """
    az = math.radians(view_azimuth(view))
    if not distance > 0:
        raise GeometryError(f"camera distance must be positive, got {distance}")
    g = np.asarray(target, dtype=np.float64)
    eye = np.array([g[0] - distance * math.sin(az), g[1] - distance * math.cos(az), height])
    if tilt_deg is None:
        return look_at(eye, g)
    if not (math.isfinite(tilt_deg) and -90.0 < tilt_deg < 90.0):
        raise GeometryError(f"tilt must be in (-90, 90) degrees, got {tilt_deg}")
    pitch = math.radians(tilt_deg)
    fwd = np.array([math.sin(az) * math.cos(pitch), math.cos(az) * math.cos(pitch), math.sin(pitch)])
    return look_at(eye, eye + fwd)


def placement_of(pose: CameraPose, target: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[float, float, float, float]:
    """Where a camera stands relative to the golfer, the inverse of :func:`standard_view`:
    (azimuth deg in [0, 360) of the camera around the target, camera height above the ground m, tilt deg
    (pitch of the optical axis above the horizontal), horizontal distance m from the target).

    ``pose`` maps the ``golfer`` world (z up) to ``camera_optical``; ``target`` (3,) world m (only its
    x, y matter). The azimuth comes from the camera centre's direction from the target (0 = face-on,
    90 = down-the-line), so it is defined even for a camera that looks past the golfer.
    """
    c = pose.center
    g = np.asarray(target, dtype=np.float64)
    dx, dy = float(c[0] - g[0]), float(c[1] - g[1])
    az = math.degrees(math.atan2(-dx, -dy)) % 360.0
    axis = pose.rotation[2]  # optical axis in world coordinates
    tilt = math.degrees(math.asin(float(np.clip(axis[2], -1.0, 1.0))))
    return az, float(c[2]), tilt, math.hypot(dx, dy)


def median_placement(placements: ArrayLike) -> tuple[float, float, float, float] | None:
    """The median of per-frame placements (N, 4) (azimuth deg, height m, tilt deg, distance m, as
    :func:`placement_of` gives them; rows with a NaN are skipped): the azimuth's median is taken on the
    circle (unwrapped around the circular mean), so 359 and 1 give 0, not 180. None without a finite row."""
    p = np.asarray(placements, dtype=np.float64).reshape(-1, 4)
    p = p[np.isfinite(p).all(axis=1)]
    if p.shape[0] == 0:
        return None
    az = np.radians(p[:, 0])
    mean = math.atan2(float(np.sin(az).sum()), float(np.cos(az).sum()))
    rel = (az - mean + np.pi) % (2 * np.pi) - np.pi
    azimuth = math.degrees(mean + float(np.median(rel))) % 360.0
    h, t, d = np.median(p[:, 1:], axis=0)
    return azimuth, float(h), float(t), float(d)
