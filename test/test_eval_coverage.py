"""``golf-swing eval`` counts frames without an estimate instead of dropping them: every evaluator reports
its coverage, and the command fails, naming the metric, when a coverage is below --min-coverage."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from bagfixtures import image_stamp

from golf_msgs_py import contract
from golf_msgs_py.convert import keypoints_to_msg, points3d_to_msg, scalars_to_msg
from golf_msgs_py.types import Keypoints, NamedScalars, Points3D
from golf_tracking.bagio import BagWriter
from golf_tracking.cli import main
from golf_tracking.evaluation import joints2d, masks_club, pose3d, swing_metrics
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.runner import MIN_COVERAGE, bound_failures, low_coverage, parse_bound

N = 10
JOINTS = 27


def _truth_poses() -> np.ndarray:
    """(N, 27, 3) m: a pose drifting along x, 4 m in front of the camera."""
    rng = np.random.default_rng(5)
    base = rng.normal(size=(JOINTS, 3)) * 0.3 + np.array([0.0, 0.0, 4.0])
    return np.array([base + [0.01 * i, 0.0, 0.0] for i in range(N)])


def _bags(tmp_path: Path, nan_frames: set[int]) -> tuple[Path, Path]:
    """A truth bag (3-D and 2-D joints) and a run bag: the truth plus 20 mm on one axis, NaN in
    ``nan_frames``, every 2-D joint 1 px off, and the truth's own swing metrics."""
    poses = _truth_poses()
    truth, run = tmp_path / "truth", tmp_path / "run"
    names = contract.JOINTS_2D
    stamps = [image_stamp(i) for i in range(N)]
    with BagWriter(truth) as t:
        for s, p in zip(stamps, poses, strict=True):
            t.write(contract.GT_JOINTS_3D.name, points3d_to_msg(Points3D(s, contract.CAMERA_FRAME, p)), s)
            uv = np.full((len(names), 2), 1e-8 * (s - stamps[0]))
            t.write(contract.GT_JOINTS_2D.name, keypoints_to_msg(
                Keypoints(s, contract.CAMERA_FRAME, names, uv, np.ones(len(names)))), s)
    true_metrics = swing_metrics.truth_metrics(TruthData(truth))
    with BagWriter(run) as r:
        for i, (s, p) in enumerate(zip(stamps, poses, strict=True)):
            est = p + [0.0, 0.02, 0.0]
            est[0] = p[0]  # the root exact: 20 mm on the 26 other joints after root alignment
            if i in nan_frames:
                est = np.full_like(p, np.nan)
            r.write(contract.JOINTS_3D.name, points3d_to_msg(Points3D(s, contract.CAMERA_FRAME, est)), s)
            uv = np.full((len(names), 2), 1e-8 * (s - stamps[0])) + [1.0, 0.0]
            r.write(contract.JOINTS_2D_TOPIC.name, keypoints_to_msg(
                Keypoints(s, contract.CAMERA_FRAME, names, uv, np.ones(len(names)))), s)
        r.write(contract.METRICS.name, scalars_to_msg(NamedScalars(
            stamps[-1], contract.GOLFER_FRAME, tuple(true_metrics),
            np.array(list(true_metrics.values())))), stamps[-1])
    return run, truth


