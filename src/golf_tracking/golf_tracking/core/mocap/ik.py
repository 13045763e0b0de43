"""Least-squares inverse kinematics: fit the canonical skeleton to C3D marker trajectories.

Each marker is rigid in one segment's frame (the frame of a skeleton joint) at an unknown offset.
Pose parameters per frame: root position (m), root rotation vector (rad) and, for each *active*
joint, a rotation vector ``v`` with ``R_j = Ref_j exp([v])`` (``Ref_j``: the mean local rotation over
the CMU full swings, a mean golf posture). Joints with no marker below them (toes, wrists) stay at
``Ref_j``.

1. Calibration (once per capture): marker offsets, bone-length factors (per limb group, shared
   left/right) and the poses of ``calib_frames`` frames spread over the capture are solved together
   (Levenberg-Marquardt, batched finite-difference Jacobian), with weak priors pulling offsets to
   their anatomical guesses, factors to 1 and rotations to ``Ref``.
2. Tracking: every frame separately (offsets and lengths fixed), warm-started from the previous one.

Residuals are in metres (missing markers contribute zero); the result reports the RMS marker
residual in mm.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.so3 import exp_so3, log_so3
from golf_tracking.core.mocap.bvh import read_bvh
from golf_tracking.core.mocap.c3d import MarkerTrajectories, read_c3d
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.keyposes import find_key_postures
from golf_tracking.core.mocap.skeleton import (
    ARTICULATED,
    ARTICULATED_INDEX,
    DEFAULT_OFFSETS,
    JOINT_INDEX,
    JOINT_NAMES,
    NUM_JOINTS,
    MotionClip,
    Skeleton,
    clip_from_bvh,
    forward_kinematics,
)
from golf_tracking.core.paths import LIBRARY, data_path

__all__ = [
    "GEARS_CLUB_HEAD",
    "GEARS_CLUB_SHAFT",
    "GEARS_MARKERS",
    "GROUP_NAMES",
    "IK_VERSION",
    "LENGTH_GROUPS",
    "IkConfig",
    "IkResult",
    "MarkerModel",
    "MarkerSpec",
    "clip_from_c3d",
    "club_from_markers",
    "default_reference",
    "fit_markers",
]


@dataclass(frozen=True)
class MarkerSpec:
    """A marker: label, segment joint whose frame carries it, initial offset (3,) m in that frame."""

    label: str
    segment: str
    offset: tuple[float, float, float]


def _lr(label: str, segment: str, off: tuple[float, float, float]) -> tuple[MarkerSpec, MarkerSpec]:
    """Left marker ``L<label>`` on ``left_<segment>`` and its mirror on the right (y flipped)."""
    x, y, z = off
    seg_l = segment if segment in ("pelvis", "chest") else f"left_{segment}"
    seg_r = segment if segment in ("pelvis", "chest") else f"right_{segment}"
    return MarkerSpec(f"L{label}", seg_l, off), MarkerSpec(f"R{label}", seg_r, (x, -y, z))


#: GEARS body marker set (canonical rest axes: x forward, y left, z up; offsets are first guesses).
GEARS_MARKERS: tuple[MarkerSpec, ...] = (
    MarkerSpec("WaistLeft", "pelvis", (0.07, 0.12, 0.0)),
    MarkerSpec("WaistRight", "pelvis", (0.07, -0.12, 0.0)),
    MarkerSpec("WaistLBack", "pelvis", (-0.08, 0.07, 0.03)),
    MarkerSpec("WaistRBack", "pelvis", (-0.08, -0.07, 0.03)),
    MarkerSpec("BackTop", "chest", (-0.10, 0.0, 0.12)),
    MarkerSpec("BackLeft", "chest", (-0.10, 0.08, 0.0)),
    MarkerSpec("BackRight", "chest", (-0.10, -0.08, 0.0)),
    MarkerSpec("HeadTop", "upper_neck", (0.0, 0.0, 0.15)),
    MarkerSpec("HeadFront", "upper_neck", (0.10, 0.0, 0.06)),
    MarkerSpec("HeadSide", "upper_neck", (0.0, 0.08, 0.07)),
    *_lr("ShoulderTop", "chest", (-0.03, 0.18, 0.12)),
    *_lr("ShoulderBack", "chest", (-0.10, 0.15, 0.06)),
    *_lr("UArmHigh", "shoulder", (0.0, 0.10, 0.04)),
    *_lr("ElbowOut", "elbow", (0.0, 0.0, 0.04)),
    *_lr("WristTop", "wrist", (0.0, 0.0, 0.03)),
    *_lr("KneeOut", "knee", (0.0, 0.05, 0.0)),
    *_lr("AnkleOut", "ankle", (0.0, 0.04, 0.0)),
    *_lr("ToeIn", "ankle", (0.13, -0.03, -0.03)),
    *_lr("ToeOut", "ankle", (0.13, 0.05, -0.03)),
)
#: GEARS club clusters (inferred from the trajectories, see data/SOURCE.md).
GEARS_CLUB_HEAD = ("Marker_2:2:1", "Marker_2:2:2", "Marker_2:2:3")
GEARS_CLUB_SHAFT = ("Marker_3:3:1", "Marker_3:3:2", "Marker_3:3:3")

#: Bone-length groups: joint (whose offset is scaled) -> group name.
LENGTH_GROUPS: dict[str, str] = {
    "left_hip": "pelvis", "right_hip": "pelvis",
    "left_knee": "thigh", "right_knee": "thigh",
    "left_ankle": "shin", "right_ankle": "shin",
    "left_toe": "foot", "right_toe": "foot", "left_toe_tip": "foot", "right_toe_tip": "foot",
    "spine": "spine", "chest": "spine", "neck": "neck", "upper_neck": "neck",
    "head": "head", "head_top": "head",
    "left_shoulder": "shoulders", "right_shoulder": "shoulders",
    "left_elbow": "upper_arm", "right_elbow": "upper_arm",
    "left_wrist": "forearm", "right_wrist": "forearm",
    "left_hand": "hand", "right_hand": "hand",
}
GROUP_NAMES: tuple[str, ...] = tuple(dict.fromkeys(LENGTH_GROUPS.values()))


@dataclass(frozen=True)
class IkConfig:
    """IK settings.

    active: joints whose rotation is fitted (others stay at the reference).
    pose_prior: weight (m per rad) pulling rotation vectors to 0 (the reference posture). It also picks
    the solution along directions the markers do not see (upper-arm twist of a straight arm, the split
    of a bend between spine or neck joints); 0.03 gave the best leave-one-out model error (0.003: 54,
    0.01: 61, 0.03: 47, 0.06: 57, 0.1: 56 mm at m=1) for 7-8 mm marker RMS.
    offset_prior: weight (m per m) pulling marker offsets to their first guesses (calibration).
    length_prior: weight (m per unit) pulling bone-length factors to 1 (calibration).
    calib_frames: frames used in calibration (cost grows with their square); calib_max_nfev: its
    iteration budget. fit_lengths: estimate bone-length factors.
    output_rate: Hz of the output clip (the capture is decimated to about this rate).
    """

    active: tuple[str, ...] = tuple(n for n in ARTICULATED if not n.endswith(("_toe", "_wrist")))
    pose_prior: float = 0.03
    offset_prior: float = 0.5
    length_prior: float = 0.05
    calib_frames: int = 8
    calib_max_nfev: int = 30
    fit_lengths: bool = True
    output_rate: float = 120.0


@dataclass(frozen=True, eq=False)
class IkResult:
    """clip: fitted motion (world = marker frame); offsets: (M, 3) marker offsets m; length_factors:
    (G,) per GROUP_NAMES; rms_mm: RMS residual over visible markers; per_frame_mm: (F,) RMS per frame."""

    clip: MotionClip
    offsets: FloatArray
    length_factors: FloatArray
    rms_mm: float
    per_frame_mm: FloatArray = field(default_factory=lambda: np.zeros(0))


class MarkerModel:
    """Marker positions predicted from a pose: the residual builder of calibration and tracking.

    A pose is ``(..., npose)``: root position (3) m, root rotation vector (3) rad, then one rotation
    vector (3) rad per ``config.active`` joint relative to ``reference`` (J, 3, 3).
    """

    def __init__(self, skeleton: Skeleton, reference: FloatArray, markers: Sequence[MarkerSpec],
                 config: IkConfig) -> None:
        self.sk = skeleton
        self.ref = reference  # (J, 3, 3) local reference rotations (identity where not articulated)
        self.cfg = config
        self.active = np.array([JOINT_INDEX[n] for n in config.active], dtype=np.int64)
        self.seg = np.array([JOINT_INDEX[m.segment] for m in markers], dtype=np.int64)
        self.guess = np.array([m.offset for m in markers], dtype=np.float64)
        gi = {g: k for k, g in enumerate(GROUP_NAMES)}
        self.group = np.array([gi.get(LENGTH_GROUPS.get(n, ""), -1) for n in JOINT_NAMES], dtype=np.int64)
        self.npose = 6 + 3 * len(self.active)

    def offsets(self, factors: FloatArray) -> FloatArray:
        f = np.ones(NUM_JOINTS)
        has = self.group >= 0
        f[has] = factors[self.group[has]]
        return np.asarray(self.sk.offsets * f[:, None])

    def rotations(self, pose: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """pose (..., npose) -> root position (..., 3), root rotation, joint rotations (..., J, 3, 3)."""
        lead = pose.shape[:-1]
        rots = np.broadcast_to(self.ref, (*lead, NUM_JOINTS, 3, 3)).copy()
        v = pose[..., 6:].reshape(*lead, len(self.active), 3)
        rots[..., self.active, :, :] = self.ref[self.active] @ exp_so3(v)
        return pose[..., :3], exp_so3(pose[..., 3:6]), rots

    def predict(self, pose: FloatArray, offsets: FloatArray, marker_off: FloatArray) -> FloatArray:
        """(..., M, 3) marker positions."""
        rp, rr, jr = self.rotations(pose)
        pos, frames = forward_kinematics(self.sk, rp, rr, jr, offsets)
        return np.asarray(pos[..., self.seg, :]
                          + np.einsum("...mij,mj->...mi", frames[..., self.seg, :, :], marker_off))


def _initial_root(obs: FloatArray, markers: Sequence[MarkerSpec]) -> FloatArray:
    """(6,) root position + rotation vector from the pelvis markers of one frame (M, 3)."""
    lab = [m.label for m in markers]
    pel = [i for i, m in enumerate(markers) if m.segment == "pelvis"]
    pts = obs[pel]
    ok = np.all(np.isfinite(pts), axis=1)
    center = pts[ok].mean(axis=0) if ok.any() else np.nanmean(obs, axis=0)
    rot = np.eye(3)
    need = ("WaistLeft", "WaistRight", "WaistLBack", "WaistRBack")
    if all(n in lab for n in need):
        wl, wr, bl, br = (obs[lab.index(n)] for n in need)
        if np.all(np.isfinite([wl, wr, bl, br])):
            left = 0.5 * (wl + bl) - 0.5 * (wr + br)
            fwd = 0.5 * (wl + wr) - 0.5 * (bl + br)
            z = np.cross(fwd, left)
            z /= np.linalg.norm(z)
            y = left - (left @ z) * z
            y /= np.linalg.norm(y)
            rot = np.stack([np.cross(y, z), y, z], axis=1)
    return np.concatenate([center, log_so3(rot)])


def fit_markers(
    traj: MarkerTrajectories,
    markers: Sequence[MarkerSpec] = GEARS_MARKERS,
    config: IkConfig | None = None,
    skeleton: Skeleton | None = None,
    reference: FloatArray | None = None,
    frames: NDArray[np.int64] | None = None,
    calibration: tuple[FloatArray, FloatArray] | None = None,
) -> IkResult:
    """Fit the skeleton to marker trajectories.

    traj: markers in metres, z up (labels must include every ``markers`` label).
    frames: capture frames to fit (default: decimated to ``config.output_rate``).
    reference: (J, 3, 3) reference local rotations (default: :func:`default_reference`).
    calibration: known (marker offsets (M, 3), length factors (G,)) to skip step 1.
    """
    cfg = config or IkConfig()
    sk = skeleton or Skeleton(offsets=DEFAULT_OFFSETS)
    if reference is None:
        reference = default_reference()
    idx = [traj.index(m.label) for m in markers]
    obs_all = traj.positions[:, idx]
    if frames is None:
        step = max(1, int(round(traj.frame_rate / cfg.output_rate)))
        frames = np.arange(0, traj.num_frames, step)
    frames = np.asarray(frames, dtype=np.int64)
    if frames.size < 2:
        raise MocapError(f"{traj.source}: need at least 2 frames to fit")
    obs = obs_all[frames]  # (F, M, 3)
    visible = np.all(np.isfinite(obs), axis=-1)
    if visible.sum(axis=1).min() < 4:
        raise MocapError(f"{traj.source}: some frames have fewer than 4 visible markers")
    prob = MarkerModel(sk, reference, markers, cfg)
    obs0 = np.where(visible[..., None], obs, 0.0)
    init_pose = np.zeros((len(frames), prob.npose))
    for k in range(len(frames)):
        init_pose[k, :6] = _initial_root(obs[k], markers)

    if calibration is None:
        factors, marker_off = _Calibration(prob, cfg, obs0, visible, init_pose).solve()
    else:
        marker_off, factors = (np.asarray(a, dtype=np.float64) for a in calibration)
    offs = prob.offsets(factors)

    poses = _track(prob, cfg, obs0, visible, init_pose, offs, marker_off)
    pred = prob.predict(poses, offs, marker_off)
    err = np.linalg.norm(pred - obs0, axis=-1)
    err = np.where(visible, err, np.nan)
    per_frame = np.sqrt(np.nanmean(err**2, axis=1)) * 1000.0
    rms = float(np.sqrt(np.nanmean(err**2)) * 1000.0)
    rp, rr, jr = prob.rotations(poses)
    rate = traj.frame_rate / float(np.median(np.diff(frames)))
    clip = MotionClip(Skeleton(sk.names, sk.parents, offs), rp, rr, jr, rate, traj.source,
                      fit_residual_mm=rms)
    return IkResult(clip, marker_off, factors, rms, per_frame)



class _Calibration:
    """Step 1 of :func:`fit_markers`: marker offsets, bone-length factors and the poses of a few
    frames, fitted together (Levenberg-Marquardt on the marker residuals, m, and the priors)."""

    def __init__(self, prob: MarkerModel, cfg: IkConfig, obs0: FloatArray, visible: NDArray[np.bool_],
                 init_pose: FloatArray) -> None:
        self.prob = prob
        self.cfg = cfg
        self.m = m = len(prob.seg)
        self.g = g = len(GROUP_NAMES)
        n_frames = len(init_pose)
        self.sel = sel = np.unique(np.linspace(0, n_frames - 1, min(cfg.calib_frames, n_frames)).astype(int))
        self.nf = nf = len(sel)
        self.ng = ng = g if cfg.fit_lengths else 0
        self.n_shared = ng + 3 * m
        self.visible = visible  # (F, M)
        self.obs0 = obs0  # (F, M, 3) m, 0 where not visible
        self.x0 = np.concatenate([np.ones(ng), prob.guess.reshape(-1), init_pose[sel].reshape(-1)])
        self.vis_s = visible[sel][..., None]
        self.n_fit = nf * m * 3
        self.n_res = nf * m * 3 + nf * (prob.npose - 6) + 3 * m + ng

    def unpack(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(length factors (G,), marker offsets (M, 3), poses (nf, npose)) of the parameters ``x``."""
        fac = np.ones(self.g)
        if self.ng:
            fac = x[:self.ng]
        off = x[self.ng:self.n_shared].reshape(self.m, 3)
        return fac, off, x[self.n_shared:].reshape(self.nf, self.prob.npose)

    def resid(self, x: FloatArray) -> FloatArray:
        prob, cfg, sel = self.prob, self.cfg, self.sel
        fac, off, pose = self.unpack(x)
        pred = prob.predict(pose, prob.offsets(fac), off)
        r = np.where(self.visible[sel][..., None], pred - self.obs0[sel], 0.0).reshape(-1)
        parts = [r, cfg.pose_prior * pose[:, 6:].reshape(-1),
                 cfg.offset_prior * (off - prob.guess).reshape(-1)]
        if self.ng:
            parts.append(cfg.length_prior * (fac - 1.0))
        return np.concatenate(parts)

    def jac(self, x: FloatArray) -> FloatArray:
        # forward differences, batched through the vectorised FK: shared columns perturb every
        # frame at once, pose columns perturb all frames' same parameter at once
        prob, cfg, sel, m, ng, nf = self.prob, self.cfg, self.sel, self.m, self.ng, self.nf
        n_shared, n_fit, vis_s, visible = self.n_shared, self.n_fit, self.vis_s, self.visible
        h = 1e-6
        fac, off, pose = self.unpack(x)
        base = prob.predict(pose, prob.offsets(fac), off)
        jm = np.zeros((self.n_res, x.size))
        for q in range(ng):
            f2 = fac.copy()
            f2[q] += h
            d = (prob.predict(pose, prob.offsets(f2), off) - base) / h
            jm[:n_fit, q] = np.where(vis_s, d, 0.0).reshape(-1)
        # offsets enter linearly: d pred_m / d off_m = frame of the marker's segment
        _, rr, jr = prob.rotations(pose)
        _, fr = forward_kinematics(prob.sk, pose[:, :3], rr, jr, prob.offsets(fac))
        fseg = fr[:, prob.seg]  # (nf, M, 3, 3)
        for mk in range(m):
            rows = (np.arange(nf)[:, None] * m * 3 + mk * 3 + np.arange(3)[None, :])  # (nf, 3)
            for c in range(3):
                jm[rows, ng + 3 * mk + c] = np.where(visible[sel][:, mk, None], fseg[:, mk, :, c], 0.0)
        pb = np.repeat(pose[None], prob.npose, axis=0) + h * np.eye(prob.npose)[:, None, :]
        d = (prob.predict(pb, prob.offsets(fac), off) - base) / h  # (npose, nf, M, 3)
        d = np.where(vis_s[None], d, 0.0)
        for k in range(nf):
            c0 = n_shared + k * prob.npose
            jm[k * m * 3:(k + 1) * m * 3, c0:c0 + prob.npose] = d[:, k].reshape(prob.npose, -1).T
            r0 = n_fit + k * (prob.npose - 6)
            jm[r0:r0 + prob.npose - 6, c0 + 6:c0 + prob.npose] = cfg.pose_prior * np.eye(prob.npose - 6)
        r0 = n_fit + nf * (prob.npose - 6)
        jm[r0:r0 + 3 * m, ng:n_shared] = cfg.offset_prior * np.eye(3 * m)
        if ng:
            jm[r0 + 3 * m:, :ng] = cfg.length_prior * np.eye(ng)
        return jm

    def solve(self) -> tuple[FloatArray, FloatArray]:
        """(length factors (G,), marker offsets (M, 3) m)."""
        sol = least_squares(self.resid, self.x0, jac=self.jac, method="lm", x_scale="jac",
                            max_nfev=self.cfg.calib_max_nfev)
        factors, marker_off, _ = self.unpack(sol.x)
        return factors.copy(), marker_off


