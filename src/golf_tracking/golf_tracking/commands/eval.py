"""Compare a run (golf-swing track output) with a ground-truth bag; print flat metrics.

Every evaluator in golf_tracking.evaluation.EVALUATORS contributes its keys; --json prints one JSON
object on stdout, otherwise one "key: value" line per metric. On a real clip, --annotations (and
--points) compare DIR/swing.json with hand annotations instead (golf_tracking.evaluation.annotations).
The exit code is 1 when a ``*_coverage`` metric (frames, joints or events of the truth the run has an
estimate for) is below --min-coverage, or a metric misses a --bound (e.g.
``--bound club_angle_err_deg_median<=3``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from golf_tracking.bagio import BagError
from golf_tracking.commands.errors import fail
from golf_tracking.evaluation.annotations import AnnotationError, evaluate_run
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.runner import (
    MIN_COVERAGE,
    EvaluationError,
    bound_failures,
    evaluate,
    low_coverage,
    parse_bound,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path, help="output directory of golf-swing track (or a result bag)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--truth", type=Path, help="ground-truth bag")
    src.add_argument("--annotations", type=Path,
                     help="hand-annotated phases of a real clip (CLIP.phases.json)")
    p.add_argument("--points", type=Path, help="with --annotations: annotated points (CLIP.points.json)")
    p.add_argument("--frame-map", type=Path, help="with --annotations: the ingested bag (or its "
                   "frame_map.json) when DIR has no frame_map.json")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--min-coverage", type=float, default=MIN_COVERAGE, metavar="F",
                   help=f"fail when a *_coverage metric is below F (default {MIN_COVERAGE})")
    p.add_argument("--bound", action="append", default=[], type=parse_bound, metavar="KEY<=V",
                   help="fail when metric KEY is above V (KEY>=V: below V); repeatable")


def run(args: argparse.Namespace) -> int:
    metrics: dict[str, float | None]
    try:
        if args.annotations is not None:
            raw = evaluate_run(args.run, args.annotations, args.points, args.frame_map)
            metrics = {k: (v if math.isfinite(v) else None) for k, v in raw.items()}
        else:
            if args.points is not None or args.frame_map is not None:
                return fail("--points and --frame-map go with --annotations")
            metrics = evaluate(RunData(args.run), TruthData(args.truth))
    except (BagError, EvaluationError, AnnotationError) as exc:
        return fail(str(exc))
    if not metrics:
        return fail(f"nothing to compare: {args.truth} holds no ground truth that the evaluators use "
                    "(/ground_truth/* topics of golf-swing synth)")
    if args.json:
        print(json.dumps(metrics, sort_keys=True))
    else:
        for k in sorted(metrics):
            print(f"{k}: {metrics[k]}")
    low = low_coverage(metrics, args.min_coverage)
    if low:
        return fail(f"coverage below {args.min_coverage}: " + ", ".join(f"{k} = {v}" for k, v in low.items()))
    missed = bound_failures(metrics, args.bound)
    return fail("bounds missed: " + ", ".join(missed)) if missed else 0
