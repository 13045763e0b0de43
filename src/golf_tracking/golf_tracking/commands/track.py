"""Track a swing: run the node graph on a bag or video; write DIR/result/, DIR/swing.json, DIR/report.html.

INPUT is a rosbag2 bag (directory, .mcap or .db3) or a video file (ingested to a temporary bag
first, with the ingest options, which a bag input refuses). The graph is bag_player -> the nodes in
golf_tracking.graph -> bag_recorder over real ROS topics: in one process on one executor by default,
or in two process groups with --processes. Offline runs are lossless and deterministic.

Faults (docs/RELIABILITY.md): an input the graph cannot run on is refused at start (exit 1); bad frames
are skipped and repaired stamps sorted, with warnings, both listed in swing.json's "faults". DIR/result
and DIR/swing.json are replaced only by a run that succeeded. A failed run (exit 1) or an interrupted
one (SIGINT / SIGTERM, exit 130) keeps what it computed, with a swing.json marked "partial" -- in
DIR/result and DIR/swing.json when DIR held no result, else in DIR/result.partial and
DIR/swing.partial.json beside the good one.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

from golf_tracking import swing_json
from golf_tracking.bagio import BagError
from golf_tracking.commands.errors import fail
from golf_tracking.commands.ingest import IngestError, add_video_options, ingest
from golf_tracking.commands.real_video import (
    add_track_options,
    check_height,
    copy_frame_map,
    graph_for,
    no_golfer_frames,
)
from golf_tracking.graph import GRAPH_NODES, with_choice
from golf_tracking.nodes.base import EXECUTORS
from golf_tracking.pipeline import RESULT_DIR, PipelineError, run_graph
from golf_tracking.report.run import ReportError
from golf_tracking.report.swing_report import ReportFiles, write_report

# (key, label, format) of the swing metrics shown on the console; swing.json has them all.
_SHOWN = (
    ("tempo_ratio", "tempo", "{:.2f}"),
    ("backswing_s", "backswing", "{:.2f} s"),
    ("downswing_s", "downswing", "{:.2f} s"),
    ("hand_speed_peak_mps", "peak hand speed", "{:.1f} m/s"),
    ("shoulder_turn_top_deg", "shoulder turn", "{:.0f} deg"),
    ("hip_turn_top_deg", "hip turn", "{:.0f} deg"),
    ("x_factor_top_deg", "X-factor", "{:.0f} deg"),
)


def _metrics_line(metrics: dict[str, float | None]) -> str:
    shown = [f"{label} {fmt.format(metrics[k])}" for k, label, fmt in _SHOWN if metrics.get(k) is not None]
    return ", ".join(shown) or "none (no 3-D fit or no phases)"

def _report(out: Path, bag: Path, handedness: str | None = None) -> ReportFiles | None:
    """DIR/report.html and the overlay video (lead side by the run's handedness); a report that cannot
    be drawn is a warning, the tracking result stands."""
    try:
        return write_report(out, bag, handedness=handedness or "right")
    except (ReportError, BagError, OSError) as exc:
        print(f"golf-swing: warning: no report: {exc}", file=sys.stderr)
        return None



def is_bag(path: Path) -> bool:
    return (path.is_dir() and (path / "metadata.yaml").is_file()) or path.suffix in (".mcap", ".db3")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, help="input bag directory or video file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--processes", action="store_true",
                   help="run the nodes in two processes (node_group.PROCESS_GROUPS) instead of one")
    p.add_argument("--executor", choices=EXECUTORS, default="single",
                   help="in-process executor: single (default) or events (rclpy's experimental "
                   "EventsExecutor: faster for replay and recording alone, but it stalls the full "
                   "tracking graph in rclpy 7.1.6; docs/BENCHMARKS.md)")
    p.add_argument("--record-images", action="store_true",
                   help="copy the input images into the result bag too")
    p.add_argument("--no-progress", action="store_true", help="no progress line")
    p.add_argument("--no-report", action="store_true", help="no DIR/report.html and overlay video")
    p.add_argument("--timeout", type=float, default=1800.0, help="give up after this many s")
    p.add_argument("--idle-timeout", type=float, default=20.0,
                   help="frames still missing after this many s without any message are lost")
    p.add_argument("--handedness", choices=("auto", "right", "left"), default="auto",
                   help="the golfer's handedness: auto (default: the motion model, captured or mirrored, "
                   "that explains the key postures better) or right / left")
    p.add_argument("--stroke", choices=("auto", "swing", "putt"), default="auto",
                   help="the stroke: auto (default: from the hands' rise and the models' costs), swing "
                   "(full-swing model and phase rules) or putt")
    g = p.add_argument_group("video input (ingest options)")
    add_video_options(g)  # type: ignore[arg-type]  # a group takes the same add_argument calls
    add_track_options(g)  # type: ignore[arg-type]  # the same
    # --storage (an ingest option) also selects the result bag's storage.


#: (option, attribute, default) of the ingest options: they apply to a video input only.
_VIDEO_ONLY = (("--fps", "fps", None), ("--focal", "focal", None), ("--background", "background", None),
               ("--scale", "scale", 1.0), ("--max-frames", "max_frames", 0), ("--t0", "t0", 1.0),
               ("--letterbox", "letterbox", "auto"))


def check_options(args: argparse.Namespace, bag_input: bool) -> str:
    """Why the options cannot be used as given ("" = they can)."""
    if bag_input:
        given = [opt for opt, attr, default in _VIDEO_ONLY if getattr(args, attr, default) != default]
        if given:
            return (f"{', '.join(given)} appl{'ies' if len(given) == 1 else 'y'} to a video input only; "
                    f"{args.input} is a bag")
    for opt, value in (("--timeout", args.timeout), ("--idle-timeout", args.idle_timeout)):
        if not (math.isfinite(value) and value > 0):
            return f"{opt} must be a positive number of seconds, got {value}"
    if args.out.exists() and not args.out.is_dir():
        return f"--out {args.out} is a file; it must name a directory"
    return ""


def _summarise(exc: PipelineError, args: argparse.Namespace, src: Path, bag: Path) -> None:
    """Write the partial result's swing.json (swing.partial.json beside a good result)."""
    if exc.result_bag is None or not (exc.result_bag / "metadata.yaml").is_file():
        return
    name = "swing.json" if exc.result_bag.name == RESULT_DIR else "swing.partial.json"
    faults = exc.input_report.faults() if exc.input_report is not None else None
    try:
        swing_json.write(exc.result_bag, args.out / name, str(src), _stamps(bag, exc),
                         partial=str(exc), faults=faults)
    except (BagError, OSError) as err:
        print(f"golf-swing: no partial summary: {err}", file=sys.stderr)
        return
    print(f"partial summary: {args.out / name}", file=sys.stderr)


def _stamps(bag: Path, exc: Any = None) -> list[int]:
    report = getattr(exc, "input_report", None)
    stamps = swing_json.input_stamps(bag)
    return sorted(set(stamps)) if report is not None and report.needs_repair else stamps


def run(args: argparse.Namespace) -> int:
    src: Path = args.input
    if not src.exists():
        return fail(f"input {src} does not exist")
    problem = check_options(args, is_bag(src))
    if problem:
        return fail(problem, 2)
    bad_height = check_height(args.height)
    if bad_height:
        return fail(bad_height, 2)
    with tempfile.TemporaryDirectory(prefix="golf-swing-") as tmp:
        bag = src
        if not is_bag(src):
            if src.is_dir():
                return fail(f"input {src} is a directory but not a rosbag2 bag (no metadata.yaml)")
            bag = Path(tmp) / "input"
            try:
                info = ingest(src, bag, fps=args.fps, focal=args.focal, background=args.background,
                              scale=args.scale, max_frames=args.max_frames, t0=args.t0,
                              letterbox=args.letterbox, golfer_height=args.height)
            except (IngestError, BagError) as exc:
                return fail(str(exc))
            print(f"ingested {src}: {info['frames']} frames at {info['fps']:.3f} fps",
                  file=sys.stderr)
        try:
            # the nodes' defaults are auto: only a given handedness or stroke changes the rows
            given = (args.handedness, args.stroke) != ("auto", "auto")
            rows = with_choice(GRAPH_NODES, args.handedness, args.stroke) if given else GRAPH_NODES
            graph, path = graph_for(bag, args.height, rows)
            graph = rows if graph is None and given else graph
            print(f"graph: {path}", file=sys.stderr)
            copy_frame_map(bag, args.out)
            res = run_graph(bag, args.out, args.processes, nodes=graph, executor=args.executor,
                            storage=args.storage, progress=not args.no_progress,
                            record_images=args.record_images, timeout_s=args.timeout,
                            idle_timeout_s=args.idle_timeout)
            faults = res.input_report.faults() if res.input_report is not None else None
            data = swing_json.write(res.result_bag, args.out / "swing.json", str(src),
                                    _stamps(bag, res), faults=faults)
            (args.out / "swing.partial.json").unlink(missing_ok=True)  # its result.partial is gone too
            # while a temporary bag exists
            report = None if args.no_report else _report(args.out, bag, data["handedness"])
        except PipelineError as exc:
            # Keep what was computed: summarise the partial result, then report the failure.
            _summarise(exc, args, src, bag)
            if exc.interrupted:
                print(f"golf-swing: {exc}", file=sys.stderr)
                return 130
            return fail(str(exc))
        except BagError as exc:
            return fail(str(exc))
    nodes = ", ".join(n.cls for n in (GRAPH_NODES if graph is None else graph)) or "none (replay only)"
    recorded = {t: c for t, c in sorted(res.counts.items()) if c}
    stream = f", {res.stream_fps:.1f} frames/s after start-up" if res.stream_fps else ""
    print(f"tracked {data['frames']} frames ({data['fps']:.2f} fps video) in {res.seconds:.2f} s "
          f"= {res.fps:.1f} frames/s{stream} [{res.mode}]")
    print(f"graph nodes: {nodes}")
    phases = {p: v["frame"] for p, v in data["phases"].items()}
    print(f"stroke: {data['stroke'] or 'unknown'}, {data['handedness'] or 'unknown'}-handed"
          + (" (as given)" if data["choice"] and data["choice"]["forced"] else ""))
    print(f"phases (frame): {phases or 'none detected'}")
    unseen = no_golfer_frames(data)
    if unseen:
        print(f"golf-swing: warning: no golfer found in {unseen} of {data['frames']} frames "
              "(flagged no_golfer in swing.json)", file=sys.stderr)
    invalid = data.get("faults", {}).get("invalid_frames", {})
    if invalid:
        print("golf-swing: warning: frames answered invalid (swing.json faults.invalid_frames): " +
              ", ".join(f"{n} {row['count']}" for n, row in invalid.items()), file=sys.stderr)
    print(f"metrics: {_metrics_line(data['metrics'])}")
    print("result bag " + str(res.result_bag) + ": " +
          ", ".join(f"{t} x{c}" for t, c in recorded.items()))
    print(f"summary: {args.out / 'swing.json'}")
    if report is not None:
        video = f", overlay: {report.overlay} ({report.codec})" if report.overlay else ""
        print(f"report: {report.html}{video}")
    return 0
