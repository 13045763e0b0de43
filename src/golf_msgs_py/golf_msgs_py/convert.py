"""Typed converters between the contract's standard messages and :mod:`golf_msgs_py.types`.

Each ``X_to_msg`` has an inverse ``msg_to_X``; the round trip is exact up to float64 (and, for poses,
quaternion normalisation). The message mappings are the ones fixed in :mod:`golf_msgs_py.contract`:

* Keypoints   <-> sensor_msgs/JointState: name, position = u px, velocity = v px, effort = confidence
* NamedScalars / JointAngles <-> sensor_msgs/JointState: name, position
* CameraIntrinsics <-> sensor_msgs/CameraInfo (plumb_bob, zero distortion, R = I, P = [K | 0])
* PhaseEvent  <-> sensor_msgs/TimeReference: source = phase, time_ref = event stamp
* Pose        <-> geometry_msgs/PoseStamped
* Points3D    <-> geometry_msgs/PoseArray
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseArray, PoseStamped
from geometry_msgs.msg import Pose as PoseMsg
from numpy.typing import ArrayLike, NDArray
from sensor_msgs.msg import CameraInfo, JointState, TimeReference
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from golf_msgs_py.contract import END_OF_STREAM
from golf_msgs_py.types import (
    CameraIntrinsics,
    JointAngles,
    Keypoints,
    NamedScalars,
    PhaseEvent,
    Points3D,
    Pose,
)

NS_PER_S = 1_000_000_000


# --- time ------------------------------------------------------------------------------------------

def ns_to_stamp(ns: int) -> Time:
    """builtin_interfaces/Time for an int nanosecond stamp (>= 0)."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f"stamp must be >= 0 ns, got {ns}")
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_to_ns(t: Time) -> int:
    """int nanoseconds of a builtin_interfaces/Time."""
    return int(t.sec) * NS_PER_S + int(t.nanosec)


def header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# --- keypoints and named scalars -------------------------------------------------------------------

def keypoints_to_msg(kp: Keypoints) -> JointState:
    msg = JointState(header=header(kp.stamp_ns, kp.frame_id), name=list(kp.names))
    msg.position = kp.uv[:, 0].tolist()
    msg.velocity = kp.uv[:, 1].tolist()
    msg.effort = kp.confidence.tolist()
    return msg


def msg_to_keypoints(msg: JointState) -> Keypoints:
    n = len(msg.name)
    if not (len(msg.position) == len(msg.velocity) == len(msg.effort) == n):
        raise ValueError(
            "keypoints JointState needs position (u), velocity (v) and effort (confidence) for every "
            f"name: {n} names, {len(msg.position)}/{len(msg.velocity)}/{len(msg.effort)} values")
    uv = np.column_stack([np.asarray(msg.position, float), np.asarray(msg.velocity, float)])
    return Keypoints(stamp_to_ns(msg.header.stamp), msg.header.frame_id, tuple(msg.name),
                     uv.reshape(n, 2), np.asarray(msg.effort, float))


def _named_to_msg(stamp_ns: int, frame_id: str, names: Sequence[str], values: NDArray) -> JointState:
    msg = JointState(header=header(stamp_ns, frame_id), name=list(names))
    msg.position = np.asarray(values, float).tolist()
    return msg


def _named_from_msg(msg: JointState, what: str) -> tuple[int, str, tuple[str, ...], NDArray]:
    if len(msg.position) != len(msg.name):
        raise ValueError(f"{what} JointState has {len(msg.name)} names but {len(msg.position)} "
                         "positions")
    return (stamp_to_ns(msg.header.stamp), msg.header.frame_id, tuple(msg.name),
            np.asarray(msg.position, float))


def scalars_to_msg(s: NamedScalars) -> JointState:
    return _named_to_msg(s.stamp_ns, s.frame_id, s.names, s.values)


def msg_to_scalars(msg: JointState) -> NamedScalars:
    return NamedScalars(*_named_from_msg(msg, "named-scalars"))


def joint_angles_to_msg(j: JointAngles) -> JointState:
    return _named_to_msg(j.stamp_ns, j.frame_id, j.names, j.positions)


def msg_to_joint_angles(msg: JointState) -> JointAngles:
    return JointAngles(*_named_from_msg(msg, "joint-angles"))


# --- camera ----------------------------------------------------------------------------------------

def intrinsics_to_msg(c: CameraIntrinsics, stamp_ns: int = 0) -> CameraInfo:
    msg = CameraInfo(header=header(stamp_ns, c.frame_id), width=c.width, height=c.height)
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = c.K.reshape(-1)
    msg.r = np.eye(3).reshape(-1)
    msg.p = np.hstack([c.K, np.zeros((3, 1))]).reshape(-1)
    return msg