def _track(prob: MarkerModel, cfg: IkConfig, obs0: FloatArray, visible: NDArray[np.bool_],
           init_pose: FloatArray, offs: FloatArray, marker_off: FloatArray) -> FloatArray:
    """Step 2 of :func:`fit_markers`: the pose (F, npose) of every frame with the calibration fixed,
    each frame started from the previous one's solution."""
    poses = np.empty((len(init_pose), prob.npose))
    prev = init_pose[0].copy()
    for k in range(len(init_pose)):
        vis = visible[k]
        target = obs0[k]

        def resid1(x: FloatArray, vis: NDArray[np.bool_] = vis, target: FloatArray = target) -> FloatArray:
            pred = prob.predict(x, offs, marker_off)
            r = np.where(vis[:, None], pred - target, 0.0).reshape(-1)
            return np.concatenate([r, cfg.pose_prior * x[6:]])

        def jac1(x: FloatArray, vis: NDArray[np.bool_] = vis) -> FloatArray:
            h = 1e-6
            xb = np.vstack([x[None], x[None] + h * np.eye(x.size)])
            pred = prob.predict(xb, offs, marker_off)
            d = np.where(vis[None, :, None], (pred[1:] - pred[:1]) / h, 0.0).reshape(x.size, -1).T
            return np.vstack([d, np.hstack([np.zeros((x.size - 6, 6)), cfg.pose_prior * np.eye(x.size - 6)])])

        x0 = prev.copy()
        x0[:6] = init_pose[k, :6] if k == 0 else prev[:6]
        sol = least_squares(resid1, x0, jac=jac1, method="lm", x_scale="jac", max_nfev=100)
        poses[k] = sol.x
        prev = sol.x
    return poses


