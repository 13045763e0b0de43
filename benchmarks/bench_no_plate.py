"""The real-video path on the example bags' renders with the plate withheld.

For every bag in DIR (default bags/): a copy without ``/camera/background``, then the ``golf-swing track``
graph in four variants, each evaluated against the bag's ground truth (``golf-swing eval --truth``):

* ``plate``: the bag as it is (the plain graph);
* ``both``: no plate -- learned segmentation, body landmarks and the appearance tracker's joints in the
  fit (the real-video default);
* ``wsl_only``: no plate, the landmarks node running but not fitted (motion_optimizer
  ``use_landmarks:=false``);
* ``landmarks_only``: no plate, no appearance tracker (joint_tracker left out of the graph).

Prints per bag and variant: mask IoU (median), 3-D MPJPE and PA-MPJPE (mm), the graph's frames/s.
Targets: no-plate mask IoU >= 0.85; no-plate MPJPE within 10 mm of the plate's.

    python benchmarks/bench_no_plate.py [DIR] [--variants plate,both,...] [--in-process] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from pathlib import Path

from golf_msgs_py import contract
from golf_tracking.bagio import BagReader, BagWriter
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.runner import evaluate
from golf_tracking.graph import GRAPH_NODES, GraphNode, video_graph
from golf_tracking.pipeline import PipelineError, run_graph

DEFAULT_DIR = Path(__file__).resolve().parents[1] / "bags"
VARIANTS = ("plate", "both", "wsl_only", "landmarks_only")
SHOWN = ("mask_iou_median", "mpjpe_mm", "pa_mpjpe_mm", "fps")


def without_plate(bag: Path, out: Path) -> Path:
    """A copy of ``bag`` without its background plate (same storage as written by BagWriter: mcap)."""
    with BagReader(bag) as r, BagWriter(out) as w:
        for topic, msgtype, stamp, data in r.messages():
            if topic != contract.BACKGROUND.name:
                w.write_raw(topic, msgtype, data, stamp)
    return out


def variant_graph(name: str) -> list[GraphNode]:
    """The graph rows of one variant (see the module docstring)."""
    if name == "plate":
        return list(GRAPH_NODES)
    if name == "wsl_only":
        return video_graph(params={"motion_optimizer": (("use_landmarks", False),)})
    rows = video_graph()
    if name == "landmarks_only":
        rows = [r for r in rows if r.executable != "joint_tracker"]
    return [dataclasses.replace(r) for r in rows]


def run_variant(bag: Path, plate_free: Path, name: str, work: Path, processes: bool) -> dict[str, float]:
    out = work / name
    try:
        run_graph(bag if name == "plate" else plate_free, out, processes, nodes=variant_graph(name),
                  progress=False)
    except PipelineError as exc:
        print(f"{bag.name} {name}: {str(exc).splitlines()[0]}", file=sys.stderr)
    metrics = evaluate(RunData(out), TruthData(bag))
    return {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, nargs="?", default=DEFAULT_DIR, help="folder of example bags")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated subset of "
                    + ", ".join(VARIANTS))
    ap.add_argument("--in-process", action="store_true", help="one process for the graph (default: one "
                    "per node)")
    ap.add_argument("--json", action="store_true", help="print one JSON object {bag: {variant: metrics}}")
    args = ap.parse_args()
    variants = [v for v in args.variants.split(",") if v]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        raise SystemExit(f"unknown variants {bad}; choose from {VARIANTS}")
    bags = sorted(p for p in args.dir.iterdir() if (p / "metadata.yaml").is_file())
    results: dict[str, dict[str, dict[str, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-no-plate-") as tmp:
        for bag in bags:
            work = Path(tmp) / bag.name
            plate_free = without_plate(bag, work / "no_plate")
            results[bag.name] = {v: run_variant(bag, plate_free, v, work, not args.in_process)
                                 for v in variants}
    if args.json:
        print(json.dumps({b: {v: {k: (x if math.isfinite(x) else None) for k, x in m.items()}
                              for v, m in r.items()} for b, r in results.items()}, sort_keys=True))
        return
    print(f"{'bag':16s} {'variant':15s} " + " ".join(f"{k:>16s}" for k in SHOWN))
    for b, r in results.items():
        for v, m in r.items():
            print(f"{b:16s} {v:15s} " + " ".join(f"{m.get(k, math.nan):16.3f}" for k in SHOWN))


if __name__ == "__main__":
    main()