def msg_to_intrinsics(msg: CameraInfo) -> CameraIntrinsics:
    """Intrinsics from K (falls back to P when K is all zeros, as some drivers leave it); ValueError
    when they are not finite or the focal lengths or image size are not positive."""
    k = np.asarray(msg.k, float).reshape(3, 3)
    if not k.any():
        k = np.asarray(msg.p, float).reshape(3, 4)[:, :3]
    if not np.isfinite(k).all():
        raise ValueError(f"camera intrinsics must be finite, got K = {k.ravel().tolist()}")
    return CameraIntrinsics(int(msg.width), int(msg.height), float(k[0, 0]), float(k[1, 1]),
                            float(k[0, 2]), float(k[1, 2]), msg.header.frame_id)


# --- phases ----------------------------------------------------------------------------------------

def phase_to_msg(p: PhaseEvent, frame_id: str = "camera_optical") -> TimeReference:
    return TimeReference(header=header(p.stamp_ns, frame_id), time_ref=ns_to_stamp(p.event_stamp_ns),
                         source=p.phase)


def msg_to_phase(msg: TimeReference) -> PhaseEvent:
    return PhaseEvent(stamp_to_ns(msg.header.stamp), msg.source, stamp_to_ns(msg.time_ref))


# --- poses -----------------------------------------------------------------------------------------

def _pose_msg(position: NDArray, q_xyzw: NDArray) -> PoseMsg:
    m = PoseMsg()
    m.position.x, m.position.y, m.position.z = (float(v) for v in position)
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = (float(v) for v in q_xyzw)
    return m


def _pose_arrays(m: PoseMsg) -> tuple[list[float], list[float]]:
    p, q = m.position, m.orientation
    return [p.x, p.y, p.z], [q.x, q.y, q.z, q.w]


def pose_to_msg(p: Pose) -> PoseStamped:
    return PoseStamped(header=header(p.stamp_ns, p.frame_id),
                       pose=_pose_msg(p.position, p.quaternion_xyzw))


def msg_to_pose(msg: PoseStamped) -> Pose:
    pos, q = _pose_arrays(msg.pose)
    return Pose(stamp_to_ns(msg.header.stamp), msg.header.frame_id, np.array(pos), np.array(q))


def points3d_to_msg(p: Points3D) -> PoseArray:
    """Orientation identity where ``quaternions_xyzw`` is None."""
    n = p.positions.shape[0]
    quats = p.quaternions_xyzw if p.quaternions_xyzw is not None else np.tile([0.0, 0, 0, 1], (n, 1))
    return PoseArray(header=header(p.stamp_ns, p.frame_id),
                     poses=[_pose_msg(p.positions[i], quats[i]) for i in range(n)])


def msg_to_points3d(msg: PoseArray) -> Points3D:
    """Always returns quaternions (N, 4) (identity if the sender had none)."""
    rows = [_pose_arrays(m) for m in msg.poses]
    pos = np.array([r[0] for r in rows], float).reshape(-1, 3)
    quat = np.array([r[1] for r in rows], float).reshape(-1, 4)
    return Points3D(stamp_to_ns(msg.header.stamp), msg.header.frame_id, pos, quat)


# --- rotations -------------------------------------------------------------------------------------

