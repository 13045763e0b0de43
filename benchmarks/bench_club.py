"""Foreground masks, club tracking and swing phases on synthetic swings (issue 4's targets).

Renders every full swing shipped in the package (CMU subject 64) face-on and down-the-line at 30 and
60 fps (default 640x480) with the package's synthesizer, in memory, then runs the same core code the
nodes run, frame by frame and causally (ForegroundModel -> ClubTracker with its look-ahead ->
PhaseDetector), and prints per-case and overall figures:

    mask IoU median, ms/frame (mask), shaft angle error median (deg), hands error median (px),
    coverage, phase errors (frames) and ms/frame (club)

Targets: IoU >= 0.90, mask < 5 ms, angle <= 3 deg, hands <= 6 px at 640x480, phases within 1 frame at
30 fps, coverage > 95 %. The errors are over the frames with an estimate, so each case prints its
coverage and missing frames too; in the median over cases a case without a figure (no estimate at all,
a phase not detected) counts as the worst case (+inf), and ``<metric>_failed_cases`` counts them.

    python benchmarks/bench_club.py [--size 640x480] [--fps 30 60] [--views face-on down-the-line]
                                    [--swings 64_08 64_04 ...] [--json] [--dump FILE]
    python benchmarks/bench_club.py --replay FILE   # phases only, on a --dump file's estimates
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from golf_tracking.core.club.phases import PHASES, PhaseDetector
from golf_tracking.core.club.tracker import ClubTracker
from golf_tracking.core.segmentation.foreground import ForegroundModel, mask_iou
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

DATA = Path(__file__).resolve().parents[1] / "src/golf_tracking/golf_tracking/data/cmu_golf"
SWINGS = {
    "64_08": DATA / "64_08.bvh",
    "64_04": DATA / "variant_rig/64_04.bvh",
    "64_05": DATA / "variant_rig/64_05.bvh",
    "64_07": DATA / "variant_rig/64_07.bvh",
}


def run_case(
    mocap: Path, view: str, fps: float, width: int, height: int, seed: int, dump: list[dict] | None = None
) -> dict[str, float]:
    syn = Synthesizer(mocap, SynthConfig(view=view, fps=fps, width=width, height=height, seed=seed))
    bg = syn.background
    fg = ForegroundModel(background=bg)
    tracker = ClubTracker()
    phases = PhaseDetector(fps, height)
    truth_club: dict[int, np.ndarray] = {}
    ious: list[float] = []
    t_mask = t_club = c_club = 0.0
    estimates = []
    events = []
    for fr in syn.frames():
        t0 = time.perf_counter()
        mask = fg.apply(fr.image)
        t1 = time.perf_counter()
        c1 = time.process_time()
        out = tracker.push(fr.index, fr.stamp_ns, fr.image, mask, bg)
        for e in out:
            events += phases.update(e.index, e.stamp_ns, e.hands, e.angle)
        t2 = time.perf_counter()
        c_club += time.process_time() - c1
        t_mask += t1 - t0
        t_club += t2 - t1
        ious.append(mask_iou(mask, fr.mask))
        truth_club[fr.index] = fr.club_px
        estimates += out
    t0 = time.perf_counter()
    rest = tracker.flush()
    for e in rest:
        events += phases.update(e.index, e.stamp_ns, e.hands, e.angle)
    events += phases.finish_stream()
    t_club += time.perf_counter() - t0
    estimates += rest
    n = len(truth_club)
    ang, hand = [], []
    for e in estimates:
        if not e.valid:
            continue
        g = truth_club[e.index]
        ga = math.atan2(g[1, 1] - g[0, 1], g[1, 0] - g[0, 0])
        ang.append(abs(math.degrees((e.angle - ga + math.pi) % (2 * math.pi) - math.pi)))
        hand.append(float(np.linalg.norm(e.hands - g[0])))
    detected = {ev.phase: ev.index for ev in events}
    if dump is not None:  # the tracker's output, to replay the phase detector alone (--replay)
        dump.append(
            {
                "case": f"{mocap.stem} {view} {fps:.0f}",
                "fps": fps,
                "height": height,
                "truth": dict(syn.phase_frames),
                "est": [
                    [e.index, e.stamp_ns, *map(float, e.hands), float(e.angle), e.confidence, e.detected]
                    for e in estimates
                ],
            }
        )
    res = {
        "frames": n,
        "mask_iou_median": float(np.median(ious)),
        "mask_ms": 1e3 * t_mask / n,
        "club_angle_err_deg_median": float(np.median(ang)) if ang else float("nan"),
        "club_angle_err_deg_p90": float(np.percentile(ang, 90)) if ang else float("nan"),
        "hands_err_px_median": float(np.median(hand)) if hand else float("nan"),
        "club_coverage": len(ang) / n,
        "club_missing_frames": n - len(ang),
        "club_ms": 1e3 * t_club / n,
        "club_cpu_ms": 1e3 * c_club / n,
    }
    for ph in PHASES:
        true = syn.phase_frames.get(ph)
        res[f"phase_err_frames_{ph}"] = (
            float(abs(detected[ph] - true)) if ph in detected and true is not None else float("nan")
        )
    return res


def replay(path: Path) -> None:
    """Phase detection alone on a ``--dump`` file's club estimates (seconds, no rendering): the
    tracker's output does not depend on the phase detector, so this gives the full run's phase figures."""
    within: dict[str, list[bool]] = {p: [] for p in PHASES}
    for case in json.loads(path.read_text()):
        det = PhaseDetector(case["fps"], case["height"])
        events = []
        for row in case["est"]:
            events += det.update(int(row[0]), int(row[1]), np.array(row[2:4], dtype=np.float64), row[4])
        events += det.finish_stream()
        got = {ev.phase: ev.index for ev in events}
        errs = [abs(got[p] - case["truth"][p]) if p in got and p in case["truth"] else None for p in PHASES]
        print(
            f"{case.get('case', '?'):28s} phases a/t/i/f "
            + " ".join("-" if e is None else str(e) for e in errs)
        )
        if case["fps"] == 30.0:
            for p, e in zip(PHASES, errs, strict=True):
                within[p].append(e is not None and e <= 1)
    print("within 1 frame at 30 fps: " + ", ".join(f"{p} {np.mean(v):.2f}" for p, v in within.items() if v))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--fps", type=float, nargs="+", default=[30.0, 60.0])
    ap.add_argument("--views", nargs="+", default=["face-on", "down-the-line"])
    ap.add_argument("--swings", nargs="+", default=list(SWINGS), choices=list(SWINGS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    ap.add_argument("--dump", type=Path, help="also write every case's club estimates to this JSON file")
    ap.add_argument("--replay", type=Path, help="only re-run the phase detector on a --dump file")
    a = ap.parse_args()
    if a.replay:
        replay(a.replay)
        return
    w, h = (int(v) for v in a.size.lower().split("x"))
    rows = []
    dump: list[dict] = []
    for sw in a.swings:
        for view in a.views:
            for fps in a.fps:
                r = run_case(SWINGS[sw], view, fps, w, h, a.seed, dump if a.dump else None)
                r.update(swing=sw, view=view, fps=fps)  # type: ignore[arg-type]
                rows.append(r)
                if not a.json:
                    ph = " ".join(f"{r[f'phase_err_frames_{p}']:.0f}" for p in PHASES)
                    print(
                        f"{sw} {view:13s} {fps:3.0f}fps  IoU {r['mask_iou_median']:.3f} "
                        f"({r['mask_ms']:.1f} ms)  angle {r['club_angle_err_deg_median']:.2f} deg "
                        f"(p90 {r['club_angle_err_deg_p90']:.1f})  hands {r['hands_err_px_median']:.1f} px  "
                        f"cov {r['club_coverage']:.2f} (missing {r['club_missing_frames']})  "
                        f"phases a/t/i/f {ph}  "
                        f"club {r['club_ms']:.1f} ms "
                        f"(CPU {r['club_cpu_ms']:.1f})",
                        flush=True,
                    )
    if a.dump:
        a.dump.write_text(json.dumps(dump))
    keys = [
        "mask_iou_median",
        "mask_ms",
        "club_angle_err_deg_median",
        "hands_err_px_median",
        "club_coverage",
        "club_ms",
        "club_cpu_ms",
    ] + [f"phase_err_frames_{p}" for p in PHASES]
    summary: dict[str, float] = {}
    for k in keys:
        v = np.array([r[k] for r in rows], dtype=np.float64)
        worst = -np.inf if k in ("mask_iou_median", "club_coverage") else np.inf  # for higher-is-better
        summary[k] = float(np.median(np.where(np.isnan(v), worst, v)))
        if np.isnan(v).any():
            summary[f"{k}_failed_cases"] = float(np.isnan(v).sum())
    for p in PHASES:
        errs = [r[f"phase_err_frames_{p}"] for r in rows if r["fps"] == 30.0]
        summary[f"phase_within_1_frame_30fps_{p}"] = (
            float(np.mean([e <= 1 for e in errs])) if errs else float("nan")
        )
    if a.json:
        print(json.dumps({"cases": rows, "median": summary}, indent=1))
    else:
        print("median over cases: " + ", ".join(f"{k} {v:.3g}" for k, v in summary.items()))


if __name__ == "__main__":
    main()
