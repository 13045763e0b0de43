"""End to end: a bundled synthetic bag through the four graph nodes, 3-D joints against its ground truth.

foreground_masking -> club_tracker -> joint_tracker -> motion_optimizer run in one process
(``golf-swing track``'s engine), then the pose evaluator compares /golf/joints_3d with
/ground_truth/joints_3d. The bag is ``bags/down_the_line`` (64_05, which the shipped model was built
from; the leave-one-out accuracy is benchmarks/bench_optimizer.py's job); when the bundled bag has not
been built (``bags/make_bags.sh``) the same swing is rendered into a temporary bag instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from golf_tracking.evaluation import pose3d
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.graph import GRAPH_NODES, GraphNode
from golf_tracking.pipeline import run_graph

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "down_the_line"
FOUR = (
    ("golf_tracking.nodes.foreground_masking", "ForegroundMaskingNode", "/golf/foreground_mask"),
    ("golf_tracking.nodes.club_tracker", "ClubTrackerNode", "/golf/club"),
    ("golf_tracking.nodes.joint_tracker", "JointTrackerNode", "/golf/joints_2d"),
    ("golf_tracking.nodes.motion_optimizer", "MotionOptimizerNode", "/golf/joint_states"),
)
MPJPE_BOUND_MM = 60.0


def _nodes() -> list[GraphNode]:
    """The four nodes, with the graph registry's rows (delays) where they are registered."""
    rows = {r.module: r for r in GRAPH_NODES}
    return [rows.get(m, GraphNode(m, c, t)) for m, c, t in FOUR]


def _bag(tmp_path: Path) -> Path:
    if (BAG / "metadata.yaml").is_file():
        return BAG
    from golf_tracking.commands.synth import synthesize_to_bag
    from golf_tracking.core.synth.synthesis import SynthConfig

    out = tmp_path / "down_the_line"
    mocap = ROOT / "src/golf_tracking/golf_tracking/data/cmu_golf/variant_rig/64_05.bvh"
    synthesize_to_bag(mocap, out, SynthConfig(view="down-the-line", width=320, height=240, fps=30, seed=2))
    return out


def test_bag_through_four_nodes_meets_the_mpjpe_bound(tmp_path: Path) -> None:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    bag = _bag(tmp_path)
    res = run_graph(bag, tmp_path / "run", nodes=_nodes(), progress=False, domain_id=64)
    assert res.counts["/golf/joint_states"] == res.frames
    assert res.counts["/golf/joints_3d"] == res.frames
    metrics = pose3d.evaluate(RunData(tmp_path / "run"), TruthData(bag))
    assert metrics["pose3d_coverage"] == 1.0 and metrics["pose3d_missing_frames"] == 0, metrics
    # In-sample (64_05 is in the model): target 60 mm, measured 26.6 mm (2.3x); the held-out bound is
    # src/golf_tracking/test/core/fit/test_held_out_swing.py's.
    assert metrics["mpjpe_mm"] <= MPJPE_BOUND_MM, metrics
    assert metrics["pa_mpjpe_mm"] <= metrics["mpjpe_mm"] + 1e-6
    # target median 5 px at 640x480 = 2.5 px here (projected with the camera the fit used, its focal as
    # fitted); measured 0.71 px (3.5x)
    assert metrics["reproj_err_px_median"] <= 2.5, metrics
    assert metrics["fps"] > 0
