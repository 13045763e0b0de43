"""Compare a run (golf-swing track output) with a ground-truth bag; print flat metrics.

Every evaluator in golf_tracking.evaluation.EVALUATORS contributes its keys; --json prints one JSON
object on stdout, otherwise one "key: value" line per metric. The exit code is 1 when a ``*_coverage``
metric (frames, joints or events of the truth the run has an estimate for) is below --min-coverage, or
a metric misses a --bound (e.g. ``--bound club_angle_err_deg_median<=3``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from golf_tracking.bagio import BagError
from golf_tracking.commands.errors import fail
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
    p.add_argument("--truth", type=Path, required=True, help="ground-truth bag")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--min-coverage", type=float, default=MIN_COVERAGE, metavar="F",
                   help=f"fail when a *_coverage metric is below F (default {MIN_COVERAGE})")
    p.add_argument("--bound", action="append", default=[], type=parse_bound, metavar="KEY<=V",
                   help="fail when metric KEY is above V (KEY>=V: below V); repeatable")


def run(args: argparse.Namespace) -> int:
    try:
        run_data = RunData(args.run)
        truth = TruthData(args.truth)
        metrics = evaluate(run_data, truth)
    except (BagError, EvaluationError) as exc:
        return fail(str(exc))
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
