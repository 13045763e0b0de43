"""Foreground masks, club tracking and swing phases on synthetic swings.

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
                                    [--swings 64_08 64_04 ...] [--speed native real] [--seed 0 1 2]
                                    [--json] [--dump FILE]

``--speed real`` adds rows with every swing re-timed to tour speed (:data:`SPEEDS`: tempo 3, downswing
0.28 s: 8-9 frames from top to impact at 30 fps), the same poses and the default 1/250 s shutter.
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
from golf_tracking.core.synth.synthesis import SWING_SPEEDS, SynthConfig, Synthesizer

DATA = Path(__file__).resolve().parents[1] / "src/golf_tracking/golf_tracking/data/cmu_golf"
SWINGS = {
    "64_08": DATA / "64_08.bvh",
    "64_04": DATA / "variant_rig/64_04.bvh",
    "64_05": DATA / "variant_rig/64_05.bvh",
    "64_07": DATA / "variant_rig/64_07.bvh",
}
SPEEDS = SWING_SPEEDS  # native, real (tour tempo 3, downswing 0.28 s)


def run_case(
    mocap: Path, view: str, fps: float, width: int, height: int, seed: int, dump: list[dict] | None = None,
    speed: str = "native",
) -> dict[str, float]:
    cfg = SynthConfig(view=view, fps=fps, width=width, height=height, seed=seed, **SPEEDS[speed])
    syn = Synthesizer(mocap, cfg)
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
    ang, hand, swing_hand = [], [], []
    top, finish = syn.phase_frames.get("top", 0), syn.phase_frames.get("finish", n)
    for e in estimates:
        if not e.valid:
            continue
        g = truth_club[e.index]
        ga = math.atan2(g[1, 1] - g[0, 1], g[1, 0] - g[0, 0])
        ang.append(abs(math.degrees((e.angle - ga + math.pi) % (2 * math.pi) - math.pi)))
        hand.append(float(np.linalg.norm(e.hands - g[0])))
        if top <= e.index <= finish:  # the fast part: top -> impact -> finish
            swing_hand.append(hand[-1])
    detected = {ev.phase: ev.index for ev in events}
    if dump is not None:  # the tracker's output, to replay the phase detector alone (--replay)
        dump.append(
            {
                "case": f"{mocap.stem} {view} {fps:.0f} {speed} s{seed}",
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
        "hands_err_px_median_top_finish": float(np.median(swing_hand)) if swing_hand else float("nan"),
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
    ap.add_argument("--seed", type=int, nargs="+", default=[0], help="scene seeds (one row each)")
    ap.add_argument("--speed", nargs="+", default=["native"], choices=list(SPEEDS),
                    help="swing speeds (rows side by side): native, real (tour tempo 3, downswing 0.28 s)")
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
    cases = [(sw, view, fps, sp, sd) for sw in a.swings for view in a.views for fps in a.fps
             for sp in a.speed for sd in a.seed]
    for sw, view, fps, speed, seed in cases:
        r = run_case(SWINGS[sw], view, fps, w, h, seed, dump if a.dump else None, speed)
        r.update(swing=sw, view=view, fps=fps, speed=speed, seed=seed)  # type: ignore[arg-type]
        rows.append(r)
        if not a.json:
            ph = " ".join(f"{r[f'phase_err_frames_{p}']:.0f}" for p in PHASES)
            print(
                f"{sw} {view:13s} {fps:3.0f}fps {speed:6s} s{seed} IoU {r['mask_iou_median']:.3f} "
                f"({r['mask_ms']:.1f} ms)  angle {r['club_angle_err_deg_median']:.2f} deg "
                f"(p90 {r['club_angle_err_deg_p90']:.1f})  hands {r['hands_err_px_median']:.1f} px "
                f"(top-finish {r['hands_err_px_median_top_finish']:.1f})  "
                f"cov {r['club_coverage']:.2f} (missing {r['club_missing_frames']})  phases a/t/i/f {ph}  "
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
        "hands_err_px_median_top_finish",
        "club_coverage",
        "club_ms",
        "club_cpu_ms",
    ] + [f"phase_err_frames_{p}" for p in PHASES]
    by_speed = {}
    for speed in a.speed:
        sel = [r for r in rows if r["speed"] == speed]
        summary: dict[str, float] = {}
        for k in keys:
            v = np.array([r[k] for r in sel], dtype=np.float64)
            worst = -np.inf if k in ("mask_iou_median", "club_coverage") else np.inf  # for higher-is-better
            summary[k] = float(np.median(np.where(np.isnan(v), worst, v)))  # a failed case is a worst case
            if np.isnan(v).any():
                summary[f"{k}_failed_cases"] = float(np.isnan(v).sum())
        for fps in (30.0, 60.0):
            for p in PHASES:
                errs = [r[f"phase_err_frames_{p}"] for r in sel if r["fps"] == fps]
                summary[f"phase_within_1_frame_{fps:.0f}fps_{p}"] = (
                    float(np.mean([e <= 1 for e in errs])) if errs else float("nan")
                )
        hands = np.array([r["hands_err_px_median"] for r in sel], dtype=np.float64)
        summary["hands_err_px_median_worst"] = float(np.max(np.where(np.isnan(hands), np.inf, hands)))
        by_speed[speed] = summary
    if a.json:
        print(json.dumps({"cases": rows, "median": by_speed[a.speed[0]], "by_speed": by_speed}, indent=1))
    else:
        for speed, summary in by_speed.items():
            print(f"median over {speed}-speed cases: "
                  + ", ".join(f"{k} {v:.3g}" for k, v in summary.items()))


if __name__ == "__main__":
    main()
