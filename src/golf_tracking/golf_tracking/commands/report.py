"""Write DIR/report.html (and the overlay video) for a finished run (golf-swing track output).

The page is self-contained (figures embedded, no network): key postures with the fitted skeleton, club
and 2-D joints, the 3-D swing from above and from the side, the club shaft over the swing, mu_t, body
curves, the metrics table and per-stage confidence. The overlay video is DIR/overlay.mp4 (H.264) where
OpenCV can encode H.264, else DIR/overlay.webm (VP8); images come from the result bag when it recorded
them, else from the input bag (swing.json's source, or --input).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from golf_tracking.bagio import BagError
from golf_tracking.commands.errors import fail
from golf_tracking.core.metrics.kinematics import HANDEDNESS
from golf_tracking.report.run import ReportError
from golf_tracking.report.swing_report import write_report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path, help="output directory of golf-swing track")
    p.add_argument("--input", type=Path, default=None,
                   help="input bag with the images (default: swing.json's source)")
    p.add_argument("--handedness", choices=HANDEDNESS, default="right",
                   help="the golfer's handedness (names the lead side of the curves)")
    p.add_argument("--no-video", action="store_true", help="write the page only")


def run(args: argparse.Namespace) -> int:
    try:
        files = write_report(args.run, args.input, handedness=args.handedness, video=not args.no_video)
    except (ReportError, BagError) as exc:
        return fail(str(exc))
    print(f"report: {files.html}")
    if files.overlay is not None:
        print(f"overlay: {files.overlay} ({files.codec})")
    return 0
