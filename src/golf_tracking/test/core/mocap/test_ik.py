"""IK: synthetic markers generated from known joint angles are fitted back to those angles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.mocap.c3d import MarkerTrajectories
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.ik import GROUP_NAMES, IkConfig, MarkerModel, MarkerSpec, fit_markers
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, NUM_JOINTS, Skeleton

ACTIVE = ("left_hip", "left_knee", "right_hip", "right_knee", "lower_back", "spine",
          "left_shoulder", "left_elbow", "right_shoulder", "right_elbow")
# three non-collinear markers on every fitted segment and on the pelvis
SEGMENTS = ("pelvis",) + ACTIVE
MARKERS = tuple(
    MarkerSpec(f"{seg}_{k}", seg, off)
    for seg in SEGMENTS
    for k, off in enumerate(((0.05, 0.0, 0.02), (0.0, 0.06, -0.03), (-0.04, -0.02, 0.05)))
)


def synth(seed: int, n: int = 3) -> tuple[MarkerTrajectories, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    cfg = IkConfig(active=ACTIVE, pose_prior=0.0)
    prob = MarkerModel(Skeleton(), np.tile(np.eye(3), (NUM_JOINTS, 1, 1)), MARKERS, cfg)
    pose = np.zeros((n, prob.npose))
    pose[:, :3] = [0.1, -0.2, 0.95] + 0.01 * rng.normal(size=(n, 3))
    pose[:, 3:6] = 0.2 * rng.normal(size=(n, 3))
    pose[:, 6:] = 0.4 * rng.normal(size=(n, prob.npose - 6))
    off = np.array([m.offset for m in MARKERS])
    obs = prob.predict(pose, prob.offsets(np.ones(len(GROUP_NAMES))), off)
    return MarkerTrajectories(tuple(m.label for m in MARKERS), obs, 120.0, "synthetic"), pose, off


def test_ik_recovers_known_angles() -> None:
    traj, pose, off = synth(0)
    cfg = IkConfig(active=ACTIVE, pose_prior=0.0)
    res = fit_markers(traj, MARKERS, cfg, reference=np.tile(np.eye(3), (NUM_JOINTS, 1, 1)),
                      frames=np.arange(3), calibration=(off, np.ones(len(GROUP_NAMES))))
    assert res.rms_mm < 1e-3
    truth = Rotation.from_rotvec(pose[:, 6:].reshape(-1, 3)).as_matrix().reshape(3, len(ACTIVE), 3, 3)
    got = res.clip.joint_rotations[:, [JOINT_INDEX[n] for n in ACTIVE]]
    ang = Rotation.from_matrix((np.swapaxes(truth, -1, -2) @ got).reshape(-1, 3, 3)).magnitude()
    assert ang.max() < 1e-5
    np.testing.assert_allclose(res.clip.root_positions, pose[:, :3], atol=1e-7)


def test_calibration_fits_wrong_offset_guesses() -> None:
    # Offsets are only defined up to each segment's rigid gauge (a cluster turned about its joint looks like
    # the joint turned), so calibration is judged by the marker fit, against tracking with the bad guesses.
    traj, _, off = synth(1, n=3)
    guessed = tuple(MarkerSpec(m.label, m.segment, tuple(np.add(m.offset, 0.02)))
                    for m in MARKERS)
    ref = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    cfg = IkConfig(active=ACTIVE, pose_prior=0.0, offset_prior=1e-3, fit_lengths=False, calib_frames=3,
                   calib_max_nfev=15)
    res = fit_markers(traj, guessed, cfg, reference=ref, frames=np.arange(3))
    naive = fit_markers(traj, guessed, cfg, reference=ref, frames=np.arange(3),
                        calibration=(np.array([m.offset for m in guessed]), np.ones(len(GROUP_NAMES))))
    assert naive.rms_mm > 5.0
    assert res.rms_mm < 0.25 * naive.rms_mm


def test_ik_rejects_too_few_markers() -> None:
    traj, _, _ = synth(2)
    traj.positions[:, 3:] = np.nan
    with pytest.raises(MocapError, match="fewer than 4"):
        fit_markers(traj, MARKERS, IkConfig(active=ACTIVE), reference=np.tile(np.eye(3), (NUM_JOINTS, 1, 1)),
                    frames=np.arange(3), calibration=(np.zeros((len(MARKERS), 3)), np.ones(len(GROUP_NAMES))))
