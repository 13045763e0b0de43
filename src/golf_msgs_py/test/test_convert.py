"""Round trip of every converter, with the contract's field mappings checked on the wire side."""

from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from golf_msgs_py import contract
from golf_msgs_py import convert as cv
from golf_msgs_py.types import (
    CameraIntrinsics,
    JointAngles,
    Keypoints,
    NamedScalars,
    PhaseEvent,
    Points3D,
    Pose,
)

RNG = np.random.default_rng(3)
STAMP = 1_700_000_000_123_456_789


def _wire(msg: Any) -> Any:
    """Through CDR and back, so the test covers what actually travels."""
    return deserialize_message(serialize_message(msg), type(msg))


def _random_rotations(n: int) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, STAMP])
def test_stamp_round_trip(ns: int) -> None:
    t = cv.ns_to_stamp(ns)
    assert isinstance(t, Time) and 0 <= t.nanosec < 1_000_000_000
    assert cv.stamp_to_ns(t) == ns


def test_negative_stamp_rejected() -> None:
    with pytest.raises(ValueError, match="-5"):
        cv.ns_to_stamp(-5)


def test_keypoints_round_trip_and_mapping() -> None:
    uv = RNG.uniform(0, 640, size=(3, 2))
    uv[1] = np.nan  # a lost keypoint
    conf = np.array([0.9, 0.0, 0.4])
    kp = Keypoints(STAMP, "camera_optical", ("head", "left_knee", "right_knee"), uv, conf)
    msg = _wire(cv.keypoints_to_msg(kp))
    assert list(msg.name) == ["head", "left_knee", "right_knee"]
    assert msg.position[0] == uv[0, 0] and msg.velocity[2] == uv[2, 1] and msg.effort[2] == 0.4
    back = cv.msg_to_keypoints(msg)
    assert back.stamp_ns == STAMP and back.frame_id == "camera_optical" and back.names == kp.names
    np.testing.assert_array_equal(back.uv, uv)
    np.testing.assert_array_equal(back.confidence, kp.confidence)
    assert back.get("right_knee")[1] == 0.4
    with pytest.raises(KeyError, match="nose"):
        back.get("nose")


def test_keypoints_bad_message() -> None:
    msg = JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[1.0], effort=[1.0, 1.0])
    with pytest.raises(ValueError, match="2 names, 2/1/2"):
        cv.msg_to_keypoints(msg)


def test_keypoints_shape_checked() -> None:
    with pytest.raises(ValueError, match=r"uv must have shape \(2, 2\)"):
        Keypoints(0, "", ("a", "b"), np.zeros((3, 2)), np.zeros(2))


def test_empty_keypoints() -> None:
    kp = Keypoints(5, "f", (), np.zeros((0, 2)), np.zeros(0))
    back = cv.msg_to_keypoints(_wire(cv.keypoints_to_msg(kp)))
    assert back.names == () and back.uv.shape == (0, 2)


def test_scalars_round_trip() -> None:
    s = NamedScalars(STAMP, "camera_optical", ("alpha_0", "alpha_1", "mu"), np.array([0.5, -1.25, 0.3]))
    back = cv.msg_to_scalars(_wire(cv.scalars_to_msg(s)))
    assert back.as_dict() == {"alpha_0": 0.5, "alpha_1": -1.25, "mu": 0.3}
    assert back.stamp_ns == STAMP
    with pytest.raises(ValueError, match="2 names but 1 positions"):
        cv.msg_to_scalars(JointState(name=["a", "b"], position=[1.0]))


def test_joint_angles_round_trip() -> None:
    names = tuple(f"j{i}" for i in range(20))
    q = RNG.uniform(-np.pi, np.pi, 20)
    back = cv.msg_to_joint_angles(_wire(cv.joint_angles_to_msg(JointAngles(STAMP, "golfer", names, q))))
    assert back.names == names and back.frame_id == "golfer"
    np.testing.assert_array_equal(back.positions, q)


def test_intrinsics_round_trip() -> None:
    c = CameraIntrinsics(640, 480, 812.5, 810.0, 319.5, 239.5, "camera_optical")
    msg = _wire(cv.intrinsics_to_msg(c, stamp_ns=STAMP))
    assert msg.distortion_model == "plumb_bob" and list(msg.d) == [0.0] * 5
    assert msg.p[2] == 319.5 and msg.p[3] == 0.0 and msg.k[4] == 810.0
    back = cv.msg_to_intrinsics(msg)
    assert back == c
    np.testing.assert_array_equal(back.K, c.K)
    msg.k = [0.0] * 9  # some drivers fill only P
    assert cv.msg_to_intrinsics(msg) == c


def test_intrinsics_validation() -> None:
    with pytest.raises(ValueError, match="focal"):
        CameraIntrinsics(640, 480, 0.0, 1.0, 0, 0, "")
    with pytest.raises(ValueError, match="0x480"):
        CameraIntrinsics(0, 480, 1.0, 1.0, 0, 0, "")


def test_phase_round_trip() -> None:
    p = PhaseEvent(STAMP, "impact", STAMP - 33_000_000)
    msg = _wire(cv.phase_to_msg(p))
    assert msg.source == "impact" and cv.stamp_to_ns(msg.time_ref) == STAMP - 33_000_000
    assert cv.msg_to_phase(msg) == p


