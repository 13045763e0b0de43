"""Volumetric body (ellipsoids on the skeleton) and the club rigidly attached to the lead hand.

Each part is an ellipsoid spanning the segment between two joints ``a`` and ``b`` that are rigid in
the frame of joint ``frame`` (a bone, or two siblings such as the hips). Its third axis runs along the
segment, its first axis is the frame's x axis (forward at rest) made perpendicular, and its radii are
``(r1, r2, |ab|/2 + pad)``; ``r1, r2, pad`` are given for subject 64 (rest height 1.47 m) and scale with the
skeleton's size (``Skeleton.scaled``) and the ``girth`` factor (thickness only).

The club: grip point ``g`` at the lead hand point (left for a right-handed golfer) and head
``g + length * F @ d(mu)`` where ``F`` is the grip frame of :func:`hands_frame` (lead forearm + trail
wrist; twist-free) and ``d(mu)`` the shaft direction in that frame at normalised swing time ``mu``,
measured on the GEARS captures (club markers) and stored with the full-swing model
(``MotionModel.club()``); without ``mu`` the address direction is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.skeleton import DEFAULT_OFFSETS, JOINT_INDEX, Skeleton
from golf_tracking.core.model.errors import ModelError

__all__ = [
    "NUM_PARTS",
    "PART_NAMES",
    "BodyModel",
    "ClubModel",
    "body_model",
    "club_points",
    "ellipsoids",
    "hands_frame",
]

# name, frame joint, a, b, r1 (forward-ish), r2, pad along (metres, subject 64)
_PARTS: tuple[tuple[str, str, str, str, float, float, float], ...] = (
    ("pelvis", "pelvis", "left_hip", "right_hip", 0.10, 0.10, 0.075),
    ("abdomen", "lower_back", "lower_back", "spine", 0.10, 0.14, 0.04),
    ("thorax", "spine", "spine", "chest", 0.11, 0.16, 0.07),
    ("shoulders", "chest", "left_shoulder", "right_shoulder", 0.08, 0.06, 0.03),
    ("lower_neck", "lower_neck", "lower_neck", "neck", 0.05, 0.05, 0.02),
    ("neck", "neck", "neck", "upper_neck", 0.045, 0.045, 0.02),
    ("head", "upper_neck", "upper_neck", "head_top", 0.095, 0.08, 0.05),
    ("left_upper_arm", "left_shoulder", "left_shoulder", "left_elbow", 0.05, 0.05, 0.02),
    ("left_forearm", "left_elbow", "left_elbow", "left_wrist", 0.04, 0.04, 0.015),
    ("left_hand", "left_wrist", "left_wrist", "left_hand", 0.045, 0.025, 0.04),
    ("right_upper_arm", "right_shoulder", "right_shoulder", "right_elbow", 0.05, 0.05, 0.02),
    ("right_forearm", "right_elbow", "right_elbow", "right_wrist", 0.04, 0.04, 0.015),
    ("right_hand", "right_wrist", "right_wrist", "right_hand", 0.045, 0.025, 0.04),
    ("left_thigh", "left_hip", "left_hip", "left_knee", 0.08, 0.08, 0.02),
    ("left_shin", "left_knee", "left_knee", "left_ankle", 0.055, 0.055, 0.02),
    ("left_foot", "left_ankle", "left_ankle", "left_toe", 0.045, 0.04, 0.03),
    ("left_toes", "left_toe", "left_toe", "left_toe_tip", 0.04, 0.03, 0.01),
    ("right_thigh", "right_hip", "right_hip", "right_knee", 0.08, 0.08, 0.02),
    ("right_shin", "right_knee", "right_knee", "right_ankle", 0.055, 0.055, 0.02),
    ("right_foot", "right_ankle", "right_ankle", "right_toe", 0.045, 0.04, 0.03),
    ("right_toes", "right_toe", "right_toe", "right_toe_tip", 0.04, 0.03, 0.01),
)
PART_NAMES: tuple[str, ...] = tuple(p[0] for p in _PARTS)
NUM_PARTS = len(PART_NAMES)


def _rest_offset_in_frame(skeleton: Skeleton, frame: int, joint: int) -> FloatArray:
    """Position of ``joint`` in ``frame``'s coordinates when ``joint`` is ``frame`` or a child of it."""
    if joint == frame:
        return np.zeros(3)
    if skeleton.parents[joint] != frame:
        raise ModelError(f"{skeleton.names[joint]} is not rigid in {skeleton.names[frame]}'s frame")
    return np.asarray(skeleton.offsets[joint])


