"""The suite's wire contract: every topic, its type, QoS, frame and field semantics, in one place.

Only standard ROS 2 interfaces are used, so rviz2, ``ros2 topic echo`` and rosbag2 read everything
without building anything of ours. Types are named as ``pkg/msg/Name`` strings, which is both the
rosbags typestore key and what :func:`golf_msgs_py.typestore.msg_class` resolves to an rclpy class.

Conventions
-----------
* Stamps: every output carries ``header.stamp`` equal to the stamp of the camera image it was computed
  from, so downstream nodes join inputs by exact stamp. Stamps are handled as int nanoseconds.
* Frames: ``camera_optical`` (x right, y down, z forward, metres) for image-space work and the camera
  result; ``golfer`` (REP-103: x toward the target, y away from the camera side, z up, metres, origin on
  the ground between the feet at address) for the 3-D result.
* Pixel coordinates ``(u, v)``: u to the right, v down, origin at the centre of the top-left pixel.
* "Keypoints" messages (2-D joints, club): ``sensor_msgs/JointState`` used as a named table,
  ``name[i]`` = keypoint name, ``position[i]`` = u px, ``velocity[i]`` = v px, ``effort[i]`` =
  confidence in [0, 1]. A keypoint that is not observed has NaN u/v and confidence 0. JointState is the
  standard message for a stamped, named table of scalars; the mapping is fixed here and converted by
  :mod:`golf_msgs_py.convert`, never by hand.
* "Named scalars" messages (model state, residual norms, metrics, initial mu): ``sensor_msgs/JointState``
  with ``name`` and ``position`` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

CAMERA_FRAME = "camera_optical"
GOLFER_FRAME = "golfer"


class QosProfile(str, Enum):
    """QoS classes used by the suite (turned into rclpy profiles by :mod:`golf_msgs_py.qos`)."""

    SENSOR = "sensor"  # best effort, keep last 5, volatile: live camera images
    LATCHED = "latched"  # reliable, transient local, keep last 1: background plate, camera info
    RESULT = "result"  # reliable, volatile, keep last 100: everything computed


@dataclass(frozen=True)
class Topic:
    """One row of the contract."""

    name: str
    msgtype: str
    qos: QosProfile
    frame_id: str
    semantics: str


# Keypoint names on the 2-D topics.
JOINTS_2D: tuple[str, ...] = ("head", "left_knee", "right_knee", "left_ankle", "right_ankle")
CLUB_KEYPOINTS: tuple[str, ...] = ("hands", "club_head")
PHASES: tuple[str, ...] = ("address", "top", "impact", "finish")

IMAGE = Topic(
    "/camera/image_raw", "sensor_msgs/msg/Image", QosProfile.SENSOR, CAMERA_FRAME,
    "Camera frames, bgr8 (mono8/rgb8 accepted). Stamp = exposure time.",
)
CAMERA_INFO = Topic(
    "/camera/camera_info", "sensor_msgs/msg/CameraInfo", QosProfile.LATCHED, CAMERA_FRAME,
    "Pinhole intrinsics (K, P); the focal length may be a rough guess. No distortion (plumb_bob zeros).",
)
BACKGROUND = Topic(
    "/camera/background", "sensor_msgs/msg/Image", QosProfile.LATCHED, CAMERA_FRAME,
    "Clean background plate, same size and encoding as the images.",
)
FOREGROUND_MASK = Topic(
    "/golf/foreground_mask", "sensor_msgs/msg/Image", QosProfile.RESULT, CAMERA_FRAME,
    "mono8 mask, 255 = foreground (golfer and club), 0 = background. Stamp = source image stamp.",
)
CLUB = Topic(
    "/golf/club", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table: 'hands' (grip point, the wrists' observation) and 'club_head', px, with the "
    "shaft detection confidence. Stamp = source image stamp.",
)
SWING_PHASE = Topic(
    "/golf/swing_phase", "sensor_msgs/msg/TimeReference", QosProfile.RESULT, CAMERA_FRAME,
    "One message per key posture as it is detected: source = phase name (address|top|impact|finish), "
    "time_ref = stamp of the image at that posture, header.stamp = stamp of the image whose processing "
    "detected it.",
)
MU_INIT = Topic(
    "/golf/mu_init", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Named scalars: 'mu' = initial normalised swing time in [0, 1] for the image with this stamp "
    "(spline through the key postures' model times).",
)
JOINTS_2D_TOPIC = Topic(
    "/golf/joints_2d", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table for head, knees, ankles from the appearance tracker; confidence from the stable "
    "component's ownership; a lost joint has NaN u/v and confidence 0.",
)
BODY_LANDMARKS = Topic(
    "/golf/body_landmarks", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table of the learned body landmarks (BlazePose): skeleton joint names (head, neck, "
    "shoulders, elbows, wrists, hands, hips, knees, ankles) and 'hands' (the grip), px, confidence = "
    "the least confident landmark's; a joint not confidently seen has NaN u/v and confidence 0. One "
    "message per image; real-video path only.",
)
JOINTS_2D_INIT = Topic(
    "/golf/joints_2d_init", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table: initial image positions of the 2-D tracked joints (the 'mouse clicks'), px; "
    "joint_tracker (re)initialises its tracks on the next image. Optional input.",
)
JOINT_STATES = Topic(
    "/golf/joint_states", "sensor_msgs/msg/JointState", QosProfile.RESULT, GOLFER_FRAME,
    "Fitted skeleton joint angles, radians, names as in the URDF (urdf/golfer.urdf).",
)
ROOT_POSE = Topic(
    "/golf/root_pose", "geometry_msgs/msg/PoseStamped", QosProfile.RESULT, CAMERA_FRAME,
    "Fitted root (pelvis / sacroiliac) pose in the camera optical frame, metres.",
)
JOINTS_3D = Topic(
    "/golf/joints_3d", "geometry_msgs/msg/PoseArray", QosProfile.RESULT, CAMERA_FRAME,
    "Fitted 3-D joint positions in the camera optical frame, metres, in the skeleton's joint order "
    "(golf_tracking.core.mocap.skeleton.JOINT_NAMES); orientation = the bone frame.",
)
MARKERS = Topic(
    "/golf/markers", "visualization_msgs/msg/MarkerArray", QosProfile.RESULT, CAMERA_FRAME,
    "Skeleton lines, ellipsoid primitives and club of the fitted pose.",
)
MODEL_STATE = Topic(
    "/golf/model_state", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Named scalars: 'alpha_0'..'alpha_{m-1}' (PCA weights), 'mu' (normalised time), "
    "'scale', 'focal_px' of the fit for this image.",
)
RESIDUALS = Topic(
    "/golf/residuals", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Named scalars: weighted residual norm per objective term (silhouette, joints, correspondences, "
    "priors, total) of the window that ended at this image.",
)
STROKE = Topic(
    "/golf/stroke", "sensor_msgs/msg/JointState", QosProfile.LATCHED, CAMERA_FRAME,
    "Named scalars: the stroke and handedness the motion optimizer chose: 'putt' (1 putt, 0 full "
    "swing), 'left_handed' (1 left, 0 right), then the evidence: 'cost/<kind>/<handedness>' (mean fitted "
    "cost of each model tried at the key postures), 'hand_rise' (hands above address, shaft lengths), "
    "'forced' (1 when set by parameter). Stamp = the image whose processing decided it.",
)
CAMERA_PLACEMENT = Topic(
    "/golf/camera_placement", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Named scalars: where the camera stands relative to the golfer, from the fit of this image (the "
    "model's golfer frame in the camera): 'azimuth_deg' (0 face-on, 90 down the line, 180 behind), "
    "'height_m' (above the ground), 'tilt_deg' (pitch of the optical axis, positive = up), "
    "'distance_m' (horizontal, to the point between the feet).",
)
METRICS = Topic(
    "/golf/swing_metrics", "sensor_msgs/msg/JointState", QosProfile.RESULT, GOLFER_FRAME,
    "Named scalars: swing metrics (e.g. tempo ratio, hand speed), SI units.",
)
# DiagnosticStatus.name of the end-of-stream marker that bag_player publishes on /diagnostics when a bag
# is exhausted; its values hold 'images' (count) and 'last_image_stamp_ns'. Offline nodes may flush on it
# (once they have seen that image) instead of on wall-clock silence, which depends on machine load.
END_OF_STREAM = "bag_player/end_of_stream"

DIAGNOSTICS = Topic(
    "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QosProfile.RESULT, "",
    "Per-node status: processing time, rates, detection rates. bag_player's end-of-stream marker: "
    "status name END_OF_STREAM, values images and last_image_stamp_ns.",
)
CLOCK = Topic(
    "/clock", "rosgraph_msgs/msg/Clock", QosProfile.RESULT, "",
    "Bag time, published by bag_player when asked (use_sim_time).",
)

# Ground truth written by the synthetic generator. No node reads these.
GT_JOINTS_3D = Topic(
    "/ground_truth/joints_3d", "geometry_msgs/msg/PoseArray", QosProfile.RESULT, CAMERA_FRAME,
    "True 3-D joints, camera optical frame, metres, skeleton joint order.",
)
GT_JOINT_STATES = Topic(
    "/ground_truth/joint_states", "sensor_msgs/msg/JointState", QosProfile.RESULT, GOLFER_FRAME,
    "True joint angles, radians, URDF names.",
)
GT_ROOT_POSE = Topic(
    "/ground_truth/root_pose", "geometry_msgs/msg/PoseStamped", QosProfile.RESULT, CAMERA_FRAME,
    "True root pose, camera optical frame.",
)
GT_JOINTS_2D = Topic(
    "/ground_truth/joints_2d", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table: projection of every skeleton joint, px (confidence 1; 0 if behind the camera).",
)
GT_CLUB = Topic(
    "/ground_truth/club", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Keypoints table: true 'hands' and 'club_head' projections, px.",
)
GT_MASK = Topic(
    "/ground_truth/mask", "sensor_msgs/msg/Image", QosProfile.RESULT, CAMERA_FRAME,
    "mono8 true silhouette of golfer + club, 255 = foreground.",
)
GT_PHASES = Topic(
    "/ground_truth/swing_phase", "sensor_msgs/msg/TimeReference", QosProfile.LATCHED, CAMERA_FRAME,
    "True key postures: source = phase name, time_ref = stamp of the image nearest the posture.",
)
GT_CAMERA_INFO = Topic(
    "/ground_truth/camera_info", "sensor_msgs/msg/CameraInfo", QosProfile.LATCHED, CAMERA_FRAME,
    "TRUE intrinsics of the synthetic camera (/camera/camera_info carries the nominal guess).",
)
GT_CAMERA_POSE = Topic(
    "/ground_truth/camera_pose", "geometry_msgs/msg/PoseStamped", QosProfile.LATCHED, CAMERA_FRAME,
    "golfer -> camera_optical transform: position = translation, orientation = rotation (x_cam = R x + t).",
)
GT_SYNTH = Topic(
    "/ground_truth/synth", "sensor_msgs/msg/JointState", QosProfile.LATCHED, CAMERA_FRAME,
    "Named scalars: generator settings (body_scale, focal_px, nominal_focal_px, fps, azimuth_deg, "
    "distance_m, camera_height_m, tilt_deg, noise, seed).",
)
GT_MODEL_STATE = Topic(
    "/ground_truth/model_state", "sensor_msgs/msg/JointState", QosProfile.RESULT, CAMERA_FRAME,
    "Named scalars: 'mu' = true normalised swing time of this image.",
)

ALL_TOPICS: tuple[Topic, ...] = (
    IMAGE, CAMERA_INFO, BACKGROUND, FOREGROUND_MASK, CLUB, SWING_PHASE, MU_INIT, JOINTS_2D_TOPIC,
    BODY_LANDMARKS, JOINTS_2D_INIT, JOINT_STATES, ROOT_POSE, JOINTS_3D, MARKERS, MODEL_STATE, RESIDUALS,
    STROKE, CAMERA_PLACEMENT, METRICS,
    DIAGNOSTICS, CLOCK,
    GT_JOINTS_3D, GT_JOINT_STATES, GT_ROOT_POSE, GT_JOINTS_2D, GT_CLUB, GT_MASK, GT_PHASES,
    GT_CAMERA_INFO, GT_CAMERA_POSE, GT_SYNTH, GT_MODEL_STATE,
)
BY_NAME: dict[str, Topic] = {t.name: t for t in ALL_TOPICS}
INPUT_TOPICS: tuple[Topic, ...] = (IMAGE, CAMERA_INFO, BACKGROUND)


def topic(name: str) -> Topic:
    """Contract row for a topic name; raises KeyError naming the unknown topic."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"topic {name!r} is not in the golf_msgs_py contract") from None
