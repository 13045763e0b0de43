"""joint_tracker on a synthetic bag over DDS, on the foreground node's masks (not the true mask):
bag_player -> foreground_masking -> joint_tracker (auto-initialised from the silhouette) -> bag_recorder;
one message per image with the image stamps, and the error bounds against /ground_truth/joints_2d
outside the initialisation frame. Plus unit tests of the joints2d evaluator's metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bagfixtures import face_on_bag

from golf_msgs_py import contract
from golf_msgs_py.types import Keypoints
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.joints2d import joint_metrics
from golf_tracking.graph import GRAPH_NODES
from golf_tracking.pipeline import run_graph

NAMES = contract.JOINTS_2D
MINE = ("golf_tracking.nodes.foreground_masking", "golf_tracking.nodes.joint_tracker")
#: Frames the tracker initialises on (the auto-initialisation reads the first frame's silhouette).
INIT_FRAMES = 1


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return face_on_bag(tmp_path_factory.mktemp("jt"))


@pytest.mark.dds
def test_masking_and_joint_nodes_meet_the_error_bounds_on_their_own_masks(bag: Path, tmp_path: Path) -> None:
    """The 2-D joints end to end on the suite's own masks: bag_player -> foreground_masking ->
    joint_tracker (initialised automatically from the first mask) -> bag_recorder, as golf-swing track
    runs them; scored against /ground_truth/joints_2d without the initialisation frame."""
    nodes = [row for row in GRAPH_NODES if row.module in MINE]
    assert [r.module for r in nodes] == list(MINE)
    result = run_graph(bag, tmp_path / "run", nodes=nodes, progress=False, timeout_s=600)
    truth = TruthData(bag)
    gt = truth.topic(contract.GT_JOINTS_2D.name)
    stamps = sorted(gt)
    assert result.frames == len(stamps) and result.counts[contract.JOINTS_2D_TOPIC.name] == len(stamps)
    got = RunData(tmp_path / "run").topic(contract.JOINTS_2D_TOPIC.name)
    assert sorted(got) == stamps  # exactly one message per image, with the image stamps
    scored = {s: gt[s] for s in stamps[INIT_FRAMES:]}  # frame 0 is where the tracker initialises
    m = joint_metrics(got, scored)
    intrinsics = truth.intrinsics()
    assert intrinsics is not None, "the bag has no camera_info"
    scale = 480.0 / intrinsics.height  # the targets are stated at 640x480
    assert m["joint_losses"] == 0 and m["joint_coverage"] == 1.0, m
    # target median <= 4 px (640x480); measured 1.05 px x 2 (320x240 -> 640 scale) = 2.1 px: 1.9x margin
    assert m["joint_err_px_median"] * scale <= 4.0, m
    # target p90 <= 10 px; measured 2.63 px x 2 = 5.3 px: the target itself, 1.9x margin
    assert m["joint_err_px_p90"] * scale <= 10.0, m


def _kp(stamp: int, uv: np.ndarray, names: tuple[str, ...] = NAMES) -> Keypoints:
    return Keypoints(stamp, "camera_optical", names, np.asarray(uv, float), np.ones(len(names)))


def test_joint_metrics_known_errors() -> None:
    truth = {s: _kp(s, np.zeros((5, 2))) for s in range(10)}
    est = {}
    for s in range(10):
        uv = np.zeros((5, 2))
        uv[:, 0] = s  # error = s px for every joint
        if s in (4, 5):
            uv[1] = np.nan  # left knee lost twice in a row
        est[s] = _kp(s, uv)
    del est[8]  # no message at all for frame 8
    m = joint_metrics(est, truth)
    errs = [s for s in range(10) if s != 8]
    knee = [s for s in errs if s not in (4, 5)]
    assert m["joint_err_px_median_head"] == pytest.approx(np.median(errs))
    assert m["joint_err_px_p90_left_knee"] == pytest.approx(np.percentile(knee, 90))
    assert m["joint_err_px_median"] == pytest.approx(np.median(errs * 4 + knee))
    assert m["joint_losses"] == 2 + 5  # two knee frames + frame 8 for all five joints
    assert m["joint_lost_events"] == 1 + 5
    assert m["joint_coverage"] == pytest.approx((50 - 7) / 50)


def test_joint_metrics_skips_invisible_truth_and_late_start() -> None:
    truth = {}
    for s in range(4):
        conf = np.ones(5)
        conf[0] = 0.0 if s == 3 else 1.0  # head behind the camera in frame 3
        truth[s] = Keypoints(s, "c", NAMES, np.zeros((5, 2)), conf)
    est = {s: _kp(s, np.full((5, 2), np.nan) if s == 0 else np.ones((5, 2))) for s in range(4)}
    m = joint_metrics(est, truth)
    assert m["joint_losses"] == 0  # frame 0 is before the tracker started
    assert m["joint_err_px_median"] == pytest.approx(np.sqrt(2))
    assert joint_metrics({}, {}) == {}
