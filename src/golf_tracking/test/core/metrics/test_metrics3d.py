"""Tests for the 3-D pose metrics against constructed ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.metrics import pose3d as m3
from golf_tracking.core.metrics.errors import MetricsError


def _poses(n: int = 5, j: int = 12, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, j, 3)) * 0.3 + np.array([0.0, 0.0, 4.0])


def test_mpjpe_is_translation_invariant_after_root_alignment() -> None:
    gt = _poses()
    pred = gt + np.array([0.5, -0.2, 1.0])
    assert m3.mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-12)
    assert m3.mpjpe(pred, gt, root_index=None) == pytest.approx(np.linalg.norm([0.5, -0.2, 1.0]))


def test_mpjpe_known_offset_and_nan_ignored() -> None:
    gt = _poses()
    pred = gt.copy()
    pred[:, 3] += np.array([0.0, 0.03, 0.04])  # 50 mm on one of 12 joints
    assert m3.mpjpe(pred, gt) == pytest.approx(0.05 / 12)
    pred[:, 5] = np.nan
    assert m3.mpjpe(pred, gt) == pytest.approx(0.05 / 11)


def test_pa_mpjpe_removes_similarity_but_not_shape_error() -> None:
    gt = _poses()
    rot = Rotation.from_rotvec([0.3, -0.5, 0.2]).as_matrix()
    pred = 1.3 * gt @ rot.T + np.array([1.0, 2.0, 3.0])
    assert m3.pa_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-9)
    assert m3.mpjpe(pred, gt) > 0.1
    rng = np.random.default_rng(1)
    noisy = gt + rng.normal(size=gt.shape) * 0.01
    assert 0.0 < m3.pa_mpjpe(noisy, gt) <= m3.mpjpe(noisy, gt, root_index=None)


def test_procrustes_excludes_reflection() -> None:
    gt = _poses(n=1)
    mirrored = gt * np.array([-1.0, 1.0, 1.0])
    aligned = m3.procrustes_align(mirrored, gt)
    assert np.isfinite(aligned).all()
    assert m3.pa_mpjpe(mirrored, gt) > 0.01  # a rotation cannot undo a mirror


def test_reprojection_median_and_wrist_depth() -> None:
    gt_px = np.zeros((2, 3, 2))
    pred_px = gt_px + np.array(
        [[[3.0, 4.0], [0.0, 1.0], [6.0, 8.0]], [[0.0, 2.0], [np.nan, 0.0], [0.0, 0.0]]]
    )
    assert m3.median_reprojection_error(pred_px, gt_px) == pytest.approx(2.0)
    gt = _poses(n=2, j=4)
    pred = gt.copy()
    pred[:, 2, 2] += 0.07
    pred[:, 3, 2] -= 0.03
    pred[:, 3, 0] += 0.5  # lateral error does not count as depth error
    assert m3.wrist_depth_error(pred, gt, (2, 3)) == pytest.approx(0.05)
    assert m3.depth_errors(pred, gt, (2,))[0, 0] == pytest.approx(0.07)


def test_shape_mismatch_is_a_clear_error() -> None:
    with pytest.raises(MetricsError, match=r"\(N, J, 3\)"):
        m3.mpjpe(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)))


def test_frames_without_an_estimate_are_counted_not_averaged_away() -> None:
    # The case that hides a failure: a fit that returned NaN in 9 frames of 10 averages its one good
    # frame; the coverage says 1 of 10.
    gt = _poses(n=10)
    pred = gt.copy()
    pred[:, 3] += np.array([0.0, 0.03, 0.04])  # 50 mm on one joint of 12
    pred[1:] = np.nan
    assert m3.mpjpe(pred, gt) == pytest.approx(0.05 / 12)  # the average alone looks fine
    assert m3.frame_coverage(pred, gt) == (1, 10)
    assert m3.scored_frames(pred, gt).tolist() == [True] + [False] * 9
    # a joint the truth lacks does not unscore a frame; one the fit lacks does
    pred = gt.copy()
    gt_hidden = gt.copy()
    gt_hidden[2, 4] = np.nan
    pred[2, 4] = np.nan
    pred[3, 4] = np.nan
    assert m3.scored_frames(pred, gt_hidden).tolist() == [True] * 3 + [False] + [True] * 6
    gt_hidden[5] = np.nan  # no truth at all: not a frame to score
    assert m3.frame_coverage(pred, gt_hidden) == (8, 9)
    with pytest.raises(MetricsError):
        m3.scored_frames(pred[:, :3], gt)
