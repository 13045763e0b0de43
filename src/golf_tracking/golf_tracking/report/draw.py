"""Drawing a run's estimates on its frames (OpenCV, BGR): fitted skeleton, club shaft, 2-D joints, phase.

Colours are BGR tuples; coordinates px (u right, v down). Everything drawn is what the run published:
the skeleton is the fitted 3-D body projected with the run's camera (:meth:`RunView.project`), the club
the club tracker's hands -> club_head segment, the dots the appearance tracker's 2-D joints.
"""

from __future__ import annotations

import cv2
import numpy as np

from golf_msgs_py import contract
from golf_tracking.core.arrays import UInt8Array
from golf_tracking.core.mocap.skeleton import BONES
from golf_tracking.report.run import RunView

SKELETON_BGR = (80, 220, 255)
CLUB_BGR = (60, 60, 255)
JOINT_BGR = (255, 200, 40)
TEXT_BGR = (255, 255, 255)
#: Label of the stretch of the swing after each key posture (and before the first).
STRETCH = {"": "set-up", "address": "backswing", "top": "downswing", "impact": "follow-through",
           "finish": "finish"}


def phase_label(phases: dict[str, int], frame: int) -> str:
    """The key posture at ``frame`` (its name) or the stretch of the swing it lies in ('set-up',
    'backswing', 'downswing', 'follow-through', 'finish'); phases = {phase: frame index}."""
    last = ""
    for p in contract.PHASES:
        f = phases.get(p)
        if f is None:
            continue
        if f == frame:
            return p
        if f < frame:
            last = p
    return STRETCH[last]


def _scale(image: UInt8Array) -> int:
    return max(1, int(round(image.shape[0] / 240)))


def draw_estimates(view: RunView, frame: int, image: UInt8Array, *, label: bool = True) -> UInt8Array:
    """A copy of the (H, W, 3) uint8 BGR ``image`` of ``frame`` with the run's estimates drawn on it."""
    out = np.ascontiguousarray(image.copy())
    k = _scale(out)
    pose = view.joints_3d[frame]
    if np.isfinite(pose).all():
        uv = view.project(frame, pose)
        for a, b in BONES:
            if np.isfinite(uv[[a, b]]).all():
                pa, pb = (tuple(int(round(c)) for c in uv[i]) for i in (a, b))
                cv2.line(out, pa, pb, SKELETON_BGR, k, cv2.LINE_AA)
    hands, head = view.hands_px[frame], view.club_head_px[frame]
    if np.isfinite(hands).all() and np.isfinite(head).all():
        cv2.line(out, tuple(int(round(c)) for c in hands), tuple(int(round(c)) for c in head),
                 CLUB_BGR, k + 1, cv2.LINE_AA)
    for uv2, conf in zip(view.joints_px[frame], view.joints_conf[frame]):
        if conf > 0 and np.isfinite(uv2).all():
            cv2.circle(out, (int(round(uv2[0])), int(round(uv2[1]))), 2 * k + 1, JOINT_BGR, -1, cv2.LINE_AA)
    if label:
        text = f"{frame:4d}  {phase_label(view.phases, frame)}"
        cv2.putText(out, text, (4 * k, 14 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45 * k, (0, 0, 0), 3 * k,
                    cv2.LINE_AA)
        cv2.putText(out, text, (4 * k, 14 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.45 * k, TEXT_BGR, k, cv2.LINE_AA)
    return out
