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

from golf_tracking.commands import fail

DEFAULT_MOCAP = Path(__file__).resolve().parents[1] / "data" / "cmu_golf" / "64_08.bvh"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mocap", type=Path, default=DEFAULT_MOCAP, help="mocap swing to render (BVH/C3D)")
    parser.add_argument("--view", default="face-on", help="face-on, down-the-line or an azimuth (deg)")
    parser.add_argument("--size", default="640x480", help="image size WxH (default 640x480)")
    parser.add_argument("--fps", type=float, default=30.0, help="video rate, Hz")
    parser.add_argument("--repeat", type=int, default=2, help="fits of the whole swing (best is reported)")
    parser.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    from golf_tracking.core import metrics3d as m3
    from golf_tracking.core.motion_fit import (
        FitConfig,
        FrameInput,
        MotionFitter,
        default_poser,
        default_table,
    )
    from golf_tracking.core.skeleton import JOINT_INDEX
    from golf_tracking.core.synth import SynthConfig, Synthesizer, parse_size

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
    best: dict[str, float] | None = None
    for _ in range(args.repeat):
        fitter = MotionFitter(poser, syn.nominal_camera, table, config)
        cpu, wall, nfev, preds = [], [], 0, []
        c_all, w_all = time.process_time(), time.perf_counter()
        for fin in inputs:
            c0, w0 = time.process_time(), time.perf_counter()
            r = fitter.process(fin)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
            nfev += r.nfev
            preds.append(r.joints)
        c_all, w_all = time.process_time() - c_all, time.perf_counter() - w_all
        n = len(inputs)
        res = {
            "cpu_ms": 1000 * c_all / n,
            "wall_ms": 1000 * w_all / n,
            "init_ms": 1000 * cpu[0],
            "steady_median_ms": 1000 * float(np.median(cpu[1:])) if n > 1 else float("nan"),
            "steady_p95_ms": 1000 * float(np.percentile(cpu[1:], 95)) if n > 1 else float("nan"),
            "nfev": nfev / n,
            "mpjpe_mm": 1000 * m3.mpjpe(np.array(preds), np.array([f.joints_cam for f in frames])),
        }
        if best is None or res["cpu_ms"] < best["cpu_ms"]:
            best = res
    assert best is not None
    print(
        f"motion optimizer, {w}x{h}, {len(frames)} frames of {args.mocap.name} ({args.view}), "
        f"window {config.window}, {config.silhouette_samples} silhouette samples, "
        f"{config.matching.max_points} correspondences, max_nfev {config.solver.max_nfev}; best of {args.repeat}"
    )
    print(
        f"  amortised: {best['cpu_ms']:.1f} ms/frame CPU, {best['wall_ms']:.1f} ms/frame wall "
        f"(target <= 30 ms)"
    )
    print(
        f"  steady state: median {best['steady_median_ms']:.1f} ms, p95 {best['steady_p95_ms']:.1f} ms; "
        f"initialisation {best['init_ms']:.0f} ms"
    )
    print(
        f"  residual evaluations per frame (incl. Jacobians' batches as one): {best['nfev']:.1f}; "
        f"MPJPE {best['mpjpe_mm']:.1f} mm (sanity check, model swing)"
    )
    return 0
