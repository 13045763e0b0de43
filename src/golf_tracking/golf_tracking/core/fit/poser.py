"""The body model the fit poses: the PCA motion model dressed in ellipsoids, placed in the camera.

:class:`Poser` is what the objective needs (model parameters in, :class:`BodyBatch` out, camera frame);
:class:`ModelPoser` is the product's poser on the shipped motion model; :class:`ObservationTable` says
which model point each 2-D observation measures (:func:`default_table` for the trackers' keypoints).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.window import cross
from golf_tracking.core.mocap.skeleton import ARTICULATED_INDEX, BONES, JOINT_INDEX
from golf_tracking.core.model.body import body_model
from golf_tracking.core.model.motion_model import (
    ROOT_POSITION_SCALE,
    SAMPLE_DIM,
    MotionModel,
    load_default_model,
)
from golf_tracking.core.model.urdf import URDF_JOINT_NAMES, rotations_to_joint_angles

__all__ = [
    "OBSERVATIONS",
    "BodyBatch",
    "ModelPoser",
    "ObservationTable",
    "Poser",
    "default_poser",
    "default_table",
]


@dataclass(frozen=True, eq=False)
class BodyBatch:
    """Posed bodies in the camera frame; leading dims ``L`` (e.g. (B, f)).

    joints: (*L, P, 3) m model points: the skeleton's J joints, then any extra points of the poser (the
    club's grip and head); centers: (*L, K, 3) m; rotations: (*L, K, 3, 3) (ellipsoid local -> camera,
    columns = axes); radii: (*L, K, 3) m; frames: (*L, J, 3, 3) bone frames or None.
    """

    joints: FloatArray
    centers: FloatArray
    rotations: FloatArray
    radii: FloatArray
    frames: FloatArray | None = None


class Poser(Protocol):
    """Motion model + skeleton + body: the body's geometry for given model parameters."""

    n_alpha: int

    def __call__(
        self, alpha: FloatArray, mu: FloatArray,
        g_position: FloatArray, g_rotation: FloatArray, scale: FloatArray
    ) -> BodyBatch:
        """alpha (N, m), mu (N,), G = pose of the model's world (``golfer``) frame in the camera:
        g_position (N, 3) m, g_rotation (N, 3, 3); scale (N,) body size factor -> BodyBatch with leading
        dim (N,), camera frame."""
        ...


@dataclass(frozen=True)
class ObservationTable:
    """Which model point each 2-D observation measures.

    names: observation names (the order of ``FrameObservation.joint_uv`` rows).
    joint_sets: skeleton joint indices averaged (in 3-D) to give each observation's model point.
    sigma_px: expected observation error of each, px.
    """

    names: tuple[str, ...]
    joint_sets: tuple[tuple[int, ...], ...]
    sigma_px: tuple[float, ...]

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.joint_sets) == len(self.sigma_px)):
            raise FitError("ObservationTable: names, joint_sets and sigma_px differ in length")
        if any(len(s) == 0 for s in self.joint_sets) or any(not s > 0 for s in self.sigma_px):
            raise FitError("ObservationTable: every observation needs >= 1 joint and sigma_px > 0")

    def mixing(self, num_joints: int) -> FloatArray:
        """(Q, J) averaging matrix: model point q = sum_j mixing[q, j] * joint_j."""
        m = np.zeros((len(self.names), num_joints))
        for q, s in enumerate(self.joint_sets):
            m[q, list(s)] = 1.0 / len(s)
        return m


