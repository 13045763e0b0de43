"""The golfer models: the ellipsoid body and the club (``body``), the time warp between a swing and the
normalised phase ``mu`` in [0, 1] through the key postures (``timewarp``), the PCA motion model of
Urtasun, Fleet & Fua fitted to the training swings (``motion_model``: joint rotations and root
position per ``mu``, weights ``alpha``) and the URDF of the skeleton (``urdf``). Metres, radians.
Invalid model input or an unreadable model file raises :class:`ModelError`.
"""

from golf_tracking.core.model.body import (
    NUM_PARTS,
    PART_NAMES,
    BodyModel,
    ClubModel,
    body_model,
    club_points,
    ellipsoids,
    hands_frame,
)
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.motion_model import (
    FORMAT_VERSION,
    NUM_ROT,
    ROOT_POSITION_SCALE,
    SAMPLE_DIM,
    MotionModel,
    build_model,
    leave_one_out_mpjpe,
    load_default_model,
    load_training_swings,
    measured_club_direction,
    swing_joint_positions,
    swing_psi,
)
from golf_tracking.core.model.timewarp import (
    check_key_times,
    frames_at,
    mean_key_times,
    mu_of_frames,
    normalised_clip,
    resample_positions,
    resample_rotations,
)
from golf_tracking.core.model.urdf import (
    AXES,
    URDF_JOINT_NAMES,
    generate_urdf,
    joint_angles_to_rotations,
    rotations_to_joint_angles,
)

__all__ = [
    "AXES",
    "FORMAT_VERSION",
    "NUM_PARTS",
    "NUM_ROT",
    "PART_NAMES",
    "ROOT_POSITION_SCALE",
    "SAMPLE_DIM",
    "URDF_JOINT_NAMES",
    "BodyModel",
    "ClubModel",
    "ModelError",
    "MotionModel",
    "body_model",
    "build_model",
    "check_key_times",
    "club_points",
    "ellipsoids",
    "frames_at",
    "generate_urdf",
    "hands_frame",
    "joint_angles_to_rotations",
    "leave_one_out_mpjpe",
    "load_default_model",
    "load_training_swings",
    "mean_key_times",
    "measured_club_direction",
    "mu_of_frames",
    "normalised_clip",
    "resample_positions",
    "resample_rotations",
    "rotations_to_joint_angles",
    "swing_joint_positions",
    "swing_psi",
]
