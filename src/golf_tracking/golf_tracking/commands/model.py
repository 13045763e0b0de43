"""`golf-swing model build|eval`: rebuild the shipped motion models, measure their quality."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from golf_tracking.core.model.motion_model import (
    LIBRARY,
    MODEL_KINDS,
    build_model,
    data_path,
    leave_one_out_mpjpe,
    load_training_swings,
    model_filename,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of `golf-swing model`."""
    sub = parser.add_subparsers(dest="model_command", required=True)
    b = sub.add_parser("build", help="rebuild the motion models from the mocap files")
    b.add_argument("--kind", choices=(*MODEL_KINDS, "all"), default="all", help="which model (default all)")
    b.add_argument("--out-dir", type=Path, default=None,
                   help="where to write model_<kind>.npz (default: the package's data directory)")
    b.add_argument("--mocap", nargs="+", default=None,
                   help="mocap files to build from instead of the library's (needs --kind)")
    b.add_argument("--samples", type=int, default=200, help="normalised time samples N (default 200)")
    b.add_argument("--refresh-ik", action="store_true",
                   help="redo the IK of C3D captures (minutes) instead of using data/ik_cache")
    e = sub.add_parser("eval", help="leave-one-swing-out reconstruction error of a model")
    e.add_argument("--kind", choices=MODEL_KINDS, default="full_swing")
    e.add_argument("--mocap", nargs="+", default=None, help="mocap files instead of the library's")
    e.add_argument("--json", action="store_true", help="print only the JSON result")


def run(args: argparse.Namespace) -> int:
    """Run `golf-swing model ...`; returns the exit code."""
    try:
        if args.model_command == "build":
            return _build(args)
        return _eval(args)
    except (OSError, ValueError) as e:
        print(f"golf-swing model: error: {e}", file=sys.stderr)
        return 2


def _build(args: argparse.Namespace) -> int:
    if args.mocap and args.kind == "all":
        raise ValueError("--mocap needs --kind full_swing or --kind putt")
    if args.samples < 2:
        raise ValueError(f"--samples must be >= 2, got {args.samples}")
    kinds = MODEL_KINDS if args.kind == "all" else (args.kind,)
    out_dir = args.out_dir or data_path()
    out_dir.mkdir(parents=True, exist_ok=True)
    for kind in kinds:
        t0 = time.perf_counter()
        swings = load_training_swings(kind, args.mocap, write_ik_cache=True,
                                      use_ik_cache=not args.refresh_ik)
        model = build_model(swings, kind, args.samples)
        path = out_dir / model_filename(kind)
        model.save(path)
        ev = model.explained_variance
        frac = ", ".join(f"{v / ev.sum():.2f}" for v in ev) if ev.size and ev.sum() > 0 else "-"
        print(f"{kind}: {len(swings)} swings -> {path} ({model.num_components} components, explained "
              f"variance fractions {frac}; key times {', '.join(f'{k:.3f}' for k in model.key_times)}; "
              f"{time.perf_counter() - t0:.1f} s)")
        for s in swings:
            fit = s.clip.fit_residual_mm
            res = "" if fit is None else f", IK marker residual {fit:.1f} mm RMS"
            print(f"  {Path(s.clip.source).name}: keys {s.keys.as_array().tolist()} at "
                  f"{s.clip.frame_rate:.0f} Hz{res}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    swings = load_training_swings(args.kind, args.mocap)
    err = leave_one_out_mpjpe(swings)
    out = {"swings": len(swings), "loo_mpjpe_mm": {str(m): round(v, 2) for m, v in err.items()}}
    if not args.json:
        files = args.mocap or LIBRARY[args.kind]
        print(f"{args.kind}: leave-one-swing-out over {len(swings)} swings ({', '.join(map(str, files))}); a "
              f"model from {len(swings) - 1} swings has {max(len(swings) - 2, 0)} non-trivial components, "
              "so m beyond that repeats the last value")
    print(json.dumps(out))
    return 0