def rotation_to_quaternion(r: ArrayLike) -> NDArray[np.float64]:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions xyzw with w >= 0."""
    m = np.asarray(r, float)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices must have shape (..., 3, 3), got {m.shape}")
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # Four candidate forms; use the one with the largest denominator for each matrix (stable).
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22,
                     1 - m00 - m11 + m22], axis=-1)
    best = np.argmax(cand, axis=-1)[..., None]
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, best, -1)[..., 0], 1e-300))
    d21, d02, d10 = m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]
    s01, s02, s12 = m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1]
    q4 = s / 4
    forms = np.stack([  # (..., form, xyzw)
        np.stack([d21 / s, d02 / s, d10 / s, q4], -1),
        np.stack([q4, s01 / s, s02 / s, d21 / s], -1),
        np.stack([s01 / s, q4, s12 / s, d02 / s], -1),
        np.stack([s02 / s, s12 / s, q4, d10 / s], -1),
    ], -2)
    q = np.take_along_axis(forms, best[..., None], -2)[..., 0, :]
    q = q * np.where(q[..., 3:4] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# --- markers ---------------------------------------------------------------------------------------

_BONE_RGBA = (0.1, 0.6, 1.0, 1.0)
_BODY_RGBA = (1.0, 0.75, 0.4, 0.55)
_CLUB_RGBA = (0.9, 0.9, 0.9, 1.0)
MARKER_NS_BONES = "skeleton"
MARKER_NS_BODY = "primitives"
MARKER_NS_CLUB = "club"


def _marker(stamp_ns: int, frame_id: str, ns: str, mid: int, mtype: int,
            rgba: tuple[float, float, float, float]) -> Marker:
    m = Marker(header=header(stamp_ns, frame_id), ns=ns, id=mid, type=mtype, action=Marker.ADD)
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.pose.orientation.w = 1.0
    return m


def _points(xyz: NDArray) -> list[Point]:
    return [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in xyz]


def markers_from_body(stamp_ns: int, frame_id: str, joints: ArrayLike,
                      bones: Sequence[tuple[int, int]], centers: ArrayLike, rotations: ArrayLike,
                      radii: ArrayLike, club: ArrayLike | None = None) -> MarkerArray:
    """MarkerArray of a fitted body for rviz2.

    ``joints`` (J, 3) m; ``bones`` pairs of joint indices drawn as one LINE_LIST; ellipsoid
    primitives ``centers`` (K, 3) m, ``rotations`` (K, 3, 3) (columns = ellipsoid axes in
    ``frame_id``), ``radii`` (K, 3) m (semi-axes) as SPHERE markers scaled to the full axis lengths;
    ``club`` (2, 3) m (grip, head) as a LINE_STRIP. The array starts with a DELETEALL so that a
    viewer never keeps stale primitives.
    """
    j = np.asarray(joints, float).reshape(-1, 3)
    c = np.asarray(centers, float).reshape(-1, 3)
    rot = np.asarray(rotations, float).reshape(-1, 3, 3)
    rad = np.asarray(radii, float).reshape(-1, 3)
    if not (c.shape[0] == rot.shape[0] == rad.shape[0]):
        raise ValueError(f"centers, rotations and radii disagree on K: {c.shape[0]}, {rot.shape[0]}, "
                         f"{rad.shape[0]}")
    for a, b in bones:
        if not (0 <= a < len(j) and 0 <= b < len(j)):
            raise ValueError(f"bone ({a}, {b}) indexes outside the {len(j)} joints")
    out = MarkerArray()
    clear = Marker(header=header(stamp_ns, frame_id), action=Marker.DELETEALL)
    out.markers.append(clear)
    lines = _marker(stamp_ns, frame_id, MARKER_NS_BONES, 0, Marker.LINE_LIST, _BONE_RGBA)
    lines.scale.x = 0.015
    lines.points = _points(np.array([j[i] for ab in bones for i in ab]).reshape(-1, 3))
    out.markers.append(lines)
    quats = rotation_to_quaternion(rot) if len(rot) else np.zeros((0, 4))
    for k in range(c.shape[0]):
        m = _marker(stamp_ns, frame_id, MARKER_NS_BODY, k, Marker.SPHERE, _BODY_RGBA)
        m.pose = _pose_msg(c[k], quats[k])
        m.scale.x, m.scale.y, m.scale.z = (2.0 * float(v) for v in rad[k])
        out.markers.append(m)
    if club is not None:
        cl = np.asarray(club, float)
        if cl.shape != (2, 3):
            raise ValueError(f"club must have shape (2, 3) (grip, head), got {cl.shape}")
        m = _marker(stamp_ns, frame_id, MARKER_NS_CLUB, 0, Marker.LINE_STRIP, _CLUB_RGBA)
        m.scale.x = 0.01
        m.points = _points(cl)
        out.markers.append(m)
    return out


# --- diagnostics -----------------------------------------------------------------------------------

LEVELS = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR,
          3: DiagnosticStatus.STALE}


def diagnostics_msg(stamp_ns: int, node_name: str, level: int, message: str,
                    values: Mapping[str, float | str]) -> DiagnosticArray:
    """One-status DiagnosticArray; ``level`` 0 OK, 1 WARN, 2 ERROR, 3 STALE."""
    if level not in LEVELS:
        raise ValueError(f"diagnostic level must be 0..3 (OK, WARN, ERROR, STALE), got {level}")
    st = DiagnosticStatus(level=LEVELS[level], name=node_name, message=message,
                          hardware_id=node_name)
    st.values = [KeyValue(key=str(k), value=(f"{v:.6g}" if isinstance(v, float) else str(v)))
                 for k, v in values.items()]
    return DiagnosticArray(header=header(stamp_ns, ""), status=[st])


def end_of_stream_values(msg: DiagnosticArray) -> dict[str, str] | None:
    """The values (key -> string) of bag_player's end-of-stream marker, the status named
    ``contract.END_OF_STREAM``, in a /diagnostics message; None when the message carries none.
    Its keys: 'images' (count) and 'last_image_stamp_ns'; each reader decides what a bad value means."""
    for st in msg.status:
        if st.name == END_OF_STREAM:
            return {kv.key: kv.value for kv in st.values}
    return None
