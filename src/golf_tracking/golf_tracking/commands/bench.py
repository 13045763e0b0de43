"""Measure the motion optimizer's speed: ms per frame, amortised over a whole synthetic swing.

A swing from the shipped mocap (default CMU 64_08, face-on, 640x480, 30 fps) is rendered in memory, the
observations the optimizer would get from the trackers are made from its ground truth (silhouette,
head / knees / ankles, hands and club head with 2 px noise, mu_init with a small bias), and the fit runs
over every frame with the default settings (the node's defaults). Printed: CPU and wall ms per frame
amortised over the swing (initialisation included), the steady-state median and 95th percentile, the
initialisation alone, residual evaluations per frame, and the fit's MPJPE as a sanity check. Rendering
is not timed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from golf_tracking.commands.errors import fail
from golf_tracking.core.fit import (
    FitConfig,
    FrameInput,
    MotionFitter,
    default_poser,
    default_table,
)
from golf_tracking.core.metrics import pose3d as m3
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, parse_size

DEFAULT_MOCAP = Path(__file__).resolve().parents[1] / "data" / "cmu_golf" / "64_08.bvh"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mocap", type=Path, default=DEFAULT_MOCAP, help="mocap swing to render (BVH/C3D)")
    parser.add_argument("--view", default="face-on", help="face-on, down-the-line or an azimuth (deg)")
    parser.add_argument("--size", default="640x480", help="image size WxH (default 640x480)")
    parser.add_argument("--fps", type=float, default=30.0, help="video rate, Hz")
    parser.add_argument("--repeat", type=int, default=2, help="fits of the whole swing (best is reported)")
    parser.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    if not args.mocap.is_file():
        return fail(f"mocap file {args.mocap} not found")
    if args.repeat < 1:
        return fail("--repeat must be >= 1")
    try:
        w, h = parse_size(args.size)
        syn = Synthesizer(
            args.mocap, SynthConfig(view=args.view, width=w, height=h, fps=args.fps, seed=args.seed)
        )
    except ValueError as exc:
        return fail(str(exc))
    frames = list(syn.frames())
    poser = default_poser()
    table = default_table(poser)
    rng = np.random.default_rng(args.seed)
    inputs = []
    for k, f in enumerate(frames):
        uv = np.full((len(table.names), 2), np.nan)
        for i, name in enumerate(table.names):
            p = (
                f.club_px[0]
                if name == "hands"
                else f.club_px[1]
                if name == "club_head"
                else f.joints_px[JOINT_INDEX[name]]
            )
            uv[i] = p + rng.normal(size=2) * 2.0
        conf = np.isfinite(uv).all(axis=1).astype(float)
        mu = float(np.clip(f.mu + 0.03 * np.sin(np.pi * k / max(len(frames) - 1, 1)), 0, 1))
        inputs.append(FrameInput(f.stamp_ns, f.image, f.mask, uv, conf, f.club_px, mu))
    config = FitConfig()
    n = len(inputs)
    cpu = np.zeros((args.repeat, n))
    wall = np.zeros((args.repeat, n))
    totals = []
    nfev = 0
    preds: list[np.ndarray] = []
    for k in range(args.repeat):
        fitter = MotionFitter(poser, syn.nominal_camera, table, config)
        nfev, preds = 0, []
        c_all, w_all = time.process_time(), time.perf_counter()
        for i, fin in enumerate(inputs):
            c0, w0 = time.process_time(), time.perf_counter()
            r = fitter.process(fin)
            cpu[k, i] = time.process_time() - c0
            wall[k, i] = time.perf_counter() - w0
            nfev += r.nfev
            preds.append(r.joints)
        totals.append((time.process_time() - c_all, time.perf_counter() - w_all))
    # The machine is shared: each frame's best of the repeats is the least disturbed measurement.
    best_cpu = cpu.min(axis=0)
    mpjpe = 1000 * m3.mpjpe(np.array(preds), np.array([f.joints_cam for f in frames]))
    print(
        f"motion optimizer, {w}x{h}, {n} frames of {args.mocap.name} ({args.view}), "
        f"window {config.window}, {config.silhouette_samples} silhouette samples, "
        f"{config.matching.max_points} correspondences, {config.solver.method} with "
        f"{config.solver.max_njev} Jacobian(s) per window; {args.repeat} runs"
    )
    c_mean = 1000 * float(np.mean([t[0] for t in totals])) / n
    w_mean = 1000 * float(np.mean([t[1] for t in totals])) / n
    print(
        f"  amortised over the swing (initialisation included): {1000 * best_cpu.mean():.1f} ms/frame CPU "
        f"(per-frame best of {args.repeat}); mean of runs {c_mean:.1f} ms CPU, {w_mean:.1f} ms wall "
        f"(target <= 30 ms)"
    )
    print(
        f"  steady state (frames 2..): median {1000 * np.median(best_cpu[1:]):.1f} ms, "
        f"p95 {1000 * np.percentile(best_cpu[1:], 95):.1f} ms; initialisation {1000 * best_cpu[0]:.0f} ms"
    )
    print(
        f"  residual evaluations per frame (a Jacobian's batch counts once): {nfev / n:.1f}; "
        f"MPJPE {mpjpe:.1f} mm (sanity check; this swing is in the shipped model)"
    )
    return 0
