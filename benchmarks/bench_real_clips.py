"""The suite on real golf clips with hand annotations: ingest, track, evaluate, one table.

For every ``CLIP.mp4`` in DIR (default ../shared/real_clips beside the checkout) with a
``CLIP.phases.json`` (and optionally ``CLIP.points.json``): ``golf-swing ingest`` (black bars cropped,
longer side scaled to at most --max-side px), the ``golf-swing track`` graph on that bag (real clips
come without a plate: by default the real-video graph, :func:`golf_tracking.graph.video_graph`, learned
segmentation and body landmarks;
with ``--learn median|mog2`` the plain graph with the foreground node learning its background,
``learn:=<--learn>``), ``swing.json``, then
``golf-swing eval --annotations`` (pixels mapped back to the original frame through the frame map).

With --landmarks, each clip is also run through the new learned parts alone, frame by frame on the
ingested bag's images: PersonSegmenter -> LandmarkTracker, the head (eyes and ears) and the grip
(``hands_point``) as the estimates and the top of the backswing from the grip's path
(``top_from_hands``), evaluated the same way (row ``<clip> [landmarks]``; the other events are left to
the club tracker).

Prints one row per clip: frames, processed size, tracking s, |phase error| per event (frames; ``-`` =
not detected), the fraction of events within their tolerance, mean head / hands error over the
annotated frames where the run has an estimate (px of the original frame; n = estimated / annotated),
the fraction of points within tolerance (a missing estimate is a miss).

    python benchmarks/bench_real_clips.py [DIR] [--max-side 640] [--learn none] [--in-process]
                                          [--landmarks] [--keep OUT] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.image import image_to_array
from golf_tracking import swing_json
from golf_tracking.bagio import BagReader
from golf_tracking.commands.ingest import ingest
from golf_tracking.core.landmarks.cues import top_from_hands
from golf_tracking.core.landmarks.mapping import hands_point, joints_2d
from golf_tracking.core.landmarks.tracker import LandmarkTracker
from golf_tracking.core.segmentation.learned import PersonSegmenter
from golf_tracking.evaluation.annotations import (
    PHASE_EVENTS,
    evaluate_annotations,
    evaluate_run,
    load_frame_map,
    load_phases,
    load_points,
)
from golf_tracking.graph import GRAPH_NODES, GraphNode, video_graph
from golf_tracking.pipeline import PipelineError, run_graph

DEFAULT_DIR = Path(__file__).resolve().parents[2] / "shared" / "real_clips"  # ../shared beside the checkout
FOREGROUND_MODULE = "golf_tracking.nodes.foreground_masking"


def graph(learn: str) -> list[GraphNode]:
    """The real-video graph (``learn`` none), or the plain graph with the foreground node learning its
    background (``learn`` parameter)."""
    if learn == "none":
        return video_graph()
    return [dataclasses.replace(n, params=n.params + (("learn", learn),)) if n.module == FOREGROUND_MODULE
            else n for n in GRAPH_NODES]


def clips(directory: Path) -> list[Path]:
    """Videos of ``directory`` that have a phases annotation, sorted by name."""
    return sorted(p for p in directory.glob("*.mp4") if p.with_suffix(".phases.json").is_file())


def run_clip(video: Path, work: Path, max_side: int, learn: str, processes: bool = True
             ) -> dict[str, float]:
    """Ingest, track and evaluate one clip; flat metrics plus frames / width / height / seconds."""
    cap = cv2.VideoCapture(str(video))
    w, h = cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)
    cap.release()
    scale = min(1.0, max_side / max(w, h)) if w > 0 and h > 0 else 1.0
    bag, out = work / "bag", work / "run"
    info = ingest(video, bag, scale=scale)
    t0 = time.perf_counter()
    failed = ""
    try:
        res = run_graph(bag, out, processes, nodes=graph(learn), progress=False)
        swing_json.write(res.result_bag, out / "swing.json", str(video), swing_json.input_stamps(bag))
    except PipelineError as exc:
        failed = str(exc)
        if exc.result_bag is not None and (exc.result_bag / "metadata.yaml").is_file():
            swing_json.write(exc.result_bag, out / "swing.json", str(video), swing_json.input_stamps(bag))
    except Exception as exc:  # a node raising in the in-process graph: measured as a failed run
        failed = f"{type(exc).__name__}: {exc}"
    if failed:
        print(f"{video.name}: {failed.splitlines()[0]}", file=sys.stderr)
    seconds = time.perf_counter() - t0
    base = {"frames": info["frames"], "width": info["width"], "height": info["height"], "seconds": seconds,
            "failed": float(bool(failed))}
    if not (out / "swing.json").is_file():
        return base
    points = video.with_suffix(".points.json")
    metrics = evaluate_run(out, video.with_suffix(".phases.json"),
                           points if points.is_file() else None, frame_map=bag)
    return {**base, **metrics}


def landmark_clip(video: Path, bag: Path) -> dict[str, float]:
    """The learned parts alone on an ingested clip (see the module docstring); flat metrics."""
    seg, tracker = PersonSegmenter(), LandmarkTracker()
    rows: list[dict[str, object]] = []
    grip: list[list[float]] = []
    t0 = time.perf_counter()
    with BagReader(bag) as reader:
        for i, (_, msg) in enumerate(reader.read(contract.IMAGE.name)):
            frame = np.asarray(image_to_array(msg), dtype=np.uint8)
            pose = tracker.update(frame, seg.segment(frame).mask)
            row: dict[str, object] = {"frame": i, "hands_px": None, "joints_px": {}}
            if pose.tracked and pose.landmarks is not None:
                hands, _ = hands_point(pose.landmarks)
                head, _ = joints_2d(pose.landmarks, ["head"])
                row = {"frame": i, "hands_px": hands.tolist(), "joints_px": {"head": head[0].tolist()}}
                grip.append(hands.tolist())
            else:
                grip.append([math.nan, math.nan])
            rows.append(row)
    seconds = time.perf_counter() - t0
    phases = {"top": {"frame": top_from_hands(np.asarray(grip))}} if np.isfinite(grip).any() else {}
    points = video.with_suffix(".points.json")
    metrics = evaluate_annotations({"phases": phases, "per_frame": rows},
                                   load_phases(video.with_suffix(".phases.json")),
                                   load_points(points) if points.is_file() else None, load_frame_map(bag))
    return {"frames": float(len(rows)), "seconds": seconds, **metrics}


def _points(m: dict[str, float], prefix: str) -> str:
    """Mean error of the estimated points with this key prefix and how many were estimated."""
    v = np.array([x for k, x in m.items() if k.startswith(prefix)], dtype=np.float64)
    ok = np.isfinite(v)
    return f"{_fmt(float(v[ok].mean()) if ok.any() else math.nan)} ({ok.sum()}/{v.size})"


def _fmt(v: float | None, spec: str = ".0f") -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def table(results: dict[str, dict[str, float]]) -> str:
    head = (f"{'clip':38s} {'frames':>6s} {'size':>9s} {'s':>6s} "
            + " ".join(f"{e[:4]:>4s}" for e in PHASE_EVENTS)
            + f" {'ph_tol':>6s} {'head_px (n)':>11s} {'hands_px (n)':>12s} {'pt_tol':>6s}")
    rows = [head]
    for name, m in results.items():
        size = f"{m['width']:.0f}x{m['height']:.0f}" if "width" in m else ""
        rows.append(f"{name:38s} {m['frames']:6.0f} {size:>9s} {m['seconds']:6.1f} "
                    + " ".join(f"{_fmt(m.get(f'phase_err_frames_{e}')):>4s}" for e in PHASE_EVENTS)
                    + f" {_fmt(m.get('phases_within_tol'), '.2f'):>6s}"
                    f" {_points(m, 'head_err_px_'):>11s} {_points(m, 'hands_err_px_'):>12s}"
                    f" {_fmt(m.get('points_within_tol'), '.2f'):>6s}"
                    + ("  (run failed; partial result)" if m.get("failed") else ""))
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, nargs="?", default=DEFAULT_DIR, help="folder of clips + annotations")
    ap.add_argument("--max-side", type=int, default=640, help="scale the longer side to at most this, px")
    ap.add_argument("--learn", default="none", help="none (the real-video graph: learned segmentation "
                    "and landmarks) | median | mog2 (the plain graph learning the background)")
    ap.add_argument("--in-process", action="store_true",
                    help="one process for the whole graph (default: one per node, so a node that fails "
                    "leaves a partial result instead of stopping the run)")
    ap.add_argument("--landmarks", action="store_true",
                    help="also run the learned segmentation + landmarks alone on each clip")
    ap.add_argument("--keep", type=Path, help="keep bags and runs under this folder (default: temporary)")
    ap.add_argument("--json", action="store_true", help="print one JSON object {clip: metrics}")
    args = ap.parse_args()
    found = clips(args.dir)
    if not found:
        raise SystemExit(f"no annotated clips (CLIP.mp4 + CLIP.phases.json) in {args.dir}")
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-real-") as tmp:
        root = args.keep if args.keep is not None else Path(tmp)
        for video in found:
            results[video.stem] = run_clip(video, root / video.stem, args.max_side, args.learn,
                                           not args.in_process)
            if args.landmarks:
                results[f"{video.stem} [landmarks]"] = landmark_clip(video, root / video.stem / "bag")
    if args.json:
        print(json.dumps({k: {n: (v if math.isfinite(v) else None) for n, v in m.items()}
                          for k, m in results.items()}, sort_keys=True))
    else:
        print(table(results))


if __name__ == "__main__":
    main()
