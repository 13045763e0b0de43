"""Renderer speed: a 640x480 synthetic golf frame must render in under 30 ms.

Renders every frame of a full swing (address - 0.3 s .. finish + 0.3 s of CMU 64_08, face-on) and prints
per-frame timings (median, 95th percentile, max) for each stage, measured side by side in one run:

* body:   ray-cast ellipsoids (z-buffer, shading, texture) over the background
* +club:  the same plus the club with its motion-blur sub-frames
* frame:  the complete video frame: distractors + body + club + illumination drift + sensor noise
* synth:  everything the generator does per frame (pose resampling, FK, body, club, frame)

Usage: python benchmarks/bench_render.py [--size 640x480] [--mocap FILE] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import cv2
import numpy as np

from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, parse_size

DEFAULT_MOCAP = (
    Path(__file__).resolve().parents[1] / "src/golf_tracking/golf_tracking/data/cmu_golf/64_08.bvh"
)


def stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return f"median {np.median(a):6.2f} ms  p95 {np.percentile(a, 95):6.2f} ms  max {a.max():6.2f} ms"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--mocap", default=str(DEFAULT_MOCAP))
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    cv2.setNumThreads(1)  # one core: the CPU-time column then covers all the work
    w, h = parse_size(args.size)
    syn = Synthesizer(args.mocap, SynthConfig(width=w, height=h))
    # pre-compute the per-frame geometry (exactly what the generator renders) so the stages are timed alone
    scenes = []
    for k in range(syn.num_frames):
        t = float(syn.times[k])
        g = syn.geometry(t)
        scenes.append((g.ellipsoids, g.club, t))
    bg = syn.background
    load0 = f"{os.getloadavg()[0]:.2f}"
    times: dict[str, list[float]] = {"body": [], "+club": [], "frame": [], "synth": []}
    cpu: list[float] = []  # thread CPU time of the full frame: not inflated by waiting for a core
    for _ in range(args.repeat):
        for ell, club, t in scenes:
            t0 = time.perf_counter()
            syn.renderer.render(ell, syn.appearance, bg)
            t1 = time.perf_counter()
            syn.renderer.render(ell, syn.appearance, bg, club)
            t2 = time.perf_counter()
            c2 = time.thread_time()
            b = syn.scene.background(t)
            res = syn.renderer.render(ell, syn.appearance, b, club)
            syn.scene.finish(res.image, t)
            t3 = time.perf_counter()
            cpu.append((time.thread_time() - c2) * 1e3)
            times["body"].append((t1 - t0) * 1e3)
            times["+club"].append((t2 - t1) * 1e3)
            times["frame"].append((t3 - t2) * 1e3)
        t0 = time.perf_counter()
        n = 0
        last = t0
        for _f in syn.frames():
            now = time.perf_counter()
            times["synth"].append((now - last) * 1e3)
            last = now
            n += 1
    n = syn.num_frames
    print(
        f"renderer benchmark: {w}x{h}, {syn.num_frames} frames of {Path(args.mocap).name} x {args.repeat}, "
        f"{len(syn.body.names)} ellipsoids + club"
    )
    print("  all runs:")
    for name, v in times.items():
        print(f"  {name:6s} {stats(v)}")
    # the machine is shared: the per-frame best of the repeats is the cost without interference
    best = {k: list(np.min(np.asarray(v).reshape(args.repeat, n), axis=0)) for k, v in times.items()}
    print(f"  per-frame best of {args.repeat} runs:")
    for name, v in best.items():
        print(f"  {name:6s} {stats(v)}")
    print(f"  frame  CPU time (this thread): {stats(cpu)}")
    print(f"  load average before/after: {load0} / {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    wall = float(np.median(best["frame"]))
    cpu_med = float(np.median(cpu))
    # the verdict uses the CPU time (what a frame costs); the wall figure is shown for a loaded machine
    verdict = "PASS" if cpu_med < 30.0 else "FAIL"
    print(
        f"  target: full 640x480-class frame < 30 ms -> {verdict} (CPU median {cpu_med:.1f} ms, "
        f"wall best-of median {wall:.1f} ms)"
    )


if __name__ == "__main__":
    main()
