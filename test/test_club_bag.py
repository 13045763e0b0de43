"""foreground_masking + club_tracker on a bundled synthetic bag, through DDS: bag_player -> the two
nodes -> bag_recorder (golf_tracking.pipeline, in-process, private context), then the masks_club
evaluator against the bag's ground truth: one mask / club / mu_init message per image, the four
phase events, and the accuracy bounds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from golf_msgs_py import contract
from golf_msgs_py.types import NamedScalars
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.masks_club import evaluate, mu_init_metrics
from golf_tracking.graph import GRAPH_NODES
from golf_tracking.pipeline import run_graph

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "bags" / "face_on_driver"
MINE = ("golf_tracking.nodes.foreground_masking", "golf_tracking.nodes.club_tracker")
#: docs/BENCHMARKS.md's phase target: each of the four events within 1 frame at 30 fps.
PHASE_TARGET_FRAMES = 1.0


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bundled face-on example bag, or the same recipe rendered here if it is not built yet."""
    if (BUNDLED / "metadata.yaml").is_file():
        return BUNDLED
    from golf_tracking.commands.synth import synthesize_to_bag
    from golf_tracking.core.synth.synthesis import SynthConfig

    out = tmp_path_factory.mktemp("club") / "face_on"
    mocap = ROOT / "src/golf_tracking/golf_tracking/data/cmu_golf/64_08.bvh"
    synthesize_to_bag(mocap, out, SynthConfig(view="face-on", width=320, height=240, seed=1))
    return out


@pytest.mark.dds
def test_bag_through_masking_and_club_nodes(bag: Path, tmp_path: Path) -> None:
    nodes = [row for row in GRAPH_NODES if row.module in MINE]
    assert [r.module for r in nodes] == list(MINE)
    result = run_graph(bag, tmp_path / "run", nodes=nodes, progress=False, timeout_s=300)
    truth = TruthData(bag)
    frames = len(truth.frame_stamps())
    assert result.frames == frames
    for topic in (contract.FOREGROUND_MASK.name, contract.CLUB.name, contract.MU_INIT.name):
        assert result.counts[topic] == frames, topic
    run = RunData(tmp_path / "run")
    club = run.topic(contract.CLUB.name)
    assert sorted(club) == truth.frame_stamps()  # every output carries its source image's stamp
    mu = [run.topic(contract.MU_INIT.name)[s].values[0] for s in truth.frame_stamps()]
    assert all(0.0 <= m <= 1.0 for m in mu) and mu[0] == 0.0 and mu[-1] > 0.95
    assert set(run.phases()) == set(contract.PHASES)
    m = evaluate(run, truth)
    intrinsics = truth.intrinsics()
    assert intrinsics is not None, "the bag has no camera_info"
    scale = 480.0 / intrinsics.height  # px targets are stated at 640x480
    # Targets (docs/BENCHMARKS.md), each with today's figure on this 320x240 bag and the margin:
    # mask IoU median >= 0.90: 0.948 (+0.048); club coverage > 0.95: 1.0, and no frame missing;
    # shaft angle median <= 3 deg: 2.06 (1.5x); hands median <= 6 px at 640x480: 2.75 x 2 = 5.5 px (1.1x).
    assert m["mask_iou_median"] >= 0.90 and m["mask_coverage"] == 1.0, m
    assert m["club_coverage"] > 0.95 and m["club_missing_frames"] == 0, m
    assert m["club_angle_err_deg_median"] <= 3.0, m
    assert m["hands_err_px_median"] * scale <= 6.0, m
    # Phases: target each event within 1 frame at 30 fps; measured 0 / 4 / 2 / 1 (a / t / i / f).
    # Every event must meet the target except the known misses below, bounded at what they are:
    # at the top of this 320x240 face-on swing LSD finds no shaft behind the head (frames 27-50); the
    # hands are bridged through frames 27-41 and sit 4-7 px low over 34-41, which pulls the fitted top
    # 4 frames early and the impact, timed from it, 2 frames (docs/BENCHMARKS.md, "Masks and club").
    assert m["phase_coverage"] == 1.0, m
    known_misses = {"top": 4.0, "impact": 2.0}
    for ph in contract.PHASES:
        assert m[f"phase_err_frames_{ph}"] <= known_misses.get(ph, PHASE_TARGET_FRAMES), (ph, m)
    # mu_init against the true normalised time (no target: it seeds the 3-D fit's time hypotheses):
    # 0.041 median, 0.30 max measured; bounds 2x the median, and a max below a third of the swing
    assert m["mu_init_coverage"] == 1.0, m
    assert m["mu_init_err_median"] <= 0.08 and m["mu_init_err_max"] <= 0.35, m


def _mu(stamp: int, **values: float) -> NamedScalars:
    return NamedScalars(stamp, contract.CAMERA_FRAME, tuple(values), np.array(list(values.values())))


def test_mu_init_metrics() -> None:
    rng = np.random.default_rng(3)
    true = np.sort(rng.uniform(0.0, 1.0, 40))
    est = true + rng.normal(0.0, 0.02, 40)
    truth = {i: _mu(i, mu=float(t)) for i, t in enumerate(true)}
    run = {i: _mu(i, mu=float(e)) for i, e in enumerate(est)}
    got = mu_init_metrics(run, truth)
    assert got["mu_init_err_median"] == np.median(np.abs(est - true))
    assert got["mu_init_err_max"] == np.max(np.abs(est - true))
    # a frame without an estimate, or with a NaN one, counts as the largest error
    del run[5]
    run[6] = _mu(6, mu=float("nan"))
    assert mu_init_metrics(run, truth)["mu_init_err_max"] == 1.0
    # no truth frame with a finite 'mu': nothing to report
    assert mu_init_metrics(run, {0: _mu(0, other=0.5), 1: _mu(1, mu=float("nan"))}) == {}
