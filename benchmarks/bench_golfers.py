"""Golfers of any build, end to end: the whole graph on renders of other heights, proportions and focals.

Each case renders a shipped full swing (``golf-swing synth``'s :func:`synthesize_to_bag`) at a standing
height of the grid (1.55 / 1.75 / 1.95 m, cycled), with a random build (``random:SEED``, seeds 1-3
cycled: every segment log-normal, sd 4 %) for the CMU swings -- the GEARS golfer keeps his own build --,
a nominal focal off by -20 / 0 / +20 % (cycled, not told: CameraInfo carries the wrong focal), face-on
and down the line, from a level camera 4 m away at 1.1 m (aimed at its own height: the synthesizer's
default aim, 1.1 m x the body scale, tilts the camera up to 5 deg for a tall golfer, and the fit's
view prior assumes a level camera -- a question of camera placement, not of size). The graph of
``golf-swing track`` runs on it (:func:`golf_tracking.pipeline.run_graph`, in one process) twice:
height unknown, and height given (motion_optimizer ``height``, what ``golf-swing track --height``
sets). Leave-one-swing-out: the motion optimizer fits a model rebuilt from the OTHER five swings (its
``model_file`` parameter; the trackers keep the shipped model). Scored by ``golf-swing eval``'s
evaluators against the bag's ground truth.

Printed per case: MPJPE and PA-MPJPE (mm, root-aligned, all frames), the fitted height (the fit's
final body scale times the model skeleton's standing height) against the true one, and the automatic
address initialisation of the 2-D joints: the joint tracker's head / knee / ankle error at the true
address frame (median and largest over the five, px) and the joints lost over the swing. Then the
worst case of each column and the targets. ``--cases`` picks case indices (a subset while iterating).

Usage: python benchmarks/bench_golfers.py [--size 320x240] [--swings 64_08 ...] [--views face-on ...]
       [--cases 0 3 ...] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from bench_optimizer import SWINGS  # noqa: E402  (this directory is on sys.path when run)

from golf_msgs_py import contract  # noqa: E402
from golf_tracking.commands.synth import synthesize_to_bag  # noqa: E402
from golf_tracking.core.mocap.proportions import (  # noqa: E402
    random_proportions,
    standing_height,
    with_proportions,
)
from golf_tracking.core.mocap.skeleton import Skeleton  # noqa: E402
from golf_tracking.core.mocap.swings import load_swing  # noqa: E402
from golf_tracking.core.model.motion_model import build_model  # noqa: E402
from golf_tracking.core.paths import data_path  # noqa: E402
from golf_tracking.core.synth.synthesis import SynthConfig, parse_size  # noqa: E402
from golf_tracking.evaluation.data import RunData, TruthData  # noqa: E402
from golf_tracking.evaluation.runner import evaluate  # noqa: E402
from golf_tracking.graph import GRAPH_NODES, GraphNode  # noqa: E402
from golf_tracking.pipeline import run_graph  # noqa: E402

HEIGHTS = (1.55, 1.75, 1.95)
SEEDS = (1, 2, 3)
FOCAL_ERRORS = (-0.2, 0.0, 0.2)
TRACKED = ("head", "left_knee", "right_knee", "left_ankle", "right_ankle")
MODEL_HEIGHT = standing_height(Skeleton())
CAMERA_HEIGHT = 1.1


@dataclass(frozen=True)
class Case:
    """One render: swing, view, standing height m, build seed (None: the capture's own), focal error."""

    index: int
    swing: str
    view: str
    height: float
    seed: int | None
    focal_error: float

    @property
    def name(self) -> str:
        build = f"random:{self.seed}" if self.seed is not None else "own build"
        return (f"{self.swing} {self.view} {self.height:.2f} m {build} focal {self.focal_error:+.0%}")


def grid(swings: list[str], views: list[str]) -> list[Case]:
    """The cases: every swing x view, height / build seed / focal error cycled over the grid."""
    out = []
    for i, (sw, view) in enumerate((s, v) for s in swings for v in views):
        seed = None if sw.startswith("gears") else SEEDS[i % len(SEEDS)]
        out.append(Case(i, sw, view, HEIGHTS[i % len(HEIGHTS)], seed, FOCAL_ERRORS[(i // 2) % 3]))
    return out


def loo_model(swing: str, folder: Path) -> Path:
    """The motion model built without ``swing``, saved under ``folder`` (cached)."""
    path = folder / f"model_without_{swing}.npz"
    if not path.is_file():
        train = [load_swing(data_path(*SWINGS[k])) for k in SWINGS if k != swing]
        build_model(train, "full_swing").save(path)
    return path


def graph(model_file: Path, height: float | None) -> list[GraphNode]:
    """The product graph with the motion optimizer on ``model_file`` (and told ``height``)."""
    extra: tuple[tuple[str, Any], ...] = (("model_file", str(model_file)),)
    if height is not None:
        extra += (("height", float(height)),)
    return [replace(r, params=r.params + extra) if r.executable == "motion_optimizer" else r
            for r in GRAPH_NODES]


def address_init(run: RunData, truth: TruthData) -> tuple[float, float]:
    """(median, largest) px error of the tracked joints at the true address frame (inf for a joint not
    reported there)."""
    stamp = truth.phases()["address"]
    est = run.topic(contract.JOINTS_2D_TOPIC.name).get(stamp)
    gt = truth.topic(contract.GT_JOINTS_2D.name)[stamp]
    errs = []
    for name in TRACKED:
        t = gt.uv[gt.names.index(name)]
        if est is None or name not in est.names or not np.isfinite(est.uv[est.names.index(name)]).all():
            errs.append(float("inf"))
        else:
            errs.append(float(np.linalg.norm(est.uv[est.names.index(name)] - t)))
    return float(np.median(errs)), float(np.max(errs))


def fitted_height(run: RunData) -> float:
    """The fit's final body scale x the model skeleton's standing height, m."""
    state = run.topic(contract.MODEL_STATE.name)
    scales = [state[s].as_dict().get("scale", float("nan")) for s in sorted(state)]
    finite = [s for s in scales if np.isfinite(s)]
    return float(finite[-1]) * MODEL_HEIGHT if finite else float("nan")


def run_case(case: Case, size: tuple[int, int], work: Path) -> dict[str, dict[str, float]]:
    """Render the case, track it with height unknown and given; the metrics of both runs."""
    build = tuple(random_proportions(case.seed).items()) if case.seed is not None else ()
    bag = work / f"case{case.index}"
    if not bag.exists():
        clip = load_swing(data_path(*SWINGS[case.swing])).clip
        scale = case.height / standing_height(with_proportions(clip.skeleton, dict(build)))
        cfg = SynthConfig(view=case.view, width=size[0], height=size[1], golfer_height=case.height,
                          proportions=build, focal_error=case.focal_error, seed=10 + case.index,
                          camera_height=CAMERA_HEIGHT, aim_height=CAMERA_HEIGHT / scale)
        synthesize_to_bag(data_path(*SWINGS[case.swing]), bag, cfg)
    model = loo_model(case.swing, work)
    out: dict[str, dict[str, float]] = {}
    for label, height in (("unknown", None), ("given", case.height)):
        run_dir = work / f"case{case.index}_{label}"
        res = run_graph(bag, run_dir, nodes=graph(model, height), progress=False, timeout_s=1800.0)
        run, truth = RunData(res.result_bag), TruthData(bag)
        m = evaluate(run, truth)
        med, worst = address_init(run, truth)
        out[label] = {
            "mpjpe": m.get("mpjpe_mm") or float("nan"),
            "pa": m.get("pa_mpjpe_mm") or float("nan"),
            "height": fitted_height(run),
            "init_med": med,
            "init_max": worst,
            "lost": m.get("joint_lost_events") or 0.0,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x240", help="render size WxH (default %(default)s)")
    ap.add_argument("--swings", nargs="+", default=list(SWINGS), choices=list(SWINGS))
    ap.add_argument("--views", nargs="+", default=["face-on", "down-the-line"])
    ap.add_argument("--cases", nargs="+", type=int, help="case indices to run (default: all)")
    ap.add_argument("--keep", type=Path, help="folder for the bags, runs and models (default: temporary)")
    args = ap.parse_args(argv)
    cases = grid(args.swings, args.views)
    if args.cases:
        cases = [c for c in cases if c.index in args.cases]
    size = parse_size(args.size)
    with tempfile.TemporaryDirectory(prefix="bench-golfers-") as tmp:
        work = args.keep if args.keep is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        print(f"# {len(cases)} cases at {size[0]}x{size[1]}, leave-one-swing-out; model skeleton "
              f"{MODEL_HEIGHT:.3f} m standing", flush=True)
        print("| case | MPJPE unknown / given (mm) | PA-MPJPE unknown / given (mm) | fitted height unknown / "
              "given (m) | address init median / max (px) | joints lost |")
        print("| --- | --- | --- | --- | --- | --- |")
        rows = []
        for case in cases:
            r = run_case(case, size, work)
            u, g = r["unknown"], r["given"]
            rows.append((case, u, g))
            print(f"| {case.name} | {u['mpjpe']:.1f} / {g['mpjpe']:.1f} | {u['pa']:.1f} / {g['pa']:.1f} | "
                  f"{u['height']:.2f} / {g['height']:.2f} | {u['init_med']:.1f} / {u['init_max']:.1f} | "
                  f"{u['lost']:.0f} |", flush=True)
    if not rows:
        return 0
    summary(rows)
    return 0


def summary(rows: list[tuple[Case, dict[str, float], dict[str, float]]]) -> None:
    """Means, worst cases and the targets."""
    def col(key: str, which: int, subset: str) -> list[tuple[float, str]]:
        sel = [r for r in rows if (r[0].swing.startswith("gears")) == (subset == "gears")]
        return [((r[1] if which == 1 else r[2])[key], r[0].name) for r in sel]

    print()
    for subset in ("cmu", "gears"):
        for label, which, bound in (("height unknown", 1, 45.0 if subset == "cmu" else 60.0),
                                    ("height given", 2, 35.0 if subset == "cmu" else 60.0)):
            v = col("mpjpe", which, subset)
            if not v:
                continue
            worst = max(v, key=lambda t: t[0] if np.isfinite(t[0]) else np.inf)
            pa = col("pa", which, subset)
            print(f"{subset} {label}: MPJPE mean {np.mean([x for x, _ in v]):.1f} mm, worst {worst[0]:.1f} "
                  f"({worst[1]}), target <= {bound:.0f}: {'met' if worst[0] <= bound else 'NOT met'}; "
                  f"PA-MPJPE worst {max(x for x, _ in pa):.1f} mm")
    init = [(r[1]["init_med"], r[0].name) for r in rows]
    worst_init = max(init, key=lambda t: t[0])
    print(f"address init: median of the per-case medians {np.median([x for x, _ in init]):.1f} px, worst "
          f"{worst_init[0]:.1f} px ({worst_init[1]}); joints lost in {sum(r[1]['lost'] > 0 for r in rows)} "
          f"of {len(rows)} cases")


if __name__ == "__main__":
    sys.exit(main())