def default_reference() -> FloatArray:
    """(J, 3, 3) reference local rotations: per joint, the mean rotation over the address..finish frames
    of the CMU full swings of the model library (identity where not articulated). Computed from the BVH
    files only, so IK results do not depend on a previously built model."""
    rots = []
    for f in LIBRARY["full_swing"]:
        if f.endswith(".bvh"):
            # Local joint rotations do not depend on the rigid normalisation into the golfer frame.
            clip = clip_from_bvh(read_bvh(data_path(f)))
            keys = find_key_postures(clip, "full_swing")
            rots.append(clip.joint_rotations[keys.address: keys.finish + 1])
    ref = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    if rots:
        allr = np.concatenate(rots)
        for j in ARTICULATED_INDEX:
            ref[j] = Rotation.from_matrix(allr[:, j]).mean().as_matrix()
    return ref


def club_from_markers(traj: MarkerTrajectories, lead_wrist: str = "LWristTop") -> FloatArray:
    """(F, 2, 3) grip and head points from the GEARS club clusters: head = head-cluster centroid, grip =
    the point of the shaft line (head -> shaft cluster) nearest the lead wrist marker. NaN where a
    cluster is missing."""
    head = np.mean([traj.marker(n) for n in GEARS_CLUB_HEAD], axis=0)
    shaft = np.mean([traj.marker(n) for n in GEARS_CLUB_SHAFT], axis=0)
    wrist = traj.marker(lead_wrist)
    u = shaft - head
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    grip = head + np.sum((wrist - head) * u, axis=-1, keepdims=True) * u
    return np.stack([grip, head], axis=1)


