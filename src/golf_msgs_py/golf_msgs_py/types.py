"""Plain numpy dataclasses that the suite's messages convert to and from.

No rclpy or message imports here: core code and tests can use these types alone. Every dataclass is
frozen; arrays are coerced to float64 and shape-checked on construction, so a malformed object fails
where it is built rather than where it is published. Stamps are int nanoseconds, lengths metres,
angles radians, image coordinates px (u right, v down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _as_float(name: str, value: object, shape: tuple[int | None, ...]) -> FloatArray:
    """``value`` as a float64 array checked against ``shape`` (None = any length)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _check_stamp(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int (nanoseconds), got {type(value).__name__}")
    if value < 0:
        raise ValueError(f"{name} must be >= 0 ns, got {value}")
    return int(value)


def _names(value: object) -> tuple[str, ...]:
    return tuple(str(n) for n in value)  # type: ignore[attr-defined]  # any iterable; else TypeError


@dataclass(frozen=True, eq=False)
class Keypoints:
    """Named 2-D image points with a confidence each.

    ``uv``: (N, 2) float64 px; ``confidence``: (N,) float64 in [0, 1]. A keypoint that was not found has
    NaN u/v and confidence 0.
    """

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    uv: FloatArray
    confidence: FloatArray

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        names = _names(self.names)
        _set(self, "names", names)
        _set(self, "uv", _as_float("uv", self.uv, (len(names), 2)))
        _set(self, "confidence", _as_float("confidence", self.confidence, (len(names),)))

    def get(self, name: str) -> tuple[FloatArray, float]:
        """(uv (2,) px, confidence) of keypoint ``name``; KeyError naming it if absent."""
        try:
            i = self.names.index(name)
        except ValueError:
            raise KeyError(f"keypoint {name!r} not in {self.names}") from None
        return self.uv[i], float(self.confidence[i])


@dataclass(frozen=True, eq=False)
class NamedScalars:
    """A stamped, named table of floats (model state, residuals, metrics). ``values``: (N,) float64."""

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    values: FloatArray

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        names = _names(self.names)
        _set(self, "names", names)
        _set(self, "values", _as_float("values", self.values, (len(names),)))

    def as_dict(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.values)}


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics, px; principal point (cx, cy) in the u/v convention of the contract."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    frame_id: str

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"focal lengths must be > 0 px, got fx={self.fx}, fy={self.fy}")
        for name in ("fx", "fy", "cx", "cy"):
            _set(self, name, float(getattr(self, name)))
        _set(self, "width", int(self.width))
        _set(self, "height", int(self.height))

    @property
    def K(self) -> FloatArray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class PhaseEvent:
    """A key posture: ``phase`` in contract.PHASES seen in the image stamped ``event_stamp_ns``;
    ``stamp_ns`` is the stamp of the image whose processing detected it."""

    stamp_ns: int
    phase: str
    event_stamp_ns: int

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        _set(self, "event_stamp_ns", _check_stamp("event_stamp_ns", self.event_stamp_ns))
        if not self.phase:
            raise ValueError("phase name must not be empty")


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid pose: ``position`` (3,) float64 m, ``quaternion_xyzw`` (4,) float64 (normalised here)."""

    stamp_ns: int
    frame_id: str
    position: FloatArray
    quaternion_xyzw: FloatArray

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        _set(self, "position", _as_float("position", self.position, (3,)))
        q = _as_float("quaternion_xyzw", self.quaternion_xyzw, (4,))
        n = float(np.linalg.norm(q))
        if not np.isfinite(n) or n < 1e-12:
            raise ValueError(f"quaternion_xyzw must be a finite non-zero quaternion, got {q}")
        _set(self, "quaternion_xyzw", q / n)


@dataclass(frozen=True, eq=False)
class Points3D:
    """Ordered 3-D points (e.g. joints in skeleton order): ``positions`` (N, 3) float64 m and optional
    orientations ``quaternions_xyzw`` (N, 4) float64 (None = identity / not meaningful)."""

    stamp_ns: int
    frame_id: str
    positions: FloatArray
    quaternions_xyzw: FloatArray | None = None

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        pos = _as_float("positions", self.positions, (None, 3))
        _set(self, "positions", pos)
        if self.quaternions_xyzw is not None:
            _set(self, "quaternions_xyzw",
                 _as_float("quaternions_xyzw", self.quaternions_xyzw, (pos.shape[0], 4)))


@dataclass(frozen=True, eq=False)
class JointAngles:
    """Skeleton joint angles: ``names`` as in the URDF, ``positions`` (N,) float64 rad."""

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    positions: FloatArray

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", _check_stamp("stamp_ns", self.stamp_ns))
        names = _names(self.names)
        _set(self, "names", names)
        _set(self, "positions", _as_float("positions", self.positions, (len(names),)))
