"""swing.json on the real-video path: what the learned body landmarks (``/golf/body_landmarks``) add.

A run whose result bag holds body landmarks (the graph of :func:`golf_tracking.graph.video_graph`: no
background plate) gets, in :func:`golf_tracking.swing_json.build`:

* ``per_frame[i].joints_px["head"]`` and ``per_frame[i].hands_px`` from the landmarks when they saw
  them (the appearance tracker's head and the club tracker's grip otherwise): on three hand-annotated
  real clips the landmarks' head and grip were within the annotation tolerance at 16 of 18 annotated
  points, the trackers' at 1 of 18 (``benchmarks/bench_real_clips.py --landmarks``);
* ``per_frame[i].flags``: what a stage was unsure of at that frame (:data:`FLAGS`); a frame flagged
  ``no_golfer`` has ``joints_3d`` null instead of a pose the fit invented;
* ``phases``: the key postures from the grip's path
  (:func:`golf_tracking.core.landmarks.cues.phases_from_hands`) where it shows them, the club
  tracker's otherwise, and ``phase_source`` {phase: "hands" | "club"}.

Pixels are those of the ingested frames (``frame_map.json`` in the run directory maps them back to the
original video frame, as ``golf-swing eval`` does).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from golf_msgs_py.types import Keypoints
from golf_tracking.core.landmarks.cues import phases_from_hands

__all__ = ["FLAGS", "apply_landmarks"]

#: Per-frame flags: no person found by the landmarks; club not detected; none of the appearance
#: tracker's joints observed.
FLAGS: tuple[str, ...] = ("no_golfer", "club_lost", "joints_lost")


def _point(kp: Keypoints | None, name: str) -> list[float] | None:
    if kp is None or name not in kp.names:
        return None
    uv, conf = kp.get(name)
    if not (conf > 0 and math.isfinite(uv[0]) and math.isfinite(uv[1])):
        return None
    return [round(float(uv[0]), 3), round(float(uv[1]), 3)]


def _flags(lm: Keypoints | None, club: Keypoints | None, joints: Keypoints | None) -> list[str]:
    out = []
    if lm is None or not np.any(lm.confidence > 0):
        out.append("no_golfer")
    if club is None or not np.any(club.confidence > 0):
        out.append("club_lost")
    if joints is None or not np.any(joints.confidence > 0):
        out.append("joints_lost")
    return out


def apply_landmarks(data: dict[str, Any], stamps: list[int], landmarks: dict[int, Keypoints],
                    club: dict[int, Keypoints], joints: dict[int, Keypoints]) -> None:
    """Update the swing.json dictionary ``data`` (built for the image ``stamps``, ns) in place with the
    landmarks by stamp (see the module docstring); ``club`` and ``joints``: the trackers' keypoints by
    stamp."""
    grip = np.full((len(stamps), 2), np.nan)
    for i, (row, s) in enumerate(zip(data["per_frame"], stamps)):
        lm = landmarks.get(s)
        head, hands = _point(lm, "head"), _point(lm, "hands")
        if head is not None:
            row["joints_px"] = {**row["joints_px"], "head": head}
        if hands is not None:
            row["hands_px"] = hands
            grip[i] = hands
        row["flags"] = _flags(lm, club.get(s), joints.get(s))
        if "no_golfer" in row["flags"]:
            row["joints_3d"] = None
    source = {p: "club" for p in data["phases"]}
    if len(stamps) >= 3 and np.isfinite(grip).any():
        for phase, f in phases_from_hands(grip).items():
            data["phases"][phase] = {"frame": f, "stamp_ns": stamps[f]}
            source[phase] = "hands"
    order = ("address", "top", "impact", "finish")
    data["phases"] = {p: data["phases"][p] for p in order if p in data["phases"]}
    data["phase_source"] = {p: source[p] for p in order if p in source}
