"""Canonical golfer skeleton, forward kinematics, and the mapping of mocap rigs onto it.

Frames and units
----------------
* World frame ``golfer`` (REP-103, z up, metres). For a right-handed golfer at address: x toward the
  target, the golfer faces -y (y points behind the golfer), origin on the floor (lowest toe) between the
  ankles at address. Mocap clips are normalised into this frame by :mod:`golf_tracking.core.mocap.swings`.
* Rest pose (all joint rotations identity, root rotation identity): a T-pose facing +x, left +y, up +z
  (the CMU/cgspeed T-pose with its BVH axes mapped Z->x, X->y, Y->z).
* FK convention: ``W_j = W_parent(j) @ R_j`` (world orientation of joint j's frame) and
  ``p_j = p_parent(j) + W_parent(j) @ offset_j``; for the root ``W_0 = root_rotation @ R_0`` and
  ``p_0 = root_position``. ``R_0`` is normally identity (the motion model keeps it so).

Joints (26) and DOF
-------------------
The joints are the CMU subject-64 skeleton as both BVH rigs give it, with constant channels dropped
(the hip joints ``LHipJoint``/``RHipJoint`` and the collars never move in the data) and the hand's two
coincident rotations (``LeftHand`` + ``LeftFingerBase``) merged into ``*_wrist``. Leaves (``*_toe_tip``,
``head_top``, ``head``, ``*_hand``) carry no DOF. ``lower_back`` sits at the pelvis point and
``lower_neck`` at the chest point (zero-length bones: the data rotates the spine and neck there).
``head`` is the centre of the head (midway skull base -> top), ``upper_neck`` the skull base.

DOF: root 6 (position + orientation) + 3 rotations at each of the 20 articulated joints
(:data:`ARTICULATED`) = 66.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.bvh import BvhMotion
from golf_tracking.core.mocap.errors import MocapError

__all__ = [
    "ARTICULATED",
    "ARTICULATED_INDEX",
    "BONES",
    "BVH_TO_CANONICAL",
    "BVH_UNIT_M",
    "CGSPEED_JOINTS",
    "DEFAULT_OFFSETS",
    "JOINT_INDEX",
    "JOINT_NAMES",
    "LEAVES",
    "MIRROR_BODY",
    "MIRROR_INDEX",
    "MIRROR_WORLD",
    "NUM_JOINTS",
    "PARENTS",
    "VARIANT_JOINT_NAMES",
    "MotionClip",
    "Skeleton",
    "bvh_joint_positions",
    "clip_from_bvh",
    "detect_rig",
    "forward_kinematics",
    "identity_rotations",
    "mirror_clip",
    "mirror_rotations",
    "mirror_skeleton",
]

JOINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip", "left_knee", "left_ankle", "left_toe", "left_toe_tip",
    "right_hip", "right_knee", "right_ankle", "right_toe", "right_toe_tip",
    "lower_back", "spine", "chest", "lower_neck", "neck", "upper_neck", "head", "head_top",
    "left_shoulder", "left_elbow", "left_wrist", "left_hand",
    "right_shoulder", "right_elbow", "right_wrist", "right_hand",
)
_PARENT_NAMES: dict[str, str] = {
    "left_hip": "pelvis", "left_knee": "left_hip", "left_ankle": "left_knee",
    "left_toe": "left_ankle", "left_toe_tip": "left_toe",
    "right_hip": "pelvis", "right_knee": "right_hip", "right_ankle": "right_knee",
    "right_toe": "right_ankle", "right_toe_tip": "right_toe",
    "lower_back": "pelvis", "spine": "lower_back", "chest": "spine", "lower_neck": "chest",
    "neck": "lower_neck", "upper_neck": "neck", "head": "upper_neck", "head_top": "upper_neck",
    "left_shoulder": "chest", "left_elbow": "left_shoulder", "left_wrist": "left_elbow",
    "left_hand": "left_wrist",
    "right_shoulder": "chest", "right_elbow": "right_shoulder", "right_wrist": "right_elbow",
    "right_hand": "right_wrist",
}
NUM_JOINTS = len(JOINT_NAMES)
JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(JOINT_NAMES)}
PARENTS: tuple[int, ...] = tuple(
    -1 if n == "pelvis" else JOINT_INDEX[_PARENT_NAMES[n]] for n in JOINT_NAMES
)
LEAVES: tuple[str, ...] = ("left_toe_tip", "right_toe_tip", "head", "head_top", "left_hand", "right_hand")
#: Joints whose rotation is a model DOF (3 each), in JOINT_NAMES order (root excluded).
ARTICULATED: tuple[str, ...] = tuple(n for n in JOINT_NAMES[1:] if n not in LEAVES)
ARTICULATED_INDEX: NDArray[np.int64] = np.array([JOINT_INDEX[n] for n in ARTICULATED], dtype=np.int64)
#: Index of each joint's mirror twin (left <-> right), used for left-handed golfers.
MIRROR_INDEX: NDArray[np.int64] = np.array(
    [
        JOINT_INDEX[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
        for n in JOINT_NAMES
    ],
    dtype=np.int64,
)
#: Bones with non-zero length as (parent, child) index pairs, for drawing and the body model.
BONES: tuple[tuple[int, int], ...] = tuple(
    (PARENTS[j], j) for j in range(1, NUM_JOINTS)
    if JOINT_NAMES[j] not in ("lower_back", "lower_neck", "head")
)

#: One CMU BVH unit in metres ((1/0.45) inch).
BVH_UNIT_M = 0.0254 / 0.45
#: BVH (x, y, z) (Y up, character facing +Z) -> canonical rest axes (facing +x, left +y, up +z).
BVH_TO_CANONICAL: FloatArray = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Bone hierarchy with fixed offsets.

    names: joint names (root first), normally :data:`JOINT_NAMES`.
    parents: parent index per joint, -1 for the root; parents precede children.
    offsets: (J, 3) float64, metres, joint position in its parent's frame at rest (row 0 unused).
    """

    names: tuple[str, ...] = JOINT_NAMES
    parents: tuple[int, ...] = PARENTS
    offsets: FloatArray = field(default_factory=lambda: DEFAULT_OFFSETS.copy())

    def __post_init__(self) -> None:
        j = len(self.names)
        off = np.asarray(self.offsets, dtype=np.float64)
        if len(self.parents) != j or off.shape != (j, 3):
            raise MocapError(
                f"Skeleton: {j} names, {len(self.parents)} parents, offsets shape {off.shape}; "
                f"expected ({j}, 3)"
            )
        for i, p in enumerate(self.parents):
            if (i == 0) != (p == -1) or p >= i:
                raise MocapError(f"Skeleton: joint {self.names[i]!r} has parent {p}; the root must "
                                 "be first and parents must precede children")
        if not np.all(np.isfinite(off)):
            raise MocapError("Skeleton: offsets must be finite")
        object.__setattr__(self, "offsets", off)

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"joint {name!r} not in skeleton") from None

    @cached_property
    def levels(self) -> tuple[tuple[NDArray[np.int64], NDArray[np.int64]], ...]:
        """Joints grouped by depth (excluding the root) as (joint indices, parent indices)."""
        depth = [0] * self.num_joints
        for i in range(1, self.num_joints):
            depth[i] = depth[self.parents[i]] + 1
        out = []
        for d in range(1, max(depth) + 1):
            idx = np.array([i for i in range(self.num_joints) if depth[i] == d], dtype=np.int64)
            out.append((idx, np.array([self.parents[i] for i in idx], dtype=np.int64)))
        return tuple(out)

    @property
    def bone_lengths(self) -> FloatArray:
        """(J,) float64 metres, length of the offset of each joint (0 for the root)."""
        return np.asarray(np.linalg.norm(self.offsets, axis=1))

    def scaled(self, scale: float) -> Skeleton:
        """Same skeleton with every offset multiplied by ``scale`` (body size)."""
        if not (np.isfinite(scale) and scale > 0):
            raise MocapError(f"Skeleton.scaled: scale must be > 0, got {scale}")
        return Skeleton(self.names, self.parents, self.offsets * float(scale))

    def height(self) -> float:
        """Vertical extent of the rest T-pose (legs slightly apart), metres: lowest toe to head top."""
        pos, _ = forward_kinematics(self, np.zeros(3), np.eye(3), identity_rotations(self.num_joints))
        return float(pos[:, 2].max() - pos[:, 2].min())


