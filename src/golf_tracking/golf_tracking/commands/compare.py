"""Compare two runs: DIR/compare.html with both swings time-aligned on the key postures, side by side.

RUN_A and RUN_B are golf-swing track output directories; B is mapped onto A's frames by the key postures
both runs detected. The page shows both runs' key postures, their turn / hand-speed / head / pelvis
curves on one time axis and every metric of A and B with the difference B - A.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from golf_tracking.bagio import BagError
from golf_tracking.commands.errors import fail
from golf_tracking.core.metrics.kinematics import HANDEDNESS
from golf_tracking.report.compare import write_compare
from golf_tracking.report.run import ReportError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_a", type=Path, help="first run (golf-swing track output directory)")
    p.add_argument("run_b", type=Path, help="second run")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--handedness", choices=HANDEDNESS, default="right", help="the golfers' handedness")


def run(args: argparse.Namespace) -> int:
    try:
        path = write_compare(args.run_a, args.run_b, args.out, handedness=args.handedness)
    except (ReportError, BagError) as exc:
        return fail(str(exc))
    print(f"comparison: {path}")
    return 0
