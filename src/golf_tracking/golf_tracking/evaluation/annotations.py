"""A run on a real clip against hand annotations (``golf-swing eval DIR --annotations ...``).

Inputs (frame indices from 0 in decode order; pixels of the original video frame, x right, y down):

* ``CLIP.phases.json``: ``{"address"|"top"|"impact"|"finish": {"frame": F, "tol": T}, ...}``; ``tol`` is
  the accepted absolute error in frames; other keys (fps, frames, note, video) are ignored.
* ``CLIP.points.json`` (optional): ``{"tol_px": P, "frames": {"F": {"head": [x, y], "hands": [x, y]}}}``.
* The run's ``swing.json``: ``phases[event].frame``, ``per_frame[i].hands_px`` and
  ``per_frame[i].joints_px["head"]`` (pixels of the ingested frames), mapped back to the original frame
  through the ingest's frame map (:class:`golf_tracking.core.video.FrameMap`; identity when there is
  none).

Metrics (flat keys; NaN, printed as null, when the run has no estimate):

* ``phase_err_frames_<event>``: |detected - annotated| frames, for each annotated event;
* ``phases_within_tol``: fraction of annotated events detected within their ``tol`` (an undetected
  event is a miss);
* ``head_err_px_<F>``, ``hands_err_px_<F>``: distance between estimate and annotation at frame F, px of
  the original frame;
* ``points_within_tol``: fraction of annotated points (head and hands of every frame) estimated within
  ``tol_px`` (a missing estimate is a miss).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from golf_tracking.core.video import FRAME_MAP_FILE, FrameMap

__all__ = [
    "FRAME_MAP_FILE",
    "PHASE_EVENTS",
    "POINT_NAMES",
    "AnnotationError",
    "PhaseAnnotation",
    "PointAnnotations",
    "evaluate_annotations",
    "evaluate_run",
    "load_frame_map",
    "load_phases",
    "load_points",
    "phase_metrics",
    "point_metrics",
]

PHASE_EVENTS: tuple[str, ...] = ("address", "top", "impact", "finish")
POINT_NAMES: tuple[str, ...] = ("head", "hands")


class AnnotationError(ValueError):
    """An annotation, swing.json or frame-map file is missing or malformed (message says which)."""


@dataclass(frozen=True)
class PhaseAnnotation:
    """One annotated event: ``frame`` (0-based, decode order) and ``tol`` (accepted |error|, frames)."""

    frame: int
    tol: int


@dataclass(frozen=True)
class PointAnnotations:
    """``tol_px`` and {frame: {"head" | "hands": (2,) float64 px of the original frame}}."""

    tol_px: float
    frames: dict[int, dict[str, np.ndarray]]


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise AnnotationError(f"{what} {path} does not exist") from None
    except (OSError, ValueError) as exc:
        raise AnnotationError(f"{what} {path} cannot be read: {exc}") from None


def load_phases(path: Path) -> dict[str, PhaseAnnotation]:
    """The annotated events of a ``.phases.json`` file (at least one of :data:`PHASE_EVENTS`)."""
    data = _read_json(path, "phase annotations")
    out: dict[str, PhaseAnnotation] = {}
    try:
        for ev in PHASE_EVENTS:
            if ev in data:
                frame, tol = data[ev]["frame"], data[ev].get("tol", 0)
                if not (isinstance(frame, int) and isinstance(tol, int)) or frame < 0 or tol < 0:
                    raise ValueError(f"{ev}: frame and tol must be integers >= 0")
                out[ev] = PhaseAnnotation(frame, tol)
    except (TypeError, KeyError, ValueError, AttributeError) as exc:
        raise AnnotationError(f"phase annotations {path} are malformed: {exc}") from None
    if not out:
        raise AnnotationError(f"phase annotations {path} annotate none of {PHASE_EVENTS}")
    return out


def load_points(path: Path) -> PointAnnotations:
    """The annotated 2-D points of a ``.points.json`` file."""
    data = _read_json(path, "point annotations")
    try:
        tol = float(data["tol_px"])
        frames: dict[int, dict[str, np.ndarray]] = {}
        for key, pts in data["frames"].items():
            frame = int(key)
            frames[frame] = {}
            for name, xy in pts.items():
                p = np.asarray(xy, dtype=np.float64)
                if name in POINT_NAMES:
                    if p.shape != (2,) or not np.all(np.isfinite(p)):
                        raise ValueError(f"frame {key} {name}: expected [x, y]")
                    frames[frame][name] = p
        if not (tol > 0) or not frames:
            raise ValueError("needs tol_px > 0 and at least one frame")
    except (TypeError, KeyError, ValueError, AttributeError) as exc:
        raise AnnotationError(f"point annotations {path} are malformed: {exc}") from None
    return PointAnnotations(tol, frames)


def load_frame_map(path: Path) -> FrameMap | None:
    """The frame map of a run or bag directory (its :data:`FRAME_MAP_FILE`) or of that file itself;
    None when a directory has none."""
    path = Path(path)
    if path.is_dir():
        path = path / FRAME_MAP_FILE
        if not path.is_file():
            return None
    data = _read_json(path, "frame map")
    try:
        return FrameMap.from_json(data["frame_map"] if "frame_map" in data else data)
    except (TypeError, ValueError) as exc:
        raise AnnotationError(f"frame map {path}: {exc}") from None


def phase_metrics(detected: Mapping[str, int], truth: Mapping[str, PhaseAnnotation]) -> dict[str, float]:
    """``phase_err_frames_<event>`` and ``phases_within_tol`` of detected {event: frame}."""
    out: dict[str, float] = {}
    hits = 0
    for ev, ann in truth.items():
        err = abs(detected[ev] - ann.frame) if ev in detected else math.nan
        out[f"phase_err_frames_{ev}"] = float(err)
        hits += int(err <= ann.tol)  # NaN compares False: a miss
    out["phases_within_tol"] = hits / len(truth)
    return out


def point_metrics(estimates: Mapping[int, Mapping[str, np.ndarray]], truth: PointAnnotations
                  ) -> dict[str, float]:
    """``<name>_err_px_<frame>`` and ``points_within_tol`` of estimates {frame: {name: (2,) px}} (both
    in original-frame px)."""
    out: dict[str, float] = {}
    hits = total = 0
    for frame in sorted(truth.frames):
        for name, xy in truth.frames[frame].items():
            est = estimates.get(frame, {}).get(name)
            err = float(np.linalg.norm(np.asarray(est) - xy)) if est is not None else math.nan
            out[f"{name}_err_px_{frame}"] = err
            total += 1
            hits += int(err <= truth.tol_px)
    out["points_within_tol"] = hits / total if total else math.nan
    return out


def _swing_estimates(swing: Mapping[str, Any], fmap: FrameMap | None
                     ) -> tuple[dict[str, int], dict[int, dict[str, np.ndarray]]]:
    """Detected {event: frame} and {frame: {"head" | "hands": original-frame px}} of a swing.json."""
    try:
        phases = {ev: int(v["frame"]) for ev, v in swing.get("phases", {}).items()}
        points: dict[int, dict[str, np.ndarray]] = {}
        for row in swing.get("per_frame", []):
            got: dict[str, np.ndarray] = {}
            if row.get("hands_px") is not None:
                got["hands"] = np.asarray(row["hands_px"], dtype=np.float64)
            head = (row.get("joints_px") or {}).get("head")
            if head is not None:
                got["head"] = np.asarray(head, dtype=np.float64)
            if fmap is not None:
                got = {k: fmap.to_original(v) for k, v in got.items()}
            points[int(row["frame"])] = got
    except (TypeError, KeyError, ValueError, AttributeError) as exc:
        raise AnnotationError(f"swing.json is malformed: {exc}") from None
    return phases, points


def evaluate_annotations(swing: Mapping[str, Any], phases: Mapping[str, PhaseAnnotation],
                         points: PointAnnotations | None = None, fmap: FrameMap | None = None
                         ) -> dict[str, float]:
    """All annotation metrics of one run's swing.json (see the module docstring)."""
    detected, estimates = _swing_estimates(swing, fmap)
    out = phase_metrics(detected, phases)
    if points is not None:
        out.update(point_metrics(estimates, points))
    return out


def evaluate_run(run_dir: Path, phases_file: Path, points_file: Path | None = None,
                 frame_map: Path | None = None) -> dict[str, float]:
    """:func:`evaluate_annotations` of ``run_dir/swing.json``; the frame map comes from ``frame_map``
    (a file or an ingested bag directory) or else ``run_dir``'s :data:`FRAME_MAP_FILE` if present."""
    sj = Path(run_dir) / "swing.json"
    if not sj.is_file():
        raise AnnotationError(f"{run_dir} holds no swing.json (the output of golf-swing track)")
    swing = _read_json(sj, "swing summary")
    fmap = load_frame_map(frame_map if frame_map is not None else Path(run_dir))
    if frame_map is not None and fmap is None:
        raise AnnotationError(f"{frame_map} holds no {FRAME_MAP_FILE}")
    return evaluate_annotations(swing, load_phases(phases_file),
                                load_points(points_file) if points_file is not None else None, fmap)
