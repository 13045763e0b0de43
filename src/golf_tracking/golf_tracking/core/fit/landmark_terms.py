"""The learned body landmarks as joint-projection observations of the fit, next to the appearance
tracker's (head, knees, ankles) and the club tracker's (hands, club head).

Each row of :data:`LANDMARK_OBSERVATIONS` is (observation name, keypoint name on
``/golf/body_landmarks``, skeleton joint, sigma px): the landmark keypoint (the mean of its BlazePose
landmarks, :data:`golf_tracking.core.landmarks.mapping.JOINT_LANDMARKS`) observes the projection of that
skeleton joint, weighted like every joint row by its confidence (the least confident landmark's) over
sigma. The observation names carry a ``landmark_`` prefix so that they never collide with the other
trackers' rows of the same joint: both observe it, each with its own confidence.

Sigmas follow the landmarks' 2-D error against the projected skeleton joints on rendered swings
(``core/landmarks/mapping.py``'s table: median 2-7 px, p90 up to 13 px for a golfer 150 px tall),
looser for the shoulders and hips, whose BlazePose points sit a few px off the mocap joint centres
(on the arm's outline; lower and wider).
"""

from __future__ import annotations

from golf_tracking.core.fit.poser import ObservationTable
from golf_tracking.core.mocap.skeleton import JOINT_INDEX

__all__ = ["LANDMARK_OBSERVATIONS", "LANDMARK_PREFIX", "landmark_names", "with_landmarks"]

#: Prefix of the landmark rows' observation names.
LANDMARK_PREFIX = "landmark_"

#: (keypoint on /golf/body_landmarks = skeleton joint, sigma px) of the rows added by :func:`with_landmarks`.
LANDMARK_OBSERVATIONS: tuple[tuple[str, float], ...] = (
    ("head", 6.0),
    ("left_shoulder", 10.0),
    ("right_shoulder", 10.0),
    ("left_elbow", 8.0),
    ("right_elbow", 8.0),
    ("left_wrist", 8.0),
    ("right_wrist", 8.0),
    ("left_hip", 12.0),
    ("right_hip", 12.0),
    ("left_knee", 8.0),
    ("right_knee", 8.0),
    ("left_ankle", 8.0),
    ("right_ankle", 8.0),
)


def landmark_names() -> tuple[str, ...]:
    """Observation names of the landmark rows, in :data:`LANDMARK_OBSERVATIONS` order."""
    return tuple(LANDMARK_PREFIX + joint for joint, _ in LANDMARK_OBSERVATIONS)


def with_landmarks(table: ObservationTable) -> ObservationTable:
    """``table`` followed by one row per landmark of :data:`LANDMARK_OBSERVATIONS` (its skeleton
    joint, its sigma)."""
    return ObservationTable(
        table.names + landmark_names(),
        table.joint_sets + tuple((JOINT_INDEX[joint],) for joint, _ in LANDMARK_OBSERVATIONS),
        table.sigma_px + tuple(sigma for _, sigma in LANDMARK_OBSERVATIONS),
    )
