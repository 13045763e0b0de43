"""Canonical skeleton, FK against hand-computed poses, rig mapping and mirroring."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.bvh import read_bvh
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.skeleton import (
    ARTICULATED,
    CGSPEED_JOINTS,
    JOINT_INDEX,
    JOINT_NAMES,
    MIRROR_WORLD,
    PARENTS,
    VARIANT_JOINT_NAMES,
    Skeleton,
    bvh_joint_positions,
    clip_from_bvh,
    detect_rig,
    forward_kinematics,
    identity_rotations,
    mirror_clip,
)
from golf_tracking.core.paths import data_path


def rz(deg: float) -> np.ndarray:
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


def chain() -> Skeleton:
    # root -> a (1 m along x) -> b (0.5 m along x) -> c (0.25 m along y)
    return Skeleton(("root", "a", "b", "c"), (-1, 0, 1, 2),
                    np.array([[0, 0, 0], [1.0, 0, 0], [0.5, 0, 0], [0, 0.25, 0]]))


def test_required_joints_and_dof() -> None:
    assert JOINT_NAMES[0] == "pelvis" and PARENTS[0] == -1
    for n in ("head", "neck", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
              "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist"):
        assert n in JOINT_INDEX
    assert 6 + 3 * len(ARTICULATED) == 66
    assert all(p < i for i, p in enumerate(PARENTS))


def test_fk_hand_computed() -> None:
    sk = chain()
    rots = identity_rotations(4)
    rots[1] = rz(90)  # joint a turns b and c by 90 deg about z
    rots[2] = rz(-90)
    pos, frames = forward_kinematics(sk, np.array([1.0, 2.0, 3.0]), rz(90), rots)
    # root yaw 90: a at root + (0, 1, 0); a's frame = 180 deg: b at a + (-0.5, 0, 0); b's frame = 90 deg:
    # c at b + Rz(90) (0, 0.25, 0) = b + (-0.25, 0, 0)
    np.testing.assert_allclose(pos, np.array([[1, 2, 3], [1, 3, 3], [0.5, 3, 3], [0.25, 3, 3]]), atol=1e-12)
    np.testing.assert_allclose(frames[1], rz(180), atol=1e-12)
    np.testing.assert_allclose(frames[3], rz(90), atol=1e-12)


def test_fk_vectorised_matches_single() -> None:
    rng = np.random.default_rng(3)
    sk = Skeleton()
    rots = Rotation.random(2 * 3 * len(JOINT_NAMES), random_state=4).as_matrix().reshape(2, 3, -1, 3, 3)
    rp = rng.normal(size=(2, 3, 3))
    rr = Rotation.random(6, random_state=5).as_matrix().reshape(2, 3, 3, 3)
    pos, frames = forward_kinematics(sk, rp, rr, rots)
    assert pos.shape == (2, 3, len(JOINT_NAMES), 3) and frames.shape == (2, 3, len(JOINT_NAMES), 3, 3)
    p1, f1 = forward_kinematics(sk, rp[1, 2], rr[1, 2], rots[1, 2])
    np.testing.assert_allclose(pos[1, 2], p1, atol=1e-12)
    np.testing.assert_allclose(frames[1, 2], f1, atol=1e-12)
    # bone lengths are preserved by any rotations
    d = np.linalg.norm(pos[..., 1:, :] - pos[..., np.array(PARENTS[1:]), :], axis=-1)
    np.testing.assert_allclose(d, np.broadcast_to(sk.bone_lengths[1:], d.shape), atol=1e-12)


def test_fk_bad_shapes() -> None:
    with pytest.raises(MocapError, match="joint_rotations"):
        forward_kinematics(Skeleton(), np.zeros(3), np.eye(3), identity_rotations(5))
    with pytest.raises(MocapError, match="offsets shape"):
        Skeleton(offsets=np.zeros((3, 3)))
    with pytest.raises(MocapError, match="scale"):
        Skeleton().scaled(0.0)


def test_default_skeleton_size() -> None:
    sk = Skeleton()
    assert 1.4 < sk.height() < 1.6  # T-pose extent, legs apart (subject 64 stands ~1.55 m)
    assert sk.scaled(1.1).height() == pytest.approx(1.1 * sk.height())


@pytest.mark.parametrize("name", ["64_08.bvh", "64_11.bvh", "variant_rig/64_04.bvh", "variant_rig/64_07.bvh"])
def test_rig_mapping_reproduces_file_fk(name: str) -> None:
    bvh = read_bvh(data_path("cmu_golf", *name.split("/")))
    clip = clip_from_bvh(bvh, drop_tpose=False)
    ours = clip.positions()
    theirs = bvh_joint_positions(bvh)
    rename = VARIANT_JOINT_NAMES if detect_rig(bvh) == "variant" else {}
    for j, n in enumerate(JOINT_NAMES):
        src = CGSPEED_JOINTS[n][1]
        ref = theirs[:, bvh.index(rename.get(src, src))]
        if n == "head":
            ref = 0.5 * (ref + theirs[:, bvh.index("Head")])
        np.testing.assert_allclose(ours[:, j], ref, atol=1e-9, err_msg=n)
    # both rigs give the same subject-64 skeleton
    np.testing.assert_allclose(clip.skeleton.offsets, Skeleton().offsets, atol=1e-6)


def test_tpose_frame_dropped() -> None:
    assert clip_from_bvh(read_bvh(data_path("cmu_golf", "64_08.bvh"))).num_frames == 364
    assert clip_from_bvh(read_bvh(data_path("cmu_golf", "variant_rig", "64_04.bvh"))).num_frames == 412


def test_unknown_rig() -> None:
    from golf_tracking.core.mocap.bvh import parse_bvh

    bvh = parse_bvh("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                    "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n")
    with pytest.raises(MocapError, match="unknown BVH rig"):
        clip_from_bvh(bvh)


def test_mirror_clip_mirrors_positions() -> None:
    clip = clip_from_bvh(read_bvh(data_path("cmu_golf", "variant_rig", "64_05.bvh"))).slice(100, 110)
    mir = mirror_clip(clip)
    assert mir.handedness == "left"
    p, q = clip.positions(), mir.positions()
    swap = [JOINT_INDEX[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
            for n in JOINT_NAMES]
    np.testing.assert_allclose(q, p[:, swap] @ MIRROR_WORLD, atol=1e-12)
    back = mirror_clip(mir)
    np.testing.assert_allclose(back.joint_rotations, clip.joint_rotations, atol=1e-12)


@pytest.mark.parametrize("variant", ["64_04.bvh", "64_05.bvh", "64_07.bvh"])
def test_variant_rig_swings_look_like_the_cgspeed_one(variant: str) -> None:
    """Same golfer, same motion, two rigs: after normalisation the time-aligned joint positions of every
    variant-rig swing stay within a few cm of the cgspeed swing (arms included)."""
    from golf_tracking.core.mocap.swings import load_swing
    from golf_tracking.core.model.timewarp import normalised_clip

    kt = np.array([0.0, 0.45, 0.7, 1.0])
    a = load_swing(data_path("cmu_golf", "64_08.bvh"))
    b = load_swing(data_path("cmu_golf", "variant_rig", variant))
    pa = normalised_clip(a.clip, a.keys, kt, 100).positions()
    pb = normalised_clip(b.clip, b.keys, kt, 100).positions()
    err = np.linalg.norm(pa - pb, axis=-1)
    assert err.mean() < 0.06
    arms = [JOINT_INDEX[n] for n in ("left_elbow", "right_elbow", "left_wrist", "right_wrist")]
    assert err[:, arms].mean() < 0.12
