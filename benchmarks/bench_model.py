"""Motion-model benchmarks: FK / pose / body speed (1, 3, 200 frames) and leave-one-out model quality.

Run: python benchmarks/bench_model.py [--ik]   (seconds; --ik adds a fresh IK of the GEARS driver, ~1-2 min)
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from golf_tracking.core.mocap.skeleton import forward_kinematics
from golf_tracking.core.model.body import body_model, club_points, ellipsoids
from golf_tracking.core.model.motion_model import (
    leave_one_out_mpjpe,
    load_default_model,
    load_training_swings,
)


def best_of(fn: Callable[[], object], repeat: int = 7, number: int = 50) -> float:
    """Best mean thread CPU time per call over ``repeat`` runs of ``number`` calls, seconds (CPU time,
    because the machine is shared: wall time includes waiting for a core)."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.thread_time()
        for _ in range(number):
            fn()
        best = min(best, (time.thread_time() - t0) / number)
    return float(best)


def bench_ik() -> None:
    from golf_tracking.core.mocap.c3d import read_c3d
    from golf_tracking.core.mocap.ik import fit_markers
    from golf_tracking.core.paths import data_path

    traj = read_c3d(data_path("gears", "C3D_TA_Driver.c3d"))
    t0, c0 = time.perf_counter(), time.process_time()
    res = fit_markers(traj)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    n = res.clip.num_frames
    print(f"IK GEARS driver: {n} frames at {res.clip.frame_rate:.0f} Hz, {wall:.1f} s wall / {cpu:.1f} s CPU "
          f"({cpu / n * 1e3:.0f} ms CPU per frame incl. calibration); marker RMS {res.rms_mm:.1f} mm, "
          f"per-frame median {np.median(res.per_frame_mm):.1f} / max {res.per_frame_mm.max():.1f} mm")


def main() -> None:
    model = load_default_model("full_swing")
    sk = model.skeleton
    body = body_model(sk)
    club = model.club()
    alpha = model.train_alpha[0, :4]
    print(f"model: {model.kind}, {len(model.sources)} swings, {model.num_components} components, "
          f"N={model.n_samples}, J={sk.num_joints}")
    for f in (1, 3, 200):
        mu = np.linspace(0.1, 0.9, f)
        rp, rr, jr = model.full_pose(alpha, mu)
        t_fk = best_of(partial(forward_kinematics, sk, rp, rr, jr))
        t_pose = best_of(partial(model.full_pose, alpha, mu))
        pos, frames = forward_kinematics(sk, rp, rr, jr)
        t_body = best_of(partial(ellipsoids, body, pos, frames))
        t_body += best_of(partial(club_points, club, pos, mu))
        print(f"frames={f:3d}: FK {t_fk * 1e6:8.1f} us ({t_fk / f * 1e6:6.2f} us/frame), "
              f"model pose {t_pose * 1e6:8.1f} us, ellipsoids+club {t_body * 1e6:8.1f} us")
    # batch of candidate states as an optimizer's finite differences would use: 40 x 3 frames
    mu = np.tile(np.linspace(0.4, 0.45, 3), (40, 1))
    rp, rr, jr = model.full_pose(np.tile(alpha, (40, 3, 1)), mu)
    t = best_of(partial(forward_kinematics, sk, rp, rr, jr), number=10)
    print(f"batch 40x3 frames: FK {t * 1e3:.2f} ms ({t / 120 * 1e6:.2f} us/frame)")
    t0 = time.perf_counter()
    swings = load_training_swings("full_swing")
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    err = leave_one_out_mpjpe(swings)
    t_loo = time.perf_counter() - t0
    print(f"load {len(swings)} training swings (IK cached): {t_load:.2f} s; leave-one-out: {t_loo:.2f} s")
    fits = {s.clip.source.rsplit("/", 1)[-1]: s.clip.fit_residual_mm for s in swings
            if s.clip.fit_residual_mm is not None}
    print("IK marker residual (RMS, mm):", json.dumps({k: round(v, 1) for k, v in fits.items()}))
    loo = {str(m): round(v, 2) for m, v in err.items()}
    print(json.dumps({"swings": len(swings), "loo_mpjpe_mm": loo}))


if __name__ == "__main__":
    import sys

    main()
    if "--ik" in sys.argv[1:]:
        bench_ik()