@dataclass(frozen=True, eq=False)
class BodyModel:
    """Ellipsoid layout precomputed for one skeleton.

    frame, a, b: (K,) int64 joint indices; local_rotation: (K, 3, 3) ellipsoid axes in the frame
    joint's coordinates; radii: (K, 3) metres; names: part names.
    """

    names: tuple[str, ...]
    frame: NDArray[np.int64]
    a: NDArray[np.int64]
    b: NDArray[np.int64]
    local_rotation: FloatArray
    radii: FloatArray


def body_model(skeleton: Skeleton, girth: float = 1.0) -> BodyModel:
    """Ellipsoid layout for ``skeleton`` (any size) and a thickness factor ``girth`` (> 0)."""
    if not (np.isfinite(girth) and girth > 0):
        raise ModelError(f"girth must be > 0, got {girth}")
    default_height = Skeleton(offsets=DEFAULT_OFFSETS).height()
    size = skeleton.height() / default_height
    k = len(_PARTS)
    frame = np.empty(k, np.int64)
    a = np.empty(k, np.int64)
    b = np.empty(k, np.int64)
    rot = np.empty((k, 3, 3))
    radii = np.empty((k, 3))
    for i, (_, fj, aj, bj, r1, r2, pad) in enumerate(_PARTS):
        frame[i], a[i], b[i] = skeleton.index(fj), skeleton.index(aj), skeleton.index(bj)
        pa = _rest_offset_in_frame(skeleton, int(frame[i]), int(a[i]))
        pb = _rest_offset_in_frame(skeleton, int(frame[i]), int(b[i]))
        d = pb - pa
        length = float(np.linalg.norm(d))
        if length < 1e-9:
            raise ModelError(f"body part {PART_NAMES[i]} has zero length")
        z = d / length
        x = np.array([1.0, 0.0, 0.0]) - z[0] * z
        if np.linalg.norm(x) < 1e-6:
            x = np.array([0.0, 0.0, 1.0]) - z[2] * z
        x /= np.linalg.norm(x)
        rot[i] = np.stack([x, np.cross(z, x), z], axis=1)
        radii[i] = (r1 * size * girth, r2 * size * girth, 0.5 * length + pad * size)
    return BodyModel(PART_NAMES, frame, a, b, rot, radii)


