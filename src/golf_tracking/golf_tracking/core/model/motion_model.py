"""PCA motion model of time-normalised swings (Urtasun, Fleet & Fua 2005), its library and npz format.

What the model covers, per normalised time sample ``mu_n`` (n = 0..N-1, N = 200 by default):

* the local rotation of each of the 20 articulated joints (``skeleton.ARTICULATED``);
* the root (pelvis) orientation in the ``golfer`` frame, i.e. relative to the address stance;
* the root position in the ``golfer`` frame (metres / ``ROOT_POSITION_SCALE`` so that 10 cm weighs
  like 1 rad).

A rotation is stored as ``v = log(Ref_j^T R)`` (rotation vector, rad) relative to a per-joint reference
``Ref_j`` (the mean rotation over all training samples), so the vectors stay far from the pi wrap.
``Psi`` (the angular motion vector of a swing) stacks ``[root_pos/scale, v_root, v_joints]`` = 66 values
per sample over the N samples, D = 66 N. PCA: ``Psi ~ Theta_0 + sum_i alpha_i Theta_i``.
The posture at any ``mu`` in [0, 1] interpolates linearly (in ``v``) between the two samples either side.
The model does not hold the camera pose: the tracker's G_t places the golfer frame in the camera.

Left-handed golfers: the mirror image of a model is again a model (a linear map on Theta), see
:meth:`MotionModel.mirrored`.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.so3 import exp_so3, log_so3
from golf_tracking.core.mocap.keyposes import KEY_POSTURES
from golf_tracking.core.mocap.skeleton import (
    ARTICULATED_INDEX,
    DEFAULT_OFFSETS,
    JOINT_INDEX,
    JOINT_NAMES,
    MIRROR_BODY,
    MIRROR_INDEX,
    MIRROR_WORLD,
    NUM_JOINTS,
    PARENTS,
    Skeleton,
    forward_kinematics,
    mirror_skeleton,
)
from golf_tracking.core.mocap.swings import Swing, load_swing
from golf_tracking.core.model.body import ClubModel, hands_frame
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.timewarp import check_key_times, mean_key_times, normalised_clip
from golf_tracking.core.paths import LIBRARY, MODEL_KINDS, data_path, model_filename

__all__ = [
    "FORMAT_VERSION",
    "NUM_ROT",
    "ROOT_POSITION_SCALE",
    "SAMPLE_DIM",
    "PUTTER",
    "MotionModel",
    "build_model",
    "leave_one_out_mpjpe",
    "load_default_model",
    "load_training_swings",
    "measured_club_direction",
    "swing_joint_positions",
    "swing_psi",
]

FORMAT_VERSION = 1
ROOT_POSITION_SCALE = 0.1  # metres per Psi unit
#: Rotations in Psi per sample: the root then the articulated joints.
NUM_ROT = 1 + len(ARTICULATED_INDEX)
SAMPLE_DIM = 3 + 3 * NUM_ROT  # 66




@dataclass(frozen=True, eq=False)
class MotionModel:
    """PCA swing model.

    kind: "full_swing" / "putt"; handedness: "right" / "left".
    key_times: (4,) normalised times of address, top, impact, finish (0, ..., 1).
    reference: (NUM_ROT, 3, 3) per-rotation reference (root first, then ARTICULATED).
    mean: (D,) Theta_0; components: (K, D) orthonormal rows Theta_i; explained_variance: (K,)
    (variance of the training alphas along each component, units of Psi^2).
    train_alpha: (n, K) coordinates of the training swings. skeleton: the performer's skeleton.
    sources: training files. n_samples: N.
    club_direction: optional (N, 3) measured shaft direction in the grip frame per sample (from the
    training swings with a measured club), see :meth:`club`.
    """

    kind: str
    handedness: str
    key_times: FloatArray
    reference: FloatArray
    mean: FloatArray
    components: FloatArray
    explained_variance: FloatArray
    train_alpha: FloatArray
    skeleton: Skeleton = field(default_factory=Skeleton)
    sources: tuple[str, ...] = ()
    n_samples: int = 200
    club_direction: FloatArray | None = None

    def __post_init__(self) -> None:
        d = self.n_samples * SAMPLE_DIM
        if self.mean.shape != (d,) or self.components.ndim != 2 or self.components.shape[1] != d:
            raise ModelError(f"MotionModel: mean {self.mean.shape} / components {self.components.shape} do "
                             f"not match N={self.n_samples} samples x {SAMPLE_DIM}")
        if self.reference.shape != (NUM_ROT, 3, 3):
            raise ModelError(f"MotionModel: reference must be ({NUM_ROT}, 3, 3), got {self.reference.shape}")
        check_key_times(self.key_times)
        if self.handedness not in ("right", "left"):
            raise ModelError(f"handedness must be 'right' or 'left', got {self.handedness!r}")

    # ---------------------------------------------------------------- evaluation
    @property
    def num_components(self) -> int:
        return int(self.components.shape[0])

    def key_time(self, posture: str) -> float:
        """Normalised time of a key posture ('address', 'top', 'impact', 'finish')."""
        return float(self.key_times[KEY_POSTURES.index(posture)])

    def psi(self, alpha: FloatArray) -> FloatArray:
        """(..., N, 66) motion vectors of weights alpha (..., m) (m <= K; missing weights are 0)."""
        a = np.asarray(alpha, dtype=np.float64)
        m = a.shape[-1]
        if m > self.num_components:
            raise ModelError(f"alpha has {m} weights, the model has {self.num_components} components")
        flat = self.mean + a @ self.components[:m]
        return np.asarray(flat.reshape(*a.shape[:-1], self.n_samples, SAMPLE_DIM))

    def _sample_vectors(self, alpha: FloatArray, mu: FloatArray) -> FloatArray:
        """(..., 66) interpolated sample vector at mu (...,) for alpha (..., m) (broadcast)."""
        a = np.asarray(alpha, dtype=np.float64)
        u = np.clip(np.asarray(mu, dtype=np.float64), 0.0, 1.0) * (self.n_samples - 1)
        i0 = np.minimum(np.floor(u).astype(np.int64), self.n_samples - 2)
        w = (u - i0)[..., None]
        m = a.shape[-1]
        if m > self.num_components:
            raise ModelError(f"alpha has {m} weights, the model has {self.num_components} components")
        mean = self.mean.reshape(self.n_samples, SAMPLE_DIM)
        comps = self.components[:m].reshape(m, self.n_samples, SAMPLE_DIM)
        v0 = mean[i0] + np.einsum("...m,m...d->...d", a, comps[:, i0])
        v1 = mean[i0 + 1] + np.einsum("...m,m...d->...d", a, comps[:, i0 + 1])
        return np.asarray((1.0 - w) * v0 + w * v1)

    def pose(self, alpha: FloatArray, mu: float | FloatArray) -> FloatArray:
        """Local joint rotations (..., J, 3, 3) at normalised time mu (...,) for weights alpha (m,) or
        (..., m) (broadcast against mu). Root (index 0) and leaves are identity."""
        return self.full_pose(alpha, mu)[2]

    def root(self, alpha: FloatArray, mu: float | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Root position (..., 3) m and orientation (..., 3, 3) in the golfer frame."""
        p, r, _ = self.full_pose(alpha, mu)
        return p, r

    def full_pose(
        self, alpha: FloatArray, mu: float | FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(root position (..., 3) m, root rotation (..., 3, 3), joint rotations (..., J, 3, 3)), golfer
        frame, at normalised times mu (...,) for weights alpha (..., m)."""
        a = np.asarray(alpha, dtype=np.float64)
        u = np.asarray(mu, dtype=np.float64)
        lead = np.broadcast_shapes(a.shape[:-1], u.shape)
        a = np.broadcast_to(a, (*lead, a.shape[-1]))
        u = np.broadcast_to(u, lead)
        s = self._sample_vectors(a, u)
        pos = s[..., :3] * ROOT_POSITION_SCALE
        rots = self.reference @ exp_so3(s[..., 3:].reshape(*lead, NUM_ROT, 3))
        joints = np.broadcast_to(np.eye(3), (*lead, NUM_JOINTS, 3, 3)).copy()
        joints[..., ARTICULATED_INDEX, :, :] = rots[..., 1:, :, :]
        return pos, rots[..., 0, :, :], joints

    def joint_positions(
        self, alpha: FloatArray, mu: float | FloatArray, skeleton: Skeleton | None = None
    ) -> FloatArray:
        """(..., J, 3) joint positions in the golfer frame (model root motion), metres."""
        p, r, j = self.full_pose(alpha, mu)
        return forward_kinematics(skeleton or self.skeleton, p, r, j)[0]

    def project(self, psi: FloatArray, m: int) -> FloatArray:
        """Weights (..., m) of flat motion vectors psi (..., D) on the first m components."""
        if m > self.num_components:
            raise ModelError(f"m={m} > {self.num_components} components")
        return np.asarray((np.asarray(psi, dtype=np.float64) - self.mean) @ self.components[:m].T)

    def club(self, length: float | None = None) -> ClubModel:
        """The club for this model's golfer: the measured per-phase shaft direction when the model has
        one (pass ``mu`` to ``body.club_points``), else the default address direction; a putt model's
        club is a putter (:data:`PUTTER`: shorter, in line with the lead forearm, the wrists do not
        hinge). ``length``: m (default: a driver's 1.1, a putter's 0.86)."""
        if self.club_direction is None:
            if self.kind == "putt":
                base = ClubModel(PUTTER.length if length is None else length, PUTTER.grip_local,
                                 PUTTER.direction_local)
            else:
                base = ClubModel(length=1.1 if length is None else length)
            return base if self.handedness == "right" else base.mirrored()
        length = 1.1 if length is None else length
        d = self.club_direction[0]
        return ClubModel(length, (0.0, 0.0, 0.0), (float(d[0]), float(d[1]), float(d[2])),
                         self.club_direction, self.handedness)

    # ---------------------------------------------------------------- mirroring
    def mirrored(self) -> MotionModel:
        """The model of the mirror-image golfer (other handedness); see skeleton.mirror_clip."""
        rot_joints = np.concatenate([[0], ARTICULATED_INDEX])
        # position of each rotation's mirror twin within Psi's rotation list
        where = {int(j): k for k, j in enumerate(rot_joints)}
        perm = np.array([where[int(MIRROR_INDEX[j])] for j in rot_joints])
        ref = self.reference[perm]
        new_ref = MIRROR_BODY @ ref @ MIRROR_BODY
        new_ref[0] = MIRROR_WORLD @ self.reference[0] @ MIRROR_BODY

        def mirror_vec(flat: FloatArray) -> FloatArray:
            x = flat.reshape(*flat.shape[:-1], self.n_samples, SAMPLE_DIM)
            out = np.empty_like(x)
            out[..., :3] = x[..., :3] @ MIRROR_WORLD
            v = x[..., 3:].reshape(*x.shape[:-1], NUM_ROT, 3)[..., perm, :]
            # M exp([v]) M = exp(-[M v]) for a reflection M
            out[..., 3:] = (-(v @ MIRROR_BODY)).reshape(*x.shape[:-1], NUM_ROT * 3)
            return out.reshape(flat.shape)

        return MotionModel(
            self.kind, "left" if self.handedness == "right" else "right", self.key_times.copy(), new_ref,
            mirror_vec(self.mean), mirror_vec(self.components), self.explained_variance.copy(),
            self.train_alpha.copy(), mirror_skeleton(self.skeleton), self.sources, self.n_samples,
            None if self.club_direction is None else self.club_direction * np.array([1.0, -1.0, 1.0]),
        )

    # ---------------------------------------------------------------- io
    def save(self, path: str | Path) -> None:
        """Write the model to an npz file (format version FORMAT_VERSION)."""
        np.savez_compressed(
            path,
            format_version=np.int64(FORMAT_VERSION),
            kind=np.str_(self.kind),
            handedness=np.str_(self.handedness),
            n_samples=np.int64(self.n_samples),
            key_times=self.key_times,
            reference=self.reference,
            mean=self.mean,
            components=self.components,
            explained_variance=self.explained_variance,
            train_alpha=self.train_alpha,
            skeleton_offsets=self.skeleton.offsets,
            joint_names=np.array(self.skeleton.names),
            sources=np.array(self.sources, dtype=np.str_),
            root_position_scale=np.float64(ROOT_POSITION_SCALE),
            club_direction=np.zeros((0, 3)) if self.club_direction is None else self.club_direction,
        )

    @staticmethod
    def load(path: str | Path) -> MotionModel:
        """Read a model written by :meth:`save`; raises ModelError on a wrong format or version."""
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise ModelError(f"{path}: not a motion model npz ({e})") from None
        with z:
            if "format_version" not in z:
                raise ModelError(f"{path}: not a motion model npz (no format_version)")
            ver = int(z["format_version"])
            if ver != FORMAT_VERSION:
                raise ModelError(f"{path}: model format version {ver}, this code reads {FORMAT_VERSION}")
            names = tuple(str(n) for n in z["joint_names"])
            if names != JOINT_NAMES:
                raise ModelError(f"{path}: model skeleton joints differ from JOINT_NAMES")
            if float(z["root_position_scale"]) != ROOT_POSITION_SCALE:
                raise ModelError(f"{path}: root_position_scale {float(z['root_position_scale'])} unsupported")
            return MotionModel(
                kind=str(z["kind"]),
                handedness=str(z["handedness"]),
                key_times=np.asarray(z["key_times"], dtype=np.float64),
                reference=np.asarray(z["reference"], dtype=np.float64),
                mean=np.asarray(z["mean"], dtype=np.float64),
                components=np.asarray(z["components"], dtype=np.float64),
                explained_variance=np.asarray(z["explained_variance"], dtype=np.float64),
                train_alpha=np.asarray(z["train_alpha"], dtype=np.float64),
                skeleton=Skeleton(names, PARENTS, np.asarray(z["skeleton_offsets"], dtype=np.float64)),
                sources=tuple(str(s) for s in z["sources"]),
                n_samples=int(z["n_samples"]),
                club_direction=np.asarray(z["club_direction"], dtype=np.float64)
                if "club_direction" in z and z["club_direction"].size else None,
            )


# -------------------------------------------------------------------- building


def swing_psi(swing: Swing, key_times: FloatArray, reference: FloatArray, n: int = 200) -> FloatArray:
    """(N, 66) motion vector of one normalised swing (see module docstring)."""
    c = normalised_clip(swing.clip, swing.keys, key_times, n)
    rots = np.concatenate([c.root_rotations[:, None], c.joint_rotations[:, ARTICULATED_INDEX]], axis=1)
    v = log_so3(np.swapaxes(reference, -1, -2) @ rots)
    return np.concatenate([c.root_positions / ROOT_POSITION_SCALE, v.reshape(n, -1)], axis=1)


def _resampled_rotations(swing: Swing, key_times: FloatArray, n: int) -> FloatArray:
    c = normalised_clip(swing.clip, swing.keys, key_times, n)
    return np.concatenate([c.root_rotations[:, None], c.joint_rotations[:, ARTICULATED_INDEX]], axis=1)


def build_model(
    swings: Sequence[Swing],
    kind: str,
    n_samples: int = 200,
    key_times: FloatArray | None = None,
    skeleton: Skeleton | None = None,
) -> MotionModel:
    """PCA model from >= 1 right-handed normalised swings (all components kept: K = n - 1)."""
    if not swings:
        raise ModelError("build_model needs at least one swing")
    for s in swings:
        if s.clip.handedness != "right":
            raise ModelError(f"{s.clip.source}: build models from right-handed swings and mirror them")
    kt = mean_key_times([s.keys for s in swings]) if key_times is None else check_key_times(key_times)
    rots = np.stack([_resampled_rotations(s, kt, n_samples) for s in swings])  # (n, N, R, 3, 3)
    ref = np.stack([Rotation.from_matrix(rots[:, :, k].reshape(-1, 3, 3)).mean().as_matrix()
                    for k in range(NUM_ROT)])
    psi = np.stack([swing_psi(s, kt, ref, n_samples).reshape(-1) for s in swings])
    mean = psi.mean(axis=0)
    x = psi - mean
    _, sv, vt = np.linalg.svd(x, full_matrices=False)
    k = max(len(swings) - 1, 0)
    comps = vt[:k]
    alpha = x @ comps.T
    var = sv[:k] ** 2 / max(len(swings) - 1, 1)
    skel = skeleton or Skeleton(offsets=DEFAULT_OFFSETS)
    return MotionModel(kind, "right", kt, ref, mean, comps, var, alpha, skel,
                       tuple(Path(s.clip.source).name for s in swings), n_samples,
                       measured_club_direction(swings, kt, n_samples))


def measured_club_direction(swings: Sequence[Swing], key_times: FloatArray, n: int) -> FloatArray | None:
    """(N, 3) mean unit shaft direction (lead hand -> measured club head) in the grip frame over the
    swings that carry a measured club, per normalised sample; None when none does."""
    dirs = []
    for s in swings:
        if s.clip.club is None:
            continue
        c = normalised_clip(s.clip, s.keys, key_times, n)
        pos = c.positions()
        lead = JOINT_INDEX["left_hand"]
        d = c.club[:, 1] - pos[:, lead]  # type: ignore[index]  # only swings with a club get here
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        dirs.append(np.einsum("nji,nj->ni", hands_frame(pos), d))
    if not dirs:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # samples where every club is occluded
        mean = np.nanmean(np.stack(dirs), axis=0)
    ok = np.all(np.isfinite(mean), axis=1)
    if not ok.any():
        return None
    x = np.arange(n)
    mean = np.stack([np.interp(x, x[ok], mean[ok, k]) for k in range(3)], axis=1)
    return np.asarray(mean / np.linalg.norm(mean, axis=1, keepdims=True))


# -------------------------------------------------------------------- library



#: The putter of a putt model without a measured club: 0.86 m (34 in), the shaft along the lead forearm.
PUTTER = ClubModel(length=0.86, direction_local=(0.0, 0.0, 1.0))


@functools.lru_cache(maxsize=8)
def load_default_model(kind: str = "full_swing", handedness: str = "right") -> MotionModel:
    """The shipped model of a kind ('full_swing' or 'putt') for a handedness ('right' or 'left').

    Cached: every caller shares one instance (treat its arrays as read-only)."""
    if kind not in MODEL_KINDS:
        raise ModelError(f"unknown model kind {kind!r}; available: {', '.join(MODEL_KINDS)}")
    if handedness not in ("right", "left"):
        raise ModelError(f"handedness must be 'right' or 'left', got {handedness!r}")
    ref = resources.files("golf_tracking").joinpath("data", model_filename(kind))
    with resources.as_file(ref) as p:
        if not p.is_file():
            raise FileNotFoundError(f"shipped model {p} is missing; run `golf-swing model build`")
        model = MotionModel.load(p)
    return model if handedness == model.handedness else model.mirrored()

def load_training_swings(
    kind: str, files: Sequence[str | Path] | None = None, write_ik_cache: bool = False,
    use_ik_cache: bool = True,
) -> list[Swing]:
    """Normalised swings of a library kind (default files: LIBRARY[kind] in the package data)."""
    if kind not in MODEL_KINDS:
        raise ModelError(f"unknown model kind {kind!r}; available: {', '.join(MODEL_KINDS)}")
    paths = [data_path(f) for f in LIBRARY[kind]] if files is None else [Path(f) for f in files]
    return [load_swing(p, kind, write_ik_cache, use_ik_cache) for p in paths]


def swing_joint_positions(swing: Swing, model: MotionModel, psi: FloatArray) -> FloatArray:
    """(N, J, 3) golfer-frame joint positions of motion vectors psi (N, 66) on the swing's skeleton."""
    pos = psi[:, :3] * ROOT_POSITION_SCALE
    rots = model.reference @ exp_so3(psi[:, 3:].reshape(-1, NUM_ROT, 3))
    joints = np.broadcast_to(np.eye(3), (psi.shape[0], NUM_JOINTS, 3, 3)).copy()
    joints[:, ARTICULATED_INDEX] = rots[:, 1:]
    return forward_kinematics(swing.clip.skeleton, pos, rots[:, 0], joints)[0]


def leave_one_out_mpjpe(
    swings: Sequence[Swing], ms: Sequence[int] = (1, 2, 3, 4, 5, 6), n_samples: int = 200
) -> dict[int, float]:
    """Leave-one-swing-out reconstruction error: for each swing, a model is built from the others, the
    held-out swing's motion vector is projected onto its first m components (all of them when m exceeds
    the n - 2 the model has) and the mean per-joint position error (golfer frame, over the N samples
    and all joints, model root included) is averaged over the held-out swings. Returns {m: mm}."""
    if len(swings) < 2:
        raise ModelError("leave-one-out needs at least 2 swings")
    errs: dict[int, list[float]] = {m: [] for m in ms}
    for i, held in enumerate(swings):
        model = build_model([s for k, s in enumerate(swings) if k != i], "loo", n_samples)
        psi = swing_psi(held, model.key_times, model.reference, n_samples)
        truth = swing_joint_positions(held, model, psi)
        for m in ms:
            mm = min(m, model.num_components)
            a = model.project(psi.reshape(-1), mm)
            rec = model.psi(a)
            est = swing_joint_positions(held, model, rec)
            errs[m].append(float(np.linalg.norm(est - truth, axis=-1).mean() * 1000.0))
    return {m: float(np.mean(v)) for m, v in errs.items()}
