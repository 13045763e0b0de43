"""Swing metrics benchmark: what the whole graph reports for a swing against the same metrics of the truth.

For each bag with ground truth: ``golf-swing track`` (the whole graph, in one process, as users run it)
into a temporary directory, then the last /golf/swing_metrics message (swing.json's ``metrics``) against
:func:`golf_tracking.core.metrics.swing.compute_metrics` on the bag's true 3-D joints and phases, plus
the phase errors (frames) and MPJPE that explain the differences.

With ``--speed native real`` (and ``--fps 30 60``) the bags are instead rendered afresh from the three
bundled bags' recipes (bags/make_bags.sh: swing, view, size, body scale, seed) at each swing speed and
frame rate (``real``: re-timed to tour speed, tempo 3 and downswing 0.28 s, ``SWING_SPEEDS``).

Usage: python benchmarks/bench_metrics.py [--bags BAG ...] [--runs DIR ...]
       (--runs reuses finished `golf-swing track` output directories, one per bag, in the same order)
       python benchmarks/bench_metrics.py --speed native real [--fps 30 60] [--recipes face_on_driver ...]
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from golf_tracking.commands.synth import synthesize_to_bag
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SWING_SPEEDS, SynthConfig
from golf_tracking.evaluation import runner
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.swing_metrics import SWING_LEVEL, truth_metrics
from golf_tracking.pipeline import run_graph

ROOT = Path(__file__).resolve().parents[1]
BAGS = [ROOT / "bags" / n for n in ("face_on_driver", "down_the_line", "small_golfer")]
#: The bundled bags' recipes (bags/make_bags.sh): mocap under data/cmu_golf, view, body scale, seed.
RECIPES = {
    "face_on_driver": ("64_08.bvh", "face-on", 1.0, 1),
    "down_the_line": ("variant_rig/64_05.bvh", "down-the-line", 1.0, 2),
    "small_golfer": ("variant_rig/64_07.bvh", "face-on", 0.9, 3),
}
CONTEXT = ("pose3d_coverage", "mpjpe_mm", "phase_coverage", "phase_err_frames_address",
           "phase_err_frames_top", "phase_err_frames_impact", "phase_err_frames_finish")


def _fmt(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.2f}"


def report(run_dir: Path, bag: Path) -> None:
    truth = TruthData(bag)
    run = RunData(run_dir)
    msgs = run.topic("/golf/swing_metrics")
    est = msgs[max(msgs)].as_dict() if msgs else {}
    true = truth_metrics(truth)
    scores = runner.evaluate(run, truth, ["pose3d", "masks_club"])
    shown = {k: math.nan if (v := scores.get(k)) is None else v for k in CONTEXT}
    print(f"\n{bag.name}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in shown.items()))
    print(f"  {'metric':<24} {'graph':>8} {'truth':>8} {'|error|':>8}")
    for k in SWING_LEVEL:
        e, t = est.get(k, math.nan), true.get(k, math.nan)
        print(f"  {k:<24} {_fmt(e):>8} {_fmt(t):>8} {_fmt(abs(e - t)):>8}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bags", nargs="*", type=Path, default=BAGS)
    ap.add_argument("--runs", nargs="*", type=Path, default=None)
    ap.add_argument("--speed", nargs="+", choices=list(SWING_SPEEDS), default=None,
                    help="render the bundled bags' recipes at these swing speeds instead of reading the bags")
    ap.add_argument("--fps", type=float, nargs="+", default=[30.0], help="frame rates of --speed renders")
    ap.add_argument("--recipes", nargs="+", choices=list(RECIPES), default=list(RECIPES))
    args = ap.parse_args()
    if args.speed is not None:
        with tempfile.TemporaryDirectory(prefix="bench_metrics_") as tmp:
            for name in args.recipes:
                mocap, view, scale, seed = RECIPES[name]
                for speed in args.speed:
                    for fps in args.fps:
                        cfg = SynthConfig(view=view, fps=fps, width=320, height=240, body_scale=scale,
                                          seed=seed, **SWING_SPEEDS[speed])
                        bag = Path(tmp) / f"{name}_{speed}_{fps:.0f}fps"
                        synthesize_to_bag(data_path("cmu_golf", *mocap.split("/")), bag, cfg)
                        run_dir = Path(tmp) / f"run_{bag.name}"
                        run_graph(bag, run_dir, progress=False)
                        report(run_dir, bag)
        return
    if args.runs is not None and len(args.runs) != len(args.bags):
        ap.error(f"--runs needs one directory per bag ({len(args.bags)}), got {len(args.runs)}")
    with tempfile.TemporaryDirectory(prefix="bench_metrics_") as tmp:
        for i, bag in enumerate(args.bags):
            if args.runs is not None:
                run_dir = args.runs[i]
            else:
                run_dir = Path(tmp) / bag.name
                run_graph(bag, run_dir, progress=False)
            report(run_dir, bag)


if __name__ == "__main__":
    main()