def test_pose_round_trip() -> None:
    q = RNG.normal(size=4)
    p = Pose(STAMP, "camera_optical", np.array([0.1, -0.2, 3.5]), q)
    assert abs(np.linalg.norm(p.quaternion_xyzw) - 1) < 1e-15
    back = cv.msg_to_pose(_wire(cv.pose_to_msg(p)))
    np.testing.assert_array_equal(back.position, p.position)
    np.testing.assert_array_equal(back.quaternion_xyzw, p.quaternion_xyzw)
    with pytest.raises(ValueError, match="non-zero quaternion"):
        Pose(0, "", np.zeros(3), np.zeros(4))


def test_points3d_round_trip() -> None:
    pos = RNG.normal(size=(17, 3))
    back = cv.msg_to_points3d(_wire(cv.points3d_to_msg(Points3D(STAMP, "camera_optical", pos))))
    np.testing.assert_array_equal(back.positions, pos)
    np.testing.assert_array_equal(back.quaternions_xyzw, np.tile([0, 0, 0, 1.0], (17, 1)))
    quats = cv.rotation_to_quaternion(_random_rotations(17))
    back = cv.msg_to_points3d(_wire(cv.points3d_to_msg(Points3D(STAMP, "x", pos, quats))))
    np.testing.assert_array_equal(back.quaternions_xyzw, quats)
    with pytest.raises(ValueError, match=r"\(17, 4\)"):
        Points3D(0, "", pos, np.zeros((3, 4)))


def test_rotation_to_quaternion_matches_matrix() -> None:
    rots = _random_rotations(500)
    # include the numerically awkward half-turns about each axis
    rots = np.concatenate([rots, np.diag([1.0, -1, -1])[None], np.diag([-1.0, 1, -1])[None],
                           np.diag([-1.0, -1, 1])[None], np.eye(3)[None]])
    q = cv.rotation_to_quaternion(rots)
    x, y, z, w = q.T
    rebuilt = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)
    np.testing.assert_allclose(rebuilt, rots, atol=1e-12)
    assert (q[:, 3] >= 0).all()


def test_markers_from_body() -> None:
    joints = RNG.normal(size=(4, 3))
    bones = [(0, 1), (1, 2), (1, 3)]
    rots = _random_rotations(2)
    msg = _wire(cv.markers_from_body(STAMP, "camera_optical", joints, bones, joints[:2], rots,
                                     [[0.1, 0.2, 0.3], [0.05, 0.05, 0.4]], joints[2:4]))
    kinds = [m.type for m in msg.markers]
    assert msg.markers[0].action == Marker.DELETEALL
    assert kinds[1:] == [Marker.LINE_LIST, Marker.SPHERE, Marker.SPHERE, Marker.LINE_STRIP]
    lines = msg.markers[1]
    assert len(lines.points) == 6 and lines.points[5].z == joints[3, 2]
    sph = msg.markers[3]
    assert (sph.scale.x, sph.scale.y, sph.scale.z) == (0.1, 0.1, 0.8)
    o = sph.pose.orientation
    np.testing.assert_allclose([o.x, o.y, o.z, o.w], cv.rotation_to_quaternion(rots[1]))
    assert all(cv.stamp_to_ns(m.header.stamp) == STAMP for m in msg.markers)
    assert len({(m.ns, m.id) for m in msg.markers[1:]}) == 4  # unique ids per namespace
    no_club = cv.markers_from_body(STAMP, "f", joints, bones, joints[:2], rots, np.ones((2, 3)))
    assert [m.type for m in no_club.markers][-1] == Marker.SPHERE
    with pytest.raises(ValueError, match="outside the 4 joints"):
        cv.markers_from_body(0, "f", joints, [(0, 4)], joints[:2], rots, np.ones((2, 3)))
    with pytest.raises(ValueError, match="disagree"):
        cv.markers_from_body(0, "f", joints, bones, joints[:3], rots, np.ones((2, 3)))


def test_diagnostics_msg() -> None:
    msg = _wire(cv.diagnostics_msg(STAMP, "club_tracker", 1, "slow", {"proc_ms_mean": 12.345678,
                                                                      "frames": 10, "mode": "x"}))
    st = msg.status[0]
    assert st.level == DiagnosticStatus.WARN and st.name == "club_tracker" and st.message == "slow"
    assert {kv.key: kv.value for kv in st.values} == {"proc_ms_mean": "12.3457", "frames": "10",
                                                       "mode": "x"}
    with pytest.raises(ValueError, match="got 7"):
        cv.diagnostics_msg(0, "n", 7, "", {})


def test_end_of_stream_values() -> None:
    marker = _wire(cv.diagnostics_msg(STAMP, contract.END_OF_STREAM, 0, "end of stream",
                                      {"images": 78, "last_image_stamp_ns": str(STAMP)}))
    assert cv.end_of_stream_values(marker) == {"images": "78", "last_image_stamp_ns": str(STAMP)}
    other = _wire(cv.diagnostics_msg(STAMP, "club_tracker", 0, "ok", {"images": 78}))
    assert cv.end_of_stream_values(other) is None