IK_VERSION = 3


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def clip_from_c3d(path: str | Path, config: IkConfig | None = None, cache_dir: str | Path | None = None,
                  write_cache: bool = False, use_cache: bool = True) -> MotionClip:
    """A GEARS C3D capture as a canonical joint-angle clip (marker frame, not normalised), with the
    measured club and the RMS marker fit residual.

    IK takes tens of seconds, so results are cached as ``<cache_dir>/<name>.ik.npz`` keyed by the
    file's sha256 and IK_VERSION (default cache_dir: golf_tracking/data/ik_cache, written by
    ``golf-swing model build``); a stale or missing cache entry is recomputed.
    """
    p = Path(path)
    cdir = Path(cache_dir) if cache_dir is not None else data_path("ik_cache")
    cfile = cdir / (p.stem + ".ik.npz")
    digest = _sha256(p)
    if use_cache and config is None and cfile.is_file():
        with np.load(cfile, allow_pickle=False) as z:
            if str(z["sha256"]) == digest and int(z["ik_version"]) == IK_VERSION:
                sk = Skeleton(offsets=np.asarray(z["offsets"]))
                return MotionClip(sk, z["root_positions"], z["root_rotations"], z["joint_rotations"],
                                  float(z["frame_rate"]), str(p), "right", np.asarray(z["club"]),
                                  float(z["rms_mm"]))
    traj = read_c3d(p)
    missing = [m.label for m in GEARS_MARKERS if m.label not in traj.labels]
    if missing:
        raise MocapError(f"{p}: not the GEARS marker set (missing {', '.join(missing)})")
    res = fit_markers(traj, GEARS_MARKERS, config)
    clip = res.clip
    step = max(1, int(round(traj.frame_rate / clip.frame_rate)))
    club = club_from_markers(traj)[::step][: clip.num_frames]
    out = MotionClip(clip.skeleton, clip.root_positions, clip.root_rotations, clip.joint_rotations,
                     clip.frame_rate, str(p), clip.handedness, club, res.rms_mm)
    if write_cache and config is None:
        cdir.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(cfile, sha256=np.str_(digest), ik_version=np.int64(IK_VERSION),
                            offsets=out.skeleton.offsets, root_positions=out.root_positions,
                            root_rotations=out.root_rotations, joint_rotations=out.joint_rotations,
                            frame_rate=np.float64(out.frame_rate), club=club, rms_mm=np.float64(res.rms_mm))
    return out
