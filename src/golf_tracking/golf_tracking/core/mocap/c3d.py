"""C3D marker reader (pinned ``c3d`` PyPI package) -> labelled trajectories in metres, z up, gaps NaN."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.errors import MocapError

__all__ = ["Y_UP_TO_Z_UP", "MarkerTrajectories", "read_c3d"]

#: Y-up lab axes (x, y, z) -> z-up (x, -z, y): a proper rotation.
Y_UP_TO_Z_UP: FloatArray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}


@dataclass(frozen=True, eq=False)
class MarkerTrajectories:
    """Labelled markers.

    labels: (M,) marker names (stripped); positions: (F, M, 3) float64 metres, z up, NaN where the
    marker is missing; frame_rate: Hz; source: file path.
    """

    labels: tuple[str, ...]
    positions: FloatArray
    frame_rate: float
    source: str = ""

    @property
    def num_frames(self) -> int:
        return int(self.positions.shape[0])

    def index(self, label: str) -> int:
        try:
            return self.labels.index(label)
        except ValueError:
            raise KeyError(f"marker {label!r} not in {self.source!r}") from None

    def marker(self, label: str) -> FloatArray:
        """(F, 3) trajectory of one marker."""
        return np.asarray(self.positions[:, self.index(label)])


def _detect_up(pos: FloatArray) -> str:
    """'y' or 'z': the axis along which the markers spread least from a floor at ~0 upward."""
    med = np.nanmedian(pos, axis=0)  # (M, 3)
    lo = np.nanmin(med, axis=0)
    spread = np.nanmax(med, axis=0) - lo
    # the up axis has its minimum near 0 (floor) and a spread about the body height
    score = [abs(lo[k]) + abs(spread[k] - 1.7) for k in range(3)]
    return "y" if score[1] < score[2] else "z"


def read_c3d(path: str | Path, up: str = "auto") -> MarkerTrajectories:
    """Read a C3D file's 3-D points.

    up: the file's vertical axis, "y", "z" or "auto" (by the data: the POINT:X_SCREEN parameters of some
    exporters are wrong). Output is z up. Missing samples (negative residual, or all-zero coordinates)
    become NaN. Raises MocapError for unreadable files or unknown units.
    """
    import c3d  # pinned reader; imported here so core stays importable without it

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"C3D file not found: {p}")
    try:
        with p.open("rb") as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reader = c3d.Reader(fh)
            labels = tuple(str(s).strip() for s in reader.point_labels)
            rate = float(reader.point_rate)
            try:
                units = reader.get("POINT:UNITS").string_value.strip().lower()
            except (AttributeError, KeyError):
                units = "mm"
            frames = [pts[:, :4].copy() for _, pts, _ in reader.read_frames()]
    except (ValueError, IndexError, OSError, AssertionError) as e:
        raise MocapError(f"{p}: not a readable C3D file ({e})") from None
    if units not in _UNITS:
        raise MocapError(f"{p}: unknown POINT:UNITS {units!r}")
    if not frames:
        raise MocapError(f"{p}: no frames")
    raw = np.asarray(frames, dtype=np.float64)  # (F, M, 4): x y z residual
    pos = raw[..., :3] * _UNITS[units]
    missing = (raw[..., 3] < 0) | np.all(raw[..., :3] == 0.0, axis=-1)
    pos[missing] = np.nan
    if up == "auto":
        up = _detect_up(pos)
    if up == "y":
        pos = pos @ Y_UP_TO_Z_UP.T
    elif up != "z":
        raise MocapError(f"up must be 'y', 'z' or 'auto', got {up!r}")
    return MarkerTrajectories(labels[: pos.shape[1]], pos, rate, str(p))