def ellipsoids(
    body: BodyModel, positions: FloatArray, frames: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Posed ellipsoids from FK output.

    positions: (..., J, 3) metres; frames: (..., J, 3, 3) (from ``forward_kinematics``).
    Returns centers (..., K, 3) metres, rotations (..., K, 3, 3) (columns = ellipsoid axes in the
    world), radii (..., K, 3) metres, all in the frame of ``positions``.
    """
    p = np.asarray(positions)
    w = np.asarray(frames)
    centers = 0.5 * (p[..., body.a, :] + p[..., body.b, :])
    rotations = w[..., body.frame, :, :] @ body.local_rotation
    radii = np.broadcast_to(body.radii, (*p.shape[:-2], len(body.names), 3))
    return centers, rotations, radii


def hands_frame(positions: FloatArray, handedness: str = "right") -> FloatArray:
    """(..., 3, 3) twist-free frame of the grip from joint positions (..., J, 3): third axis along the
    lead forearm (elbow -> wrist), first axis toward the trail wrist (made perpendicular).

    The mocap wrist twist is not reliable enough to carry the club (the lead wrist frames of the CMU
    swings disagree by up to 130 degrees at address), the wrist and elbow positions are."""
    lead, trail = ("left", "right") if handedness == "right" else ("right", "left")
    p = np.asarray(positions)
    z = p[..., JOINT_INDEX[f"{lead}_wrist"], :] - p[..., JOINT_INDEX[f"{lead}_elbow"], :]
    z = z / np.maximum(np.linalg.norm(z, axis=-1, keepdims=True), 1e-12)
    t = p[..., JOINT_INDEX[f"{trail}_wrist"], :] - p[..., JOINT_INDEX[f"{lead}_wrist"], :]
    x = t - np.sum(t * z, axis=-1, keepdims=True) * z
    x = x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
    return np.stack([x, np.cross(z, x), z], axis=-1)


@dataclass(frozen=True, eq=False)
class ClubModel:
    """Club rigid in the grip frame (:func:`hands_frame`), grip at the lead hand point.

    length: grip point to club head, metres (driver about 1.1; the GEARS driver measures 1.09).
    grip_local: (3,) grip point relative to the lead hand point in the grip frame, metres.
    direction_local: (3,) shaft direction (grip -> head) in the grip frame at address (normalised on use).
    direction_table: optional (T, 3) shaft directions in the grip frame at T equally spaced normalised
        swing times mu in [0, 1]: the wrists hinge during the swing (about 70 degrees by the top in the
        GEARS captures), so a club that follows the swing needs the direction per phase. Used when
        ``club_points`` gets ``mu``.
    handedness: "right" (lead = left hand) or "left".
    """

    length: float = 1.1
    grip_local: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction_local: tuple[float, float, float] = (0.21, -0.44, 0.87)
    direction_table: FloatArray | None = None
    handedness: str = "right"

    def __post_init__(self) -> None:
        if not self.length > 0:
            raise ModelError(f"club length must be > 0, got {self.length}")
        if self.handedness not in ("right", "left"):
            raise ModelError(f"handedness must be 'right' or 'left', got {self.handedness!r}")
        if not float(np.linalg.norm(self.direction_local)) > 0:
            raise ModelError("club direction_local must be non-zero")
        if self.direction_table is not None:
            t = np.asarray(self.direction_table, dtype=np.float64)
            if t.ndim != 2 or t.shape[1] != 3 or t.shape[0] < 2 or not np.all(np.isfinite(t)):
                raise ModelError(f"direction_table must be finite (T>=2, 3), got {t.shape}")
            object.__setattr__(self, "direction_table", t / np.linalg.norm(t, axis=1, keepdims=True))

    def direction(self, mu: FloatArray | None = None) -> FloatArray:
        """(..., 3) unit shaft direction in the grip frame at normalised times mu (...,) (or (3,))."""
        if mu is None or self.direction_table is None:
            d = np.asarray(self.direction_local, dtype=np.float64)
            d = d / np.linalg.norm(d)
            return d if mu is None else np.broadcast_to(d, (*np.shape(mu), 3)).copy()
        t = self.direction_table
        u = np.clip(np.asarray(mu, dtype=np.float64), 0.0, 1.0) * (t.shape[0] - 1)
        i0 = np.minimum(np.floor(u).astype(np.int64), t.shape[0] - 2)
        w = (u - i0)[..., None]
        d = (1.0 - w) * t[i0] + w * t[i0 + 1]
        return np.asarray(d / np.linalg.norm(d, axis=-1, keepdims=True))

    def mirrored(self) -> ClubModel:
        """The club of the mirror-image golfer (``skeleton.mirror_clip``): the grip frame's second
        axis is a cross product, so it flips under the reflection."""
        flip = np.array([1.0, -1.0, 1.0])
        g, d = self.grip_local, self.direction_local
        table = None if self.direction_table is None else self.direction_table * flip
        return ClubModel(self.length, (g[0], -g[1], g[2]), (d[0], -d[1], d[2]), table,
                         "left" if self.handedness == "right" else "right")


def club_points(club: ClubModel, positions: FloatArray, mu: FloatArray | None = None) -> FloatArray:
    """(..., 2, 3) metres: grip and club head points from joint positions (..., J, 3), optionally at
    normalised swing times mu (...,) (see ``ClubModel.direction_table``)."""
    p = np.asarray(positions)
    lead = JOINT_INDEX["left_hand" if club.handedness == "right" else "right_hand"]
    w = hands_frame(p, club.handedness)
    d = club.direction(mu)
    grip = p[..., lead, :] + w @ np.asarray(club.grip_local, dtype=np.float64)
    head = grip + club.length * np.einsum("...ij,...j->...i", w, d)
    return np.stack([grip, head], axis=-2)
