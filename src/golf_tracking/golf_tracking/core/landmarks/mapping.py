"""BlazePose landmarks -> the suite's skeleton joints (``golf_tracking.core.mocap.skeleton.JOINT_NAMES``)
and the club tracker's ``hands`` keypoint.

Each mapped joint is the mean of one or more BlazePose landmarks (:data:`JOINT_LANDMARKS`); its
confidence is the *smallest* confidence of those landmarks (pose presence x visibility x presence), so a
joint is only as believable as its least believable part. Left and right are the person's own in both.

Measured with ``benchmarks/bench_learned.py`` on the example bags' swings rendered at 320 x 240 (the
golfer about 150 px tall), BlazePose tracked from the learned mask's crop, median / p90 distance to
the projected skeleton joint, px:

==============  ==============================  ===========  =============  ============
joint           landmarks                       face-on      down the line  small golfer
==============  ==============================  ===========  =============  ============
head            eyes and ears (4)               2 / 4        3 / 5          2 / 4
neck            shoulders                       2 / 3        2 / 5          2 / 3
left_shoulder   left_shoulder                   7 / 13       5 / 10         5 / 10
left_elbow      left_elbow                      5 / 9        6 / 11         4 / 7
left_wrist      left_wrist                      3 / 5        4 / 11         3 / 5
left_hand       left index, pinky, thumb        4 / 5        4 / 12         3 / 5
right_wrist     right_wrist                     3 / 33       5 / 54         4 / 26
left_hip        left_hip                        6 / 10       5 / 6          6 / 10
left_knee       left_knee                       4 / 9        3 / 6          2 / 7
left_ankle      left_ankle                      3 / 11       4 / 6          2 / 5
==============  ==============================  ===========  =============  ============

BlazePose's shoulder sits on the outline of the arm, the skeleton's at the joint centre; its hips sit
lower and wider than the mocap hip joints (systematic offsets of a few px at this size). The
skeleton's ``pelvis`` (the mocap root) is not mapped: it sits 13-15 px off the middle of BlazePose's
hips, in a direction that changes with the pose. The long tails are the trailing (right) arm, hidden
behind the body around the top of the backswing. Toes are not mapped: the skeleton's toe is the ball
of the foot, between BlazePose's heel and foot index, and neither is a good stand-in.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.landmarks.blazepose import LANDMARK_INDEX, PoseLandmarks
from golf_tracking.core.mocap.skeleton import JOINT_INDEX

__all__ = ["HANDS_LANDMARKS", "JOINT_LANDMARKS", "MAPPED_JOINTS", "hands_point", "joints_2d", "joints_world"]

#: Skeleton joint name -> BlazePose landmark names averaged into it.
JOINT_LANDMARKS: dict[str, tuple[str, ...]] = {
    "left_hip": ("left_hip",),
    "left_knee": ("left_knee",),
    "left_ankle": ("left_ankle",),
    "right_hip": ("right_hip",),
    "right_knee": ("right_knee",),
    "right_ankle": ("right_ankle",),
    "neck": ("left_shoulder", "right_shoulder"),
    "head": ("left_eye", "right_eye", "left_ear", "right_ear"),
    "left_shoulder": ("left_shoulder",),
    "left_elbow": ("left_elbow",),
    "left_wrist": ("left_wrist",),
    "left_hand": ("left_index", "left_pinky", "left_thumb"),
    "right_shoulder": ("right_shoulder",),
    "right_elbow": ("right_elbow",),
    "right_wrist": ("right_wrist",),
    "right_hand": ("right_index", "right_pinky", "right_thumb"),
}
#: Mapped joints in skeleton order.
MAPPED_JOINTS: tuple[str, ...] = tuple(sorted(JOINT_LANDMARKS, key=JOINT_INDEX.__getitem__))
#: Landmarks averaged into the club tracker's ``hands`` (the grip held by both hands).
HANDS_LANDMARKS: tuple[str, ...] = ("left_wrist", "right_wrist", "left_index", "right_index")

_IDX = {j: np.array([LANDMARK_INDEX[n] for n in lms], dtype=np.int64) for j, lms in JOINT_LANDMARKS.items()}


def _mean_min(values: FloatArray, conf: FloatArray, idx: np.ndarray) -> tuple[FloatArray, float]:
    return values[idx].mean(axis=0), float(conf[idx].min())


def joints_2d(lm: PoseLandmarks, names: Sequence[str] = MAPPED_JOINTS) -> tuple[FloatArray, FloatArray]:
    """``(uv (K, 2) float64 image px, confidence (K,) float64 in [0, 1])`` of the skeleton joints
    ``names`` (each in :data:`JOINT_LANDMARKS`; KeyError otherwise)."""
    conf = lm.confidence
    uv = np.empty((len(names), 2))
    c = np.empty(len(names))
    for k, n in enumerate(names):
        uv[k], c[k] = _mean_min(lm.uv, conf, _IDX[n])
    return uv, c


def joints_world(lm: PoseLandmarks, names: Sequence[str] = MAPPED_JOINTS) -> FloatArray:
    """``(K, 3) float64`` metres: BlazePose world landmarks mapped to the skeleton joints ``names``
    (hip-centred, image-aligned axes: x right, y down, z away from the camera)."""
    return np.stack([lm.world[_IDX[n]].mean(axis=0) for n in names])


def hands_point(lm: PoseLandmarks) -> tuple[FloatArray, float]:
    """``((2,) float64 image px, confidence)`` of the grip: the mean of both wrists and index fingers,
    confidence the smallest of theirs."""
    idx = np.array([LANDMARK_INDEX[n] for n in HANDS_LANDMARKS], dtype=np.int64)
    return _mean_min(lm.uv, lm.confidence, idx)
