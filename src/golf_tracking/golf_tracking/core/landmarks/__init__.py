"""2-D body landmarks from a learned model (BlazePose full on OpenCV DNN) for real video: the model
runner (:mod:`.blazepose`), the mapping to the skeleton's joints (:mod:`.mapping`) and the crop
tracking across frames (:mod:`.tracker`)."""

from golf_tracking.core.landmarks.blazepose import (
    INPUT_SIZE,
    LANDMARK_INDEX,
    LANDMARK_NAMES,
    BlazePose,
    PoseLandmarks,
)
from golf_tracking.core.landmarks.cues import fastest_downswing, top_from_hands
from golf_tracking.core.landmarks.mapping import (
    HANDS_LANDMARKS,
    JOINT_LANDMARKS,
    MAPPED_JOINTS,
    hands_point,
    joints_2d,
    joints_world,
)
from golf_tracking.core.landmarks.tracker import LandmarkConfig, LandmarkTracker, TrackedPose

__all__ = [
    "HANDS_LANDMARKS",
    "INPUT_SIZE",
    "JOINT_LANDMARKS",
    "LANDMARK_INDEX",
    "LANDMARK_NAMES",
    "MAPPED_JOINTS",
    "BlazePose",
    "LandmarkConfig",
    "LandmarkTracker",
    "PoseLandmarks",
    "TrackedPose",
    "fastest_downswing",
    "hands_point",
    "joints_2d",
    "joints_world",
    "top_from_hands",
]