def test_a_fit_with_nan_in_half_the_frames_fails_the_evaluation(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    run, truth = _bags(tmp_path, nan_frames=set(range(0, N, 2)))
    m = pose3d.evaluate(RunData(run), TruthData(truth))
    # the average over the scored frames alone would pass any bound; the coverage says half is missing
    assert m["mpjpe_mm"] == pytest.approx(20.0 * 26 / 27)
    assert m["pose3d_coverage"] == 0.5 and m["pose3d_missing_frames"] == 5.0
    assert main(["eval", str(run), "--truth", str(truth), "--json"]) == 1
    out = capsys.readouterr()
    assert json.loads(out.out)["pose3d_coverage"] == 0.5  # the metrics are printed all the same
    assert "pose3d_coverage = 0.5" in out.err and "joint_coverage" not in out.err
    # the floor is a choice: with --min-coverage 0.5 the same run passes
    assert main(["eval", str(run), "--truth", str(truth), "--min-coverage", "0.5"]) == 0


def test_a_complete_run_passes_and_a_missing_topic_is_coverage_zero(
        tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    run, truth = _bags(tmp_path, nan_frames=set())
    assert main(["eval", str(run), "--truth", str(truth), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["pose3d_coverage"] == 1.0 and m["joint_coverage"] == 1.0 and m["joint_missing_frames"] == 0
    assert m["mpjpe_mm"] == pytest.approx(20.0 * 26 / 27) and m["joint_err_px_median"] == pytest.approx(1.0)
    # a run without any 3-D joints is not "no metric": it is a run that scored no frame
    empty = tmp_path / "empty"
    with BagWriter(empty) as w:
        w.write(contract.CLUB.name, keypoints_to_msg(Keypoints(image_stamp(0), contract.CAMERA_FRAME,
                                                                contract.CLUB_KEYPOINTS, np.zeros((2, 2)),
                                                                np.array([1.0, 1.0]))), image_stamp(0))
    got = pose3d.evaluate(RunData(empty), TruthData(truth))
    assert got["pose3d_coverage"] == 0.0 and got["pose3d_missing_frames"] == N
    assert np.isnan(got["mpjpe_mm"])
    assert joints2d.evaluate(RunData(empty), TruthData(truth))["joint_coverage"] == 0.0
    assert main(["eval", str(empty), "--truth", str(truth)]) == 1
    assert "joint_coverage = 0.0" in capsys.readouterr().err


def test_every_group_reports_its_coverage() -> None:
    assert 0.0 < MIN_COVERAGE <= 1.0
    assert low_coverage({"a_coverage": 0.9, "b_coverage": None, "c_coverage": 1.0, "d": 0.0}, 0.95) == {
        "a_coverage": 0.9, "b_coverage": None}
    mask = np.ones((4, 4), np.uint8)
    m = masks_club.mask_metrics({1: mask}, {1: mask, 2: mask})
    assert m["mask_coverage"] == 0.5 and m["mask_missing_frames"] == 1 and m["mask_iou_median"] == 0.5
    club = Keypoints(0, "c", contract.CLUB_KEYPOINTS, np.array([[0.0, 0.0], [10.0, 0.0]]),
                     np.array([1.0, 1.0]))
    m = masks_club.club_metrics({1: club}, {1: club, 2: club, 3: club})
    assert m["club_coverage"] == pytest.approx(1 / 3) and m["club_missing_frames"] == 2
    m = masks_club.phase_metrics({"top": 5}, {"address": 1, "top": 5}, [1, 5])
    assert m["phase_coverage"] == 0.5 and m["phase_missing"] == 1 and m["phase_err_frames_top"] == 0
    assert swing_metrics.SWING_LEVEL  # the swing metrics' coverage is over these names


def test_bounds_name_the_metrics_a_run_misses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert parse_bound("mpjpe_mm<=60") == ("mpjpe_mm", "<=", 60.0)
    assert parse_bound(" mask_iou_median >= 0.9") == ("mask_iou_median", ">=", 0.9)
    with pytest.raises(ValueError, match="KEY<=VALUE"):
        parse_bound("mpjpe_mm=60")
    metrics: dict[str, float | None] = {"a": 1.0, "b": None}
    assert bound_failures(metrics, [("a", "<=", 1.0), ("a", ">=", 1.0)]) == []
    assert bound_failures(metrics, [("a", "<=", 0.5), ("b", "<=", 1.0), ("c", ">=", 0.0)]) == [
        "a = 1.0 (bound <= 0.5)", "b = None (bound <= 1)", "c = None (bound >= 0)"]
    run, truth = _bags(tmp_path, nan_frames=set())
    assert main(["eval", str(run), "--truth", str(truth), "--bound", "mpjpe_mm<=20"]) == 0
    capsys.readouterr()
    assert main(["eval", str(run), "--truth", str(truth), "--bound", "mpjpe_mm<=15",
                 "--bound", "joint_err_px_median<=2"]) == 1
    err = capsys.readouterr().err
    assert "bounds missed: mpjpe_mm = 19.25" in err and "joint_err_px_median" not in err