def identity_rotations(num_joints: int = NUM_JOINTS, lead: tuple[int, ...] = ()) -> FloatArray:
    """(*lead, J, 3, 3) identity rotations."""
    return np.broadcast_to(np.eye(3), (*lead, num_joints, 3, 3)).copy()


def forward_kinematics(
    skeleton: Skeleton,
    root_position: FloatArray,
    root_rotation: FloatArray,
    joint_rotations: FloatArray,
    offsets: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Joint positions and frames.

    root_position: (..., 3) metres, pelvis position in the world frame.
    root_rotation: (..., 3, 3) pelvis orientation in the world frame (rest axes -> world).
    joint_rotations: (..., J, 3, 3) local rotations (index 0 composes with root_rotation).
    offsets: optional (J, 3) metres replacing ``skeleton.offsets`` (same hierarchy; used by IK).
    Leading dims broadcast (frames, windows, ...).
    Returns positions (..., J, 3) metres and frames (..., J, 3, 3) (world orientation of each joint,
    columns = joint axes in the world), both in the world frame of ``root_position``.
    """
    rp = np.asarray(root_position, dtype=np.float64)
    rr = np.asarray(root_rotation, dtype=np.float64)
    jr = np.asarray(joint_rotations, dtype=np.float64)
    j = skeleton.num_joints
    if rp.shape[-1:] != (3,) or rr.shape[-2:] != (3, 3) or jr.shape[-3:] != (j, 3, 3):
        raise MocapError(
            f"forward_kinematics: got root_position {rp.shape}, root_rotation {rr.shape}, "
            f"joint_rotations {jr.shape}; expected (...,3), (...,3,3), (...,{j},3,3)"
        )
    lead = np.broadcast_shapes(rp.shape[:-1], rr.shape[:-2], jr.shape[:-3])
    off = skeleton.offsets if offsets is None else np.asarray(offsets, dtype=np.float64)
    # homogeneous local transforms [R_j | offset_j], joint axis first so that each depth level is one
    # gather + one batched matmul
    tf = np.zeros((j, *lead, 4, 4))
    tf[..., :3, :3] = np.moveaxis(np.broadcast_to(jr, (*lead, j, 3, 3)), -3, 0)
    tf[..., :3, 3] = off.reshape(j, *([1] * len(lead)), 3)
    tf[..., 3, 3] = 1.0
    tf[0, ..., :3, :3] = rr @ tf[0, ..., :3, :3]
    tf[0, ..., :3, 3] = rp
    for idx, par in skeleton.levels:
        tf[idx] = tf[par] @ tf[idx]
    world = np.moveaxis(tf, 0, -3)
    return world[..., :3, 3], world[..., :3, :3]


# --------------------------------------------------------------------------------------------------
# Mocap clips in canonical form


@dataclass(frozen=True, eq=False)
class MotionClip:
    """A joint-angle motion on the canonical skeleton.

    skeleton: the performer's skeleton (offsets in metres).
    root_positions: (F, 3) float64 metres, world frame.
    root_rotations: (F, 3, 3) float64, world frame.
    joint_rotations: (F, J, 3, 3) float64 local rotations (row 0 identity).
    frame_rate: frames per second.
    source: file the clip came from.
    handedness: "right" or "left".
    club: optional (F, 2, 3) metres, measured grip and head points (C3D captures), world frame.
    fit_residual_mm: optional RMS marker fit residual of IK clips, mm.
    """

    skeleton: Skeleton
    root_positions: FloatArray
    root_rotations: FloatArray
    joint_rotations: FloatArray
    frame_rate: float
    source: str = ""
    handedness: str = "right"
    club: FloatArray | None = None
    fit_residual_mm: float | None = None

    def __post_init__(self) -> None:
        f = self.root_positions.shape[0]
        j = self.skeleton.num_joints
        if (self.root_positions.shape != (f, 3) or self.root_rotations.shape != (f, 3, 3)
                or self.joint_rotations.shape != (f, j, 3, 3)):
            raise MocapError(
                f"MotionClip {self.source!r}: shapes root_positions {self.root_positions.shape}, "
                f"root_rotations {self.root_rotations.shape}, joint_rotations "
                f"{self.joint_rotations.shape} do not agree (F={f}, J={j})"
            )
        if self.club is not None and self.club.shape != (f, 2, 3):
            raise MocapError(f"MotionClip {self.source!r}: club shape {self.club.shape} != ({f}, 2, 3)")
        if self.handedness not in ("right", "left"):
            raise MocapError(f"handedness must be 'right' or 'left', got {self.handedness!r}")
        if not self.frame_rate > 0:
            raise MocapError(f"frame_rate must be > 0, got {self.frame_rate}")

    @property
    def num_frames(self) -> int:
        return int(self.root_positions.shape[0])

    def positions(self) -> FloatArray:
        """(F, J, 3) joint positions, metres, world frame."""
        return forward_kinematics(self.skeleton, self.root_positions, self.root_rotations,
                                  self.joint_rotations)[0]

    def slice(self, start: int, stop: int) -> MotionClip:
        """Frames [start, stop)."""
        return MotionClip(
            self.skeleton, self.root_positions[start:stop], self.root_rotations[start:stop],
            self.joint_rotations[start:stop], self.frame_rate, self.source, self.handedness,
            None if self.club is None else self.club[start:stop], self.fit_residual_mm,
        )

    def transformed(self, rotation: FloatArray, translation: FloatArray) -> MotionClip:
        """Clip moved rigidly in the world: x -> rotation @ x + translation."""
        r = np.asarray(rotation, dtype=np.float64)
        t = np.asarray(translation, dtype=np.float64)
        club = None if self.club is None else self.club @ r.T + t
        return MotionClip(
            self.skeleton, self.root_positions @ r.T + t, r @ self.root_rotations,
            self.joint_rotations, self.frame_rate, self.source, self.handedness, club,
            self.fit_residual_mm,
        )


#: Reflection of the golfer frame used for mirroring (x -> -x) and of the body's rest axes (y -> -y).
MIRROR_WORLD: FloatArray = np.diag([-1.0, 1.0, 1.0])
MIRROR_BODY: FloatArray = np.diag([1.0, -1.0, 1.0])


def mirror_rotations(joint_rotations: FloatArray) -> FloatArray:
    """Mirror local joint rotations (..., J, 3, 3): swap left/right and reflect in the body's sagittal
    plane (``R' = M_b R_swap M_b``)."""
    r = np.asarray(joint_rotations)[..., MIRROR_INDEX, :, :]
    return np.asarray(MIRROR_BODY @ r @ MIRROR_BODY)


def mirror_skeleton(skeleton: Skeleton) -> Skeleton:
    """Skeleton with left/right swapped and offsets reflected (the mirror-image performer)."""
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets[MIRROR_INDEX] @ MIRROR_BODY)


def mirror_clip(clip: MotionClip) -> MotionClip:
    """The mirror-image swing (right-handed <-> left-handed): world reflected x -> -x.

    A right-handed swing toward +x becomes a left-handed swing of the mirrored performer toward -x;
    the golfer still faces -y.
    """
    club = None if clip.club is None else clip.club @ MIRROR_WORLD
    return MotionClip(
        mirror_skeleton(clip.skeleton),
        clip.root_positions @ MIRROR_WORLD,
        MIRROR_WORLD @ clip.root_rotations @ MIRROR_BODY,
        mirror_rotations(clip.joint_rotations),
        clip.frame_rate,
        clip.source,
        "left" if clip.handedness == "right" else "right",
        club,
        clip.fit_residual_mm,
    )


# --------------------------------------------------------------------------------------------------
# BVH rigs -> canonical


# canonical joint -> (cgspeed BVH joints whose rotations compose into it, position joint)
CGSPEED_JOINTS: dict[str, tuple[tuple[str, ...], str]] = {
    "pelvis": (("Hips",), "Hips"),
    "left_hip": (("LeftUpLeg",), "LeftUpLeg"),
    "left_knee": (("LeftLeg",), "LeftLeg"),
    "left_ankle": (("LeftFoot",), "LeftFoot"),
    "left_toe": (("LeftToeBase",), "LeftToeBase"),
    "left_toe_tip": ((), "LeftToeBase_end"),
    "right_hip": (("RightUpLeg",), "RightUpLeg"),
    "right_knee": (("RightLeg",), "RightLeg"),
    "right_ankle": (("RightFoot",), "RightFoot"),
    "right_toe": (("RightToeBase",), "RightToeBase"),
    "right_toe_tip": ((), "RightToeBase_end"),
    "lower_back": (("LowerBack",), "LowerBack"),
    "spine": (("Spine",), "Spine"),
    "chest": (("Spine1",), "Spine1"),
    "lower_neck": (("Neck",), "Neck"),
    "neck": (("Neck1",), "Neck1"),
    "upper_neck": (("Head",), "Head"),
    "head": ((), "Head_end"),
    "head_top": ((), "Head_end"),
    "left_shoulder": (("LeftArm",), "LeftArm"),
    "left_elbow": (("LeftForeArm",), "LeftForeArm"),
    "left_wrist": (("LeftHand", "LeftFingerBase"), "LeftHand"),
    "left_hand": ((), "LeftHandIndex1"),
    "right_shoulder": (("RightArm",), "RightArm"),
    "right_elbow": (("RightForeArm",), "RightForeArm"),
    "right_wrist": (("RightHand", "RightFingerBase"), "RightHand"),
    "right_hand": ((), "RightHandIndex1"),
}
VARIANT_JOINT_NAMES: dict[str, str] = {
    "LeftUpLeg": "LeftHip", "LeftLeg": "LeftKnee", "LeftFoot": "LeftAnkle", "LeftToeBase": "LeftToe",
    "LeftToeBase_end": "LeftToe_end",
    "RightUpLeg": "RightHip", "RightLeg": "RightKnee", "RightFoot": "RightAnkle",
    "RightToeBase": "RightToe", "RightToeBase_end": "RightToe_end",
    "LowerBack": "lowerback", "Spine": "Chest", "Spine1": "Chest2", "Neck": "lowerneck", "Neck1": "Neck",
    "LeftArm": "LeftShoulder", "LeftForeArm": "LeftElbow", "LeftHand": "LeftWrist",
    "LeftFingerBase": "lhand", "LeftHandIndex1": "LFingers",
    "RightArm": "RightShoulder", "RightForeArm": "RightElbow", "RightHand": "RightWrist",
    "RightFingerBase": "rhand", "RightHandIndex1": "RFingers",
}
# Variant rig: arm offsets below the collars are the cgspeed ones rotated by A (BVH axes):
# d_variant = A @ d_cgspeed, so the same posture has W_cgspeed = W_variant @ A.
_RZ_M90 = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # +X -> -Y
_VARIANT_ARM_A = {"left": _RZ_M90, "right": _RZ_M90.T}  # right: -X -> -Y


def detect_rig(bvh: BvhMotion) -> str:
    """'cgspeed' or 'variant' from the joint names; raises MocapError for unknown rigs."""
    names = set(bvh.names)
    if {"LeftUpLeg", "LeftArm", "Spine1"} <= names:
        return "cgspeed"
    if {"LeftHip", "LeftShoulder", "Chest2", "lhand"} <= names:
        return "variant"
    raise MocapError(
        f"{bvh.source}: unknown BVH rig (joints {sorted(names)[:8]}...); supported: CMU cgspeed and "
        "the re-rigged CMU variant"
    )


def _chain_offset(bvh: BvhMotion, joint: int, ancestor: int) -> FloatArray:
    """Offset of ``joint`` relative to ``ancestor`` when all joints in between have zero offsets
    (checked) - true for the CMU rigs' zero-length helper joints."""
    total = bvh.joints[joint].offset.copy()
    p = bvh.joints[joint].parent
    while p != ancestor:
        if p < 0:
            raise MocapError(f"{bvh.source}: {bvh.joints[ancestor].name} is not an ancestor of "
                             f"{bvh.joints[joint].name}")
        if np.any(bvh.joints[p].offset != 0):
            raise MocapError(f"{bvh.source}: unexpected non-zero offset at {bvh.joints[p].name}")
        total = total + bvh.joints[p].offset
        p = bvh.joints[p].parent
    return total


def clip_from_bvh(bvh: BvhMotion, drop_tpose: bool = True) -> MotionClip:
    """Map a CMU BVH (either rig) onto the canonical skeleton (metres, canonical axes, not yet
    normalised to the golfer frame).

    drop_tpose: drop leading frames whose root rotation channels are exactly zero (cgspeed's added
        T-pose).
    Raises ValueError for rigs that do not fit.
    """
    rig = detect_rig(bvh)
    rename = VARIANT_JOINT_NAMES if rig == "variant" else {}

    def bi(name: str) -> int:
        return bvh.index(rename.get(name, name))

    local = bvh.local_rotations()  # (F, B, 3, 3) BVH axes
    fixed = ("LHipJoint", "RHipJoint") + (
        ("LeftCollar", "RightCollar") if rig == "variant" else ("LeftShoulder", "RightShoulder"))
    for nm in fixed:
        dev = float(np.abs(local[:, bvh.index(nm)] - np.eye(3)).max())
        if dev > 1e-9:
            raise MocapError(f"{bvh.source}: joint {nm} rotates (by up to {dev:.3g}); the canonical "
                             "skeleton treats it as fixed")
    if rig == "variant":
        for side, prefix in (("left", "Left"), ("right", "Right")):
            a = _VARIANT_ARM_A[side]
            short = prefix[0].lower()
            sh = bvh.index(f"{prefix}Shoulder")
            local[:, sh] = local[:, sh] @ a
            for nm in (f"{prefix}Elbow", f"{prefix}Wrist", f"{short}hand"):
                k = bvh.index(nm)
                local[:, k] = a.T @ local[:, k] @ a
    # canonical parents by BVH position joint
    c = BVH_TO_CANONICAL
    offsets = np.zeros((NUM_JOINTS, 3))
    rots = np.tile(np.eye(3), (bvh.num_frames, NUM_JOINTS, 1, 1))
    for ji, name in enumerate(JOINT_NAMES):
        srcs, pos_joint = CGSPEED_JOINTS[name]
        if ji > 0:
            parent_name = JOINT_NAMES[PARENTS[ji]]
            parent_pos_joint = CGSPEED_JOINTS[parent_name][1]
            if rig == "variant" and name.endswith("_hand"):
                # LFingers offset in the variant is the rotated cgspeed one: map back
                off_b = _VARIANT_ARM_A[name.split("_")[0]].T @ _chain_offset(
                    bvh, bi(pos_joint), bi(parent_pos_joint))
            elif rig == "variant" and name.split("_", 1)[-1] in ("elbow", "wrist"):
                off_b = _VARIANT_ARM_A[name.split("_")[0]].T @ bvh.joints[bi(pos_joint)].offset
            else:
                off_b = _chain_offset(bvh, bi(pos_joint), bi(parent_pos_joint))
            if name == "head":
                off_b = 0.5 * off_b
            offsets[ji] = c @ off_b * BVH_UNIT_M
        if srcs:
            r = local[:, bi(srcs[0])]
            for s in srcs[1:]:
                r = r @ local[:, bi(s)]
            rots[:, ji] = c @ r @ c.T
    root_pos = bvh.root_positions() @ c.T * BVH_UNIT_M
    root_rot = rots[:, 0].copy()
    rots[:, 0] = np.eye(3)
    start = 0
    if drop_tpose:
        # cgspeed prepends a T-pose frame; a capture never has the root rotation exactly zero
        root = bvh.joints[0]
        rot_cols = [int(bvh.channel_start[0]) + k for k, ch in enumerate(root.channels)
                    if ch.endswith("rotation")]
        still = np.all(bvh.values[:, rot_cols] == 0.0, axis=1)
        while start < bvh.num_frames and still[start]:
            start += 1
        if start == bvh.num_frames:
            raise MocapError(f"{bvh.source}: every frame is a T-pose")
    skel = Skeleton(JOINT_NAMES, PARENTS, offsets)
    return MotionClip(skel, root_pos[start:], root_rot[start:], rots[start:], bvh.frame_rate,
                      bvh.source)


def bvh_joint_positions(bvh: BvhMotion) -> FloatArray:
    """(F, B, 3) positions of every BVH joint by the file's own FK, metres, canonical axes
    (reference for checking :func:`clip_from_bvh`)."""
    local = bvh.local_rotations()
    f, b = local.shape[:2]
    w = np.empty_like(local)
    p = np.empty((f, b, 3))
    root = bvh.root_positions()
    for i, jt in enumerate(bvh.joints):
        if jt.parent < 0:
            w[:, i] = local[:, i]
            p[:, i] = root
        else:
            w[:, i] = w[:, jt.parent] @ local[:, i]
            p[:, i] = p[:, jt.parent] + w[:, jt.parent] @ jt.offset
    return np.asarray(p @ BVH_TO_CANONICAL.T * BVH_UNIT_M)


#: Subject 64's skeleton (CMU, from 64_08.bvh; every file of the subject has it), metres, rest axes.
DEFAULT_OFFSETS: FloatArray = np.array(
    [
        [0.000000, 0.000000, 0.000000],  # pelvis
        [0.044494, 0.089273, -0.102668],  # left_hip
        [0.000000, 0.143016, -0.392933],  # left_knee
        [0.000000, 0.148736, -0.408650],  # left_ankle
        [0.115909, 0.007967, -0.021890],  # left_toe
        [0.059573, 0.000000, 0.000000],  # left_toe_tip
        [0.044494, -0.062731, -0.102668],  # right_hip
        [0.000000, -0.145848, -0.400714],  # right_knee
        [0.000000, -0.150381, -0.413169],  # right_ankle
        [0.119727, -0.010629, -0.029204],  # right_toe
        [0.062001, 0.000000, 0.000000],  # right_toe_tip
        [0.000000, 0.000000, 0.000000],  # lower_back
        [-0.004983, -0.000853, 0.111736],  # spine
        [-0.002444, 0.004710, 0.111384],  # chest
        [0.000000, 0.000000, 0.000000],  # lower_neck
        [0.017637, 0.000316, 0.099481],  # neck
        [-0.017229, -0.003957, 0.101800],  # upper_neck
        [-0.003925, -0.000673, 0.051801],  # head
        [-0.007849, -0.001346, 0.103602],  # head_top
        [-0.034002, 0.180999, 0.073466],  # left_shoulder
        [0.000000, 0.279774, 0.000000],  # left_elbow
        [0.000000, 0.190882, 0.000000],  # left_wrist
        [0.000000, 0.037418, 0.000000],  # left_hand
        [-0.034411, -0.173215, 0.076015],  # right_shoulder
        [0.000000, -0.286944, 0.000000],  # right_elbow
        [0.000000, -0.189644, 0.000000],  # right_wrist
        [0.000000, -0.046327, 0.000000],  # right_hand
    ]
)