class ModelPoser:
    """The PCA motion model dressed in the ellipsoid body, placed in the camera by G (a :class:`Poser`).

    alpha is *whitened*: ``alpha_i`` weighs component i by its standard deviation over the training
    swings, so alpha ~ N(0, 1) for swings like the training ones. Model points: the J skeleton joints,
    then the club's grip (the 'hands' keypoint) and head (``GRIP``, ``CLUB_HEAD``). The body size factor
    scales the model's world frame about its origin (skeleton, root motion, body), but not the club's
    length: a standard club in the image is what makes the golfer's size observable at all.
    """

    def __init__(self, model: MotionModel, n_alpha: int | None = None, girth: float = 1.0) -> None:
        k = model.num_components
        self.model = model
        self.n_alpha = k if n_alpha is None else max(0, min(int(n_alpha), k))
        self.alpha_std = np.sqrt(np.maximum(model.explained_variance[: self.n_alpha], 1e-12))
        self.skeleton = model.skeleton
        self.num_joints = self.skeleton.num_joints
        self.body = body_model(self.skeleton, girth)
        self.club = model.club()  # the measured per-phase shaft direction when the model has one
        self.bones = BONES
        self.GRIP = self.num_joints
        self.CLUB_HEAD = self.num_joints + 1
        # Posing is called a few times per window on small batches, so its cost is mostly per numpy
        # call: the constants below let one pose take few, fused calls (same model, same FK).
        n, m = model.n_samples, self.n_alpha
        mean = model.mean.reshape(n, SAMPLE_DIM)
        comps = model.components[:m].reshape(m, n, SAMPLE_DIM) * self.alpha_std[:, None, None]
        #: (N, 1 + m, 66) per time sample: the mean motion vector, then the whitened components.
        self._basis = np.ascontiguousarray(np.concatenate([mean[:, None], np.moveaxis(comps, 0, 1)], axis=1))
        self._rot_joints = np.concatenate([[0], ARTICULATED_INDEX]).astype(np.intp)
        j = self.num_joints
        tf0 = np.zeros((j, 1, 4, 4))  # local transforms [R_j | offset_j] at rest, joint axis first
        tf0[:, 0, :3, :3] = np.eye(3)
        tf0[:, 0, :3, 3] = self.skeleton.offsets
        tf0[:, 0, 3, 3] = 1.0
        self._tf0 = tf0
        lead, trail = ("left", "right") if self.club.handedness == "right" else ("right", "left")
        self._club_joints = tuple(
            JOINT_INDEX[nm] for nm in (f"{lead}_hand", f"{lead}_elbow", f"{lead}_wrist", f"{trail}_wrist")
        )
        tab = self.club.direction_table
        self._club_dirs = self.club.direction()[None] if tab is None else np.asarray(tab, dtype=np.float64)

    def joint_state(self, alpha: FloatArray, mu: float) -> tuple[tuple[str, ...], FloatArray]:
        """URDF joint names and angles (rad, intrinsic XYZ per ball joint) of the model pose at (alpha, mu);
        the root's pose is published separately (root_pose)."""
        a = np.asarray(alpha, dtype=np.float64) * self.alpha_std
        _, _, j = self.model.full_pose(a, np.asarray(mu, dtype=np.float64))
        return URDF_JOINT_NAMES, np.asarray(rotations_to_joint_angles(j), dtype=np.float64)

    @property
    def angle_names(self) -> tuple[str, ...]:
        """Names of :meth:`joint_state`'s angles (the URDF's revolute joints)."""
        return URDF_JOINT_NAMES

    def _transforms(self, alpha: FloatArray, mu: FloatArray) -> FloatArray:
        """(J, N, 4, 4) world transforms of the joints (model world frame, unit scale), joint axis first:
        the motion model interpolated at mu (``MotionModel.full_pose``) and forward kinematics
        (``skeleton.forward_kinematics``), fused."""
        u = np.clip(np.asarray(mu, dtype=np.float64).reshape(-1), 0.0, 1.0) * (self.model.n_samples - 1)
        b = u.shape[0]
        a = np.asarray(alpha, dtype=np.float64).reshape(b, self.n_alpha)
        i0 = np.minimum(u.astype(np.int64), self.model.n_samples - 2)
        w = (u - i0)[:, None]
        coef = np.empty((b, 2, 1 + self.n_alpha))
        coef[:, 0, :1], coef[:, 1, :1] = 1.0 - w, w
        coef[:, 0, 1:], coef[:, 1, 1:] = (1.0 - w) * a, w * a
        basis = self._basis[np.stack([i0, i0 + 1], axis=1)].reshape(b, -1, SAMPLE_DIM)
        s = np.matmul(coef.reshape(b, 1, -1), basis)[:, 0]  # (N, 66) interpolated motion vector
        v = s[:, 3:].reshape(b, -1, 3).transpose(1, 0, 2)  # (R, N, 3) rotation vectors, rad
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        xx, yy, zz = x * x, y * y, z * z
        th2 = xx + yy + zz
        small = th2 < 1e-16
        th = np.sqrt(np.where(small, 1.0, th2))
        sa = np.where(small, 1.0 - th2 / 6.0, np.sin(th) / th)
        sb = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(th)) / (th * th))
        # Rodrigues, R = I + a [v]x + b [v]x^2 with [v]x^2 = v v^T - |v|^2 I
        bxy, bxz, byz = sb * x * y, sb * x * z, sb * y * z
        ax, ay, az = sa * x, sa * y, sa * z
        rot = np.empty(v.shape + (3,))
        rot[..., 0, 0], rot[..., 0, 1], rot[..., 0, 2] = 1.0 - sb * (yy + zz), bxy - az, bxz + ay
        rot[..., 1, 0], rot[..., 1, 1], rot[..., 1, 2] = bxy + az, 1.0 - sb * (xx + zz), byz - ax
        rot[..., 2, 0], rot[..., 2, 1], rot[..., 2, 2] = bxz - ay, byz + ax, 1.0 - sb * (xx + yy)
        tf = np.repeat(self._tf0, b, axis=1)
        # the root rotation (rot 0) is the root's world frame; the leaves keep identity
        tf[self._rot_joints, :, :3, :3] = self.model.reference[:, None] @ rot
        tf[0, :, :3, 3] = s[:, :3] * ROOT_POSITION_SCALE
        for idx, par in self.skeleton.levels:
            tf[idx] = tf[par] @ tf[idx]
        return tf

    def world_pose(self, alpha: FloatArray, mu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint positions (N, J, 3) m and frames (N, J, 3, 3) in the model's world frame, unit scale."""
        tf = self._transforms(alpha, mu)
        return np.moveaxis(tf[:, :, :3, 3], 0, 1).copy(), np.moveaxis(tf[:, :, :3, :3], 0, 1).copy()

    def _club(self, tf: FloatArray, mu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Grip and head (N, 3) m in the model world frame from the joint transforms (J, N, 4, 4):
        ``body.club_points`` written on components."""
        hand, elbow, wrist, trail = (tf[i, :, :3, 3] for i in self._club_joints)
        z = wrist - elbow
        z = z / np.maximum(np.sqrt((z * z).sum(axis=-1, keepdims=True)), 1e-12)
        t = trail - wrist
        x = t - (t * z).sum(axis=-1, keepdims=True) * z
        x = x / np.maximum(np.sqrt((x * x).sum(axis=-1, keepdims=True)), 1e-12)
        y = cross(z, x)
        tab = self._club_dirs
        if tab.shape[0] == 1:
            d = np.broadcast_to(tab, x.shape)
        else:
            u = np.clip(np.asarray(mu, dtype=np.float64).reshape(-1), 0.0, 1.0) * (tab.shape[0] - 1)
            i0 = np.minimum(u.astype(np.int64), tab.shape[0] - 2)
            w = (u - i0)[:, None]
            d = (1.0 - w) * tab[i0] + w * tab[i0 + 1]
            d = d / np.sqrt((d * d).sum(axis=-1, keepdims=True))
        g = self.club.grip_local
        grip = hand + x * g[0] + y * g[1] + z * g[2]
        head = grip + self.club.length * (x * d[:, :1] + y * d[:, 1:2] + z * d[:, 2:])
        return grip, head

    def __call__(
        self, alpha: FloatArray, mu: FloatArray,
        g_position: FloatArray, g_rotation: FloatArray, scale: FloatArray
    ) -> BodyBatch:
        tf = self._transforms(alpha, mu)
        j, b = tf.shape[:2]
        bm = self.body
        k = bm.a.shape[0]
        s = np.asarray(scale, dtype=np.float64).reshape(b, 1, 1)
        grip, head = self._club(tf, mu)
        # model points (joints, grip, head) and ellipsoid centres, placed in the camera in one product
        pts = np.empty((b, j + 2 + k, 3))
        pos = tf[:, :, :3, 3]
        pts[:, :j] = pos.transpose(1, 0, 2)
        pts[:, j] = grip
        # A club's length does not grow with the golfer: the head stays club.length from the scaled grip.
        pts[:, j + 1] = grip + (head - grip) / s[:, 0]
        pts[:, j + 2 :] = (0.5 * (pos[bm.a] + pos[bm.b])).transpose(1, 0, 2)
        gr = np.asarray(g_rotation, dtype=np.float64)
        cam = (s * pts) @ np.swapaxes(gr, -1, -2) + np.asarray(g_position, dtype=np.float64)[:, None, :]
        frames = gr[:, None] @ tf[:, :, :3, :3].transpose(1, 0, 2, 3)
        return BodyBatch(
            joints=cam[:, : j + 2],
            centers=cam[:, j + 2 :],
            rotations=frames[:, bm.frame] @ bm.local_rotation,
            radii=s * bm.radii,
            frames=frames,
        )


def default_poser(handedness: str = "right") -> ModelPoser:
    """The shipped full-swing model with all its components, for a right- or left-handed golfer (the
    left-handed model is the mirror image of the right-handed one, ``MotionModel.mirrored``)."""
    return ModelPoser(load_default_model("full_swing", handedness))


#: 2-D observations the fit uses: the joint tracker's keypoints, then the club tracker's.
OBSERVATIONS: tuple[tuple[str, str, float], ...] = (
    ("head", "head", 5.0),
    ("left_knee", "left_knee", 5.0),
    ("right_knee", "right_knee", 5.0),
    ("left_ankle", "left_ankle", 5.0),
    ("right_ankle", "right_ankle", 5.0),
    ("hands", "grip", 6.0),
    ("club_head", "club_head", 25.0),
)


def default_table(poser: ModelPoser) -> ObservationTable:
    """Observation table for :data:`OBSERVATIONS` on the poser's model points."""
    idx = {"grip": poser.GRIP, "club_head": poser.CLUB_HEAD}
    return ObservationTable(
        tuple(o[0] for o in OBSERVATIONS),
        tuple((idx[o[1]] if o[1] in idx else JOINT_INDEX[o[1]],) for o in OBSERVATIONS),
        tuple(o[2] for o in OBSERVATIONS),
    )
