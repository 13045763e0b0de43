"""Coaching-metric accuracy of the whole graph on rendered swings, and the cost of report + overlay video.

Accuracy: for each case (the three bundled bags, plus ``--synth`` renders of other shipped swings made
with ``golf-swing synth``'s renderer), ``golf-swing track`` runs the whole graph and every swing-level
metric of the last /golf/swing_metrics message is compared with the same metric of the ground truth
(:func:`golf_tracking.evaluation.swing_metrics.truth_metrics`: the true 3-D joints and key postures,
the true up direction). Printed per metric: the median and the worst |error| over the cases, next to the
issue's target where it has one, and the median error of the run's fitted joints evaluated at the TRUE
key postures (what is left of the error once the key postures are found exactly). The tracker errors
behind them (phase frames, MPJPE) are in ``benchmarks/bench_metrics.py``.

Cost: an 80-frame 640x480 render is tracked once, then ``write_report`` (page + overlay video) is timed
``--repeat`` times (median wall-clock s).

Usage: python benchmarks/bench_report.py [--bags BAG ...] [--synth KEY:VIEW:SEED ...] [--runs DIR ...]
       [--no-timing] [--repeat 3]
       (--runs reuses finished `golf-swing track` directories, one per case, in the order bags then synth)
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from golf_msgs_py import contract
from golf_tracking.cli import main as cli
from golf_tracking.commands.synth import synthesize_to_bag
from golf_tracking.core.metrics.swing import METRIC_INFO, compute_metrics
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.swing_metrics import SWING_LEVEL, truth_metrics
from golf_tracking.report.swing_report import write_report

ROOT = Path(__file__).resolve().parents[1]
DATA = data_path("cmu_golf")
BAGS = [ROOT / "bags" / n for n in ("face_on_driver", "down_the_line", "small_golfer")]
MOCAP = {"64_08": DATA / "64_08.bvh", "64_11": DATA / "64_11.bvh", "64_13": DATA / "64_13.bvh",
         "64_04": DATA / "variant_rig/64_04.bvh", "64_05": DATA / "variant_rig/64_05.bvh",
         "64_07": DATA / "variant_rig/64_07.bvh"}
SYNTH = ["64_04:face-on:4", "64_04:down-the-line:5", "64_08:down-the-line:6"]  # full swings
#: |error| targets of the issue (metric name: bound, in the metric's unit).
TARGETS = {"tempo_ratio": 0.2, "hand_speed_peak_mps": 0.5, "hand_speed_impact_mps": 0.5,
           "shoulder_turn_top_deg": 5.0, "hip_turn_top_deg": 5.0, "shoulder_turn_impact_deg": 5.0,
           "hip_turn_impact_deg": 5.0, "x_factor_top_deg": 5.0}


def _render(spec: str, out: Path, **overrides: Any) -> Path:
    key, view, seed = spec.split(":")
    synthesize_to_bag(MOCAP[key], out, SynthConfig(view=view, width=320, height=240, seed=int(seed)),
                      **overrides)
    return out


def _track(bag: Path, out: Path) -> Path:
    if cli(["track", str(bag), "--out", str(out), "--no-progress", "--no-report"]) != 0:
        raise SystemExit(f"golf-swing track failed on {bag}")
    return out


def errors(run_dir: Path, bag: Path) -> tuple[dict[str, float], dict[str, float]]:
    """({metric: |run - truth|}, the same with the run's metric recomputed from its fitted joints at the
    TRUE key postures -- the error left when the phase detection is perfect); NaN where a side lacks it."""
    run, truth = RunData(run_dir), TruthData(bag)
    msgs = run.topic(contract.METRICS.name)
    est = msgs[max(msgs)].as_dict() if msgs else {}
    true = truth_metrics(truth)
    fit: dict[str, float] = {}
    if run.has(contract.JOINTS_3D.name):
        j3d = run.topic(contract.JOINTS_3D.name)
        stamps = np.array(sorted(j3d), dtype=np.int64)
        fit = compute_metrics(stamps, np.array([j3d[s].positions for s in stamps]), truth.phases())
    return ({k: abs(est.get(k, math.nan) - true.get(k, math.nan)) for k in SWING_LEVEL},
            {k: abs(fit.get(k, math.nan) - true.get(k, math.nan)) for k in SWING_LEVEL})


def _fmt(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.3g}"


def _median(vals: list[float]) -> float:
    ok = [v for v in vals if math.isfinite(v)]
    return statistics.median(ok) if ok else math.nan


def accuracy(cases: list[tuple[str, Path, Path]]) -> None:
    both = [errors(run, bag) for _, bag, run in cases]
    print(f"\nmetric |error| over {len(cases)} rendered swings: " + ", ".join(n for n, _, _ in cases))
    print("(true-phases: the run's fitted joints evaluated at the true key postures)")
    print(f"  {'metric':<32} {'unit':<6} {'median':>8} {'worst':>8} {'target':>7} {'true-phases':>11}"
          "  per case")
    for k in SWING_LEVEL:
        vals = [e[k] for e, _ in both]
        ok = [v for v in vals if math.isfinite(v)]
        worst = max(ok) if ok else math.nan
        target = f"{TARGETS[k]:g}" if k in TARGETS else ""
        print(f"  {k:<32} {METRIC_INFO[k][0]:<6} {_fmt(_median(vals)):>8} {_fmt(worst):>8} {target:>7} "
              f"{_fmt(_median([f[k] for _, f in both])):>11}  " + " ".join(_fmt(v) for v in vals))


def timing(tmp: Path, repeat: int) -> None:
    bag = _render("64_08:face-on:7", tmp / "vga", width=640, height=480)  # default crop: ~80 frames
    run = _track(bag, tmp / "vga_run")
    frames = len(RunData(run).swing["per_frame"])  # type: ignore[index]
    times, files = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        files = write_report(run, bag)
        times.append(time.perf_counter() - t0)
    assert files is not None
    print(f"\nreport + overlay of a {frames}-frame 640x480 run: median {statistics.median(times):.2f} s "
          f"(runs {', '.join(f'{t:.2f}' for t in times)}); page {files.html.stat().st_size / 1e6:.2f} MB, "
          f"video {files.overlay} ({files.codec})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bags", nargs="*", type=Path, default=BAGS)
    ap.add_argument("--synth", nargs="*", default=SYNTH, help=f"renders KEY:VIEW:SEED (KEY in {list(MOCAP)})")
    ap.add_argument("--runs", nargs="*", type=Path, default=None)
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_report_") as tmp_s:
        tmp = Path(tmp_s)
        bags = [(b.name, b) for b in args.bags] + [
            (s, _render(s, tmp / s.replace(":", "_"))) for s in args.synth]
        if args.runs is not None and len(args.runs) != len(bags):
            ap.error(f"--runs needs one directory per case ({len(bags)}), got {len(args.runs)}")
        cases = [(name, bag, args.runs[i] if args.runs is not None else _track(bag, tmp / f"run{i}"))
                 for i, (name, bag) in enumerate(bags)]
        accuracy(cases)
        if not args.no_timing:
            timing(tmp, args.repeat)


if __name__ == "__main__":
    main()
