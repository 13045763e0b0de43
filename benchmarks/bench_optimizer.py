"""Motion optimizer accuracy and ablation on synthetic swings the motion model has never seen.

For each shipped full swing (4 CMU subject-64 swings, 2 GEARS captures of another golfer; leave-one-out:
the PCA model is rebuilt from the OTHER five swings, as the shipped model is from all six) and each view
(face-on, down-the-line), a synthetic video is rendered (:mod:`golf_tracking.core.synth.synthesis`) with a
body size and a focal length the tracker is not told (``--body-scale``, ``--focal-error``; CameraInfo carries
the wrong focal), and the motion fit runs on observations made from its ground truth: the silhouette,
the 2-D joints (head, knees, ankles) and club points with Gaussian pixel noise (``--noise-px``) and a
smooth bias on mu_init (``--mu-bias``) -- what the fit does with good trackers. (The whole graph with
the suite's own trackers is measured end to end by ``golf-swing track`` + ``golf-swing eval`` on the
bundled bags, see docs/BENCHMARKS.md.) Per swing, the model's floor is printed too: the best PCA
reconstruction of the swing posed on the model's skeleton, at the true normalised times.

Printed per configuration (mean over swings and views; a case without a finite value is counted in its
cell, "(k of n cases failed)", not dropped silently; "frames fitted" = frames with a finite fit / frames
with truth, summed over the videos, since the errors average the fitted frames): MPJPE after root
alignment, PA-MPJPE (Procrustes), median 2-D reprojection error of all joints, the wrists' root-relative
depth error at the top of the backswing, the median (and largest) |fitted mu - true mu| -- a fit that
stalls or runs ahead shows here --, the peak raw speed of the hands' midpoint of the fit and of the truth
(swing_metrics' grip speed before its running median; a stall that snaps back shows as a spike), CPU ms
and residual evaluations per frame (fit only). ``--verbose`` prints per frame: MPJPE, fitted mu, true mu,
mu_init.
Ablation (the paper's Fig. 6):
joints only / + correspondences / + silhouette (= the default, all terms).

With ``--replay RUN_DIR TRUTH_BAG`` (repeatable) the fit runs instead on what a ``golf-swing track`` run
recorded from the suite's own trackers (mask, joints_2d, club, mu_init) with the bag's images, against
the bag's ground truth (the bag's camera_info is the camera the tracker is told).

``--refine-focal both`` runs the fit with the focal length fixed at the CameraInfo guess and refined
(``FitConfig.refine_focal``) side by side; the fitted focal over the true one is printed.

``--speed native real`` renders each swing at its own speed and re-timed to tour speed (tempo 3,
downswing 0.28 s; ``SWING_SPEEDS`` of the synthesizer), rows side by side; ``--fps 30 60`` likewise
per frame rate.

Usage: python benchmarks/bench_optimizer.py [--views face-on down-the-line] [--swings 64_04 ...]
       [--ablation] [--fps 30 60] [--speed native real] [--max-frames N] [--verbose]
       [--replay RUN_DIR TRUTH_BAG ...]
       [--focal-error E] [--refine-focal default|off|on|both]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from golf_tracking.core.fit import (  # noqa: E402
    FitConfig,
    FrameInput,
    FrameResult,
    ModelPoser,
    MotionFitter,
    default_table,
)
from golf_tracking.core.geometry.camera import PinholeCamera  # noqa: E402
from golf_tracking.core.metrics import pose3d as m3  # noqa: E402
from golf_tracking.core.metrics.swing import grip_speeds  # noqa: E402
from golf_tracking.core.mocap.skeleton import JOINT_INDEX  # noqa: E402
from golf_tracking.core.mocap.swings import Swing, load_swing  # noqa: E402
from golf_tracking.core.model.motion_model import build_model  # noqa: E402
from golf_tracking.core.paths import data_path  # noqa: E402
from golf_tracking.core.synth.synthesis import SWING_SPEEDS as SPEEDS  # noqa: E402
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer  # noqa: E402

SWINGS = {
    "64_08": ("cmu_golf", "64_08.bvh"),
    "64_04": ("cmu_golf", "variant_rig", "64_04.bvh"),
    "64_05": ("cmu_golf", "variant_rig", "64_05.bvh"),
    "64_07": ("cmu_golf", "variant_rig", "64_07.bvh"),
    "gears_driver": ("gears", "C3D_TA_Driver.c3d"),
    "gears_iron": ("gears", "C3D_TA_Iron.c3d"),
}
WRISTS = (JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"])


@dataclass
class Case:
    """One synthetic video and the observations the fit gets."""

    name: str
    view: str
    camera_nominal: PinholeCamera
    camera_true: PinholeCamera
    inputs: list[FrameInput]
    truth: np.ndarray  # (F, J, 3) camera frame
    truth_px: np.ndarray  # (F, J, 2)
    top: int | None
    poser: ModelPoser
    true_mu: np.ndarray  # (F,) the truth's normalised swing time (NaN where unknown)


def truth_inputs(
    frames: list, table_names: tuple[str, ...], noise_px: float, mu_bias: float, seed: int
) -> list[FrameInput]:
    """Observations from the ground truth with pixel noise and a smooth mu_init bias."""
    rng = np.random.default_rng(seed)
    out = []
    n = len(frames)
    for k, f in enumerate(frames):
        uv = np.full((len(table_names), 2), np.nan)
        conf = np.zeros(len(table_names))
        for i, name in enumerate(table_names):
            if name in JOINT_INDEX:
                p = f.joints_px[JOINT_INDEX[name]]
            elif name == "hands":
                p = f.club_px[0]
            elif name == "club_head":
                p = f.club_px[1]
            else:
                continue
            if np.isfinite(p).all():
                uv[i] = p + rng.normal(size=2) * noise_px
                conf[i] = 1.0
        mu = float(np.clip(f.mu + mu_bias * np.sin(np.pi * k / max(n - 1, 1)), 0.0, 1.0))
        out.append(FrameInput(f.stamp_ns, f.image, f.mask, uv, conf, f.club_px, mu))
    return out


_SWING_CACHE: dict[str, Swing] = {}


def _swing(key: str) -> Swing:
    if key not in _SWING_CACHE:
        _SWING_CACHE[key] = load_swing(data_path(*SWINGS[key]))
    return _SWING_CACHE[key]


def oracle_mpjpe_mm(key: str, loo: bool) -> float:
    """The model's floor for a swing: its best PCA reconstruction (projection on the components) at the
    true normalised times, posed on the MODEL skeleton (the tracker's), against the swing on its own
    skeleton, root-aligned, over the normalised swing (address..finish)."""
    from golf_tracking.core.model.motion_model import swing_psi
    from golf_tracking.core.model.timewarp import normalised_clip

    model = build_model([_swing(k) for k in SWINGS if k != key or not loo], "full_swing")
    sw = _swing(key)
    psi = swing_psi(sw, model.key_times, model.reference, model.n_samples).reshape(-1)
    truth = normalised_clip(sw.clip, sw.keys, model.key_times, model.n_samples).positions()
    mu = np.linspace(0.0, 1.0, model.n_samples)
    pred = model.joint_positions(model.project(psi, model.num_components), mu)
    return 1000 * m3.mpjpe(pred, truth)


def make_case(
    key: str, view: str, args: argparse.Namespace, speed: str = "native", fps: float = 30.0
) -> Case:
    train = [_swing(k) for k in SWINGS if k != key] if args.loo else [_swing(k) for k in SWINGS]
    model = build_model(train, "full_swing")
    poser = ModelPoser(model)
    table = default_table(poser)
    cfg = SynthConfig(
        view=view,
        fps=fps,
        body_scale=args.body_scale,
        focal_error=args.focal_error,
        seed=args.seed,
        noise=2.0,
        **SPEEDS[speed],
    )
    syn = Synthesizer(_swing(key), cfg)
    frames = list(syn.frames())
    if args.max_frames:
        frames = frames[: args.max_frames]
    inputs = truth_inputs(frames, table.names, args.noise_px, args.mu_bias, args.seed)
    top = syn.phase_frames.get("top")
    return Case(
        key,
        view,
        syn.nominal_camera,
        syn.camera,
        inputs,
        np.array([f.joints_cam for f in frames]),
        np.array([f.joints_px for f in frames]),
        top if top is not None and top < len(frames) else None,
        poser,
        np.array([f.mu for f in frames], dtype=np.float64),
    )


def track_results(fitter: MotionFitter, case: Case) -> tuple[list[FrameResult], float]:
    """Feed every frame of the case to the fitter: (the frames' results, process CPU seconds of the
    whole run)."""
    t0 = time.process_time()
    results = [fitter.process(fin) for fin in case.inputs]
    return results, time.process_time() - t0


def track(fitter: MotionFitter, case: Case) -> tuple[np.ndarray, float]:
    """(predicted joints (T, J, 3) float64 m camera_optical, process CPU seconds of the whole run)."""
    results, cpu = track_results(fitter, case)
    return np.array([r.joints for r in results]), cpu


def _peak(v: np.ndarray) -> float:
    return float(np.nanmax(v)) if np.isfinite(v).any() else float("nan")


def run_case(case: Case, config: FitConfig) -> dict[str, Any]:
    poser = case.poser
    fitter = MotionFitter(poser, case.camera_nominal, default_table(poser), config)
    results, cpu = track_results(fitter, case)
    p = np.array([res.joints for res in results])
    mu = np.array([res.mu for res in results])
    nfev = sum(res.nfev for res in results)
    px = case.camera_true.project(p)
    stamps = np.array([fin.stamp_ns for fin in case.inputs], dtype=np.int64)
    # a frame whose fit has no finite mu is the worst error, not a frame left out; frames without a
    # true mu (recorded runs) are not scored
    mu_err = np.where(np.isfinite(case.true_mu), np.abs(mu - case.true_mu), np.nan)
    mu_err[np.isfinite(case.true_mu) & ~np.isfinite(mu)] = np.inf
    scored, with_truth = m3.frame_coverage(p, case.truth)
    out = {
        "frames_scored": float(scored),
        "frames_with_truth": float(with_truth),
        "mpjpe_mm": 1000 * m3.mpjpe(p, case.truth),
        "pa_mpjpe_mm": 1000 * m3.pa_mpjpe(p, case.truth),
        "reproj_px": m3.median_reprojection_error(px, case.truth_px),
        "wrist_depth_top_mm": (
            1000
            * m3.wrist_depth_error(p[case.top : case.top + 1], case.truth[case.top : case.top + 1], WRISTS)
            if case.top is not None
            else float("nan")
        ),
        "ms_per_frame": 1000 * cpu / len(case.inputs),
        "nfev_per_frame": nfev / len(case.inputs),
        "scale": float(np.exp(fitter.log_scale)),
        # fitted focal length over the true one (1 = right; the tracker starts from the nominal one)
        "focal_ratio": float(
            case.camera_nominal.fx * np.exp(fitter.log_focal) / case.camera_true.fx
        ),
        "mu_err_median": float(np.nanmedian(mu_err)) if (~np.isnan(mu_err)).any() else float("nan"),
        "mu_err_max": float(np.nanmax(mu_err)) if (~np.isnan(mu_err)).any() else float("nan"),
        # peak raw speed of the hands' midpoint (swing_metrics' grip_speeds before its running median,
        # so that a fit that stalls and snaps back shows as a spike), fit vs truth
        "grip_peak_fit": _peak(grip_speeds(stamps, p)),
        "grip_peak_true": _peak(grip_speeds(stamps, case.truth)),
        "per_frame_mu": np.round(mu, 3).tolist(),
        "per_frame_mu_init": [round(float(fin.mu_init), 3) for fin in case.inputs],
        "per_frame_true_mu": np.round(case.true_mu, 3).tolist(),
        # -1: a frame without a finite fit
        "per_frame_mm": [
            int(round(1000 * float(np.mean(e)))) if np.isfinite(e).all() else -1
            for e in m3.joint_errors(p, case.truth)
        ],
    }
    return out


def _mean(values: list[float]) -> float:
    """Mean over the finite values (the NaN cases are counted by :func:`_cell`)."""
    v = np.asarray(values, dtype=np.float64)
    return float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else float("nan")


def _cell(values: list[float], fmt: str) -> str:
    """A table cell: the mean over the cases, and how many cases had no finite value (failures,
    shown rather than dropped from the mean)."""
    v = np.asarray(values, dtype=np.float64)
    bad = int((~np.isfinite(v)).sum())
    text = format(_mean(values), fmt)
    return text if bad == 0 else f"{text} ({bad} of {v.size} cases failed)"


def replay_case(run_dir: str, truth_bag: str) -> Case:
    """A Case from a ``golf-swing track`` run: the inputs the motion_optimizer node received (recorded
    mask, joints_2d, club, mu_init of the suite's own trackers) and the bag's images and ground truth."""
    from golf_msgs_py import contract
    from golf_tracking.core.fit import default_poser
    from golf_tracking.core.geometry.camera import PinholeCamera
    from golf_tracking.evaluation.data import RunData, TruthData

    run, truth = RunData(run_dir), TruthData(truth_bag)
    k = truth.intrinsics()
    if k is None:
        raise SystemExit(f"{truth_bag} has no camera_info")
    cam = PinholeCamera(k.fx, k.fy, k.cx, k.cy, k.width, k.height)
    poser = default_poser()
    table = default_table(poser)
    images = truth.topic(contract.IMAGE.name)
    masks = run.topic(contract.FOREGROUND_MASK.name)
    joints = run.topic(contract.JOINTS_2D_TOPIC.name)
    club = run.topic(contract.CLUB.name)
    mu = run.topic(contract.MU_INIT.name)
    gt = truth.topic(contract.GT_JOINTS_3D.name)
    gt2 = truth.topic(contract.GT_JOINTS_2D.name)
    gt_mu = truth.topic(contract.GT_MODEL_STATE.name) if truth.has(contract.GT_MODEL_STATE.name) else {}
    inputs, true3, true2, true_mu = [], [], [], []
    for s in sorted(images):
        uv = np.full((len(table.names), 2), np.nan)
        conf = np.zeros(len(table.names))
        for src in (joints.get(s), club.get(s)):
            if src is None:
                continue
            for a, name in enumerate(src.names):
                if name in table.names:
                    uv[table.names.index(name)], conf[table.names.index(name)] = src.uv[a], src.confidence[a]
        cp = np.stack([club[s].get("hands")[0], club[s].get("club_head")[0]]) if s in club else None
        m = masks.get(s)
        mi = mu[s].as_dict().get("mu", float("nan")) if s in mu else float("nan")
        inputs.append(FrameInput(s, images[s], None if m is None else m > 127, uv, conf, cp, mi))
        true3.append(gt[s].positions)
        true_mu.append(gt_mu[s].as_dict().get("mu", float("nan")) if s in gt_mu else float("nan"))
        g2 = np.full((len(gt[s].positions), 2), np.nan)
        for a, name in enumerate(gt2[s].names):
            if name in JOINT_INDEX and gt2[s].confidence[a] > 0:
                g2[JOINT_INDEX[name]] = gt2[s].uv[a]
        true2.append(g2)
    top_stamp = truth.phases().get("top")
    stamps = sorted(images)
    top = stamps.index(top_stamp) if top_stamp in stamps else None
    true_cam = cam
    if truth.has("/ground_truth/camera_info"):
        kt = next(iter(truth.topic("/ground_truth/camera_info").values()))
        true_cam = PinholeCamera(kt.fx, kt.fy, kt.cx, kt.cy, kt.width, kt.height)
    return Case(
        Path(run_dir).name,
        "recorded",
        cam,
        true_cam,
        inputs,
        np.array(true3),
        np.array(true2),
        top,
        poser,
        np.array(true_mu, dtype=np.float64),
    )


def _summary(r: dict) -> str:
    return (
        f"MPJPE {r['mpjpe_mm']:6.1f} mm  PA {r['pa_mpjpe_mm']:5.1f} mm  reproj {r['reproj_px']:5.2f} px  "
        f"wrist-z@top {r['wrist_depth_top_mm']:6.1f} mm  |mu err| med {r['mu_err_median']:.3f} "
        f"max {r['mu_err_max']:.3f}  grip peak {r['grip_peak_fit']:5.1f} "
        f"(true {r['grip_peak_true']:4.1f}) m/s  "
        f"scale {r['scale']:.3f}  focal/true {r['focal_ratio']:.3f}  {r['ms_per_frame']:5.1f} ms/frame  "
        f"{r['nfev_per_frame']:.2f} evals/frame  frames fitted {r['frames_scored']:.0f}/"
        f"{r['frames_with_truth']:.0f}"
    )


def _print_frames(r: dict) -> None:
    print("   frame  MPJPE mm  mu fit  mu true  mu_init")
    rows = zip(r["per_frame_mm"], r["per_frame_mu"], r["per_frame_true_mu"], r["per_frame_mu_init"])
    for k, (e, m, t, i) in enumerate(rows):
        print(f"   {k:5d}  {e:8d}  {m:6.3f}  {t:7.3f}  {i:7.3f}")


def configs(ablation: bool, base: FitConfig) -> dict[str, FitConfig]:
    if not ablation:
        return {"all terms": base}
    w = base.weights
    joints_only = replace(w, silhouette=0.0, outside=0.0, correspondences=0.0)
    corr = replace(w, silhouette=0.0, outside=0.0)
    return {
        "joints only": replace(base, weights=joints_only),
        "+ correspondences": replace(base, weights=corr),
        "+ silhouette (all)": base,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--swings", nargs="+", default=list(SWINGS), choices=list(SWINGS))
    ap.add_argument("--views", nargs="+", default=["face-on", "down-the-line"])
    ap.add_argument("--no-loo", dest="loo", action="store_false", help="test swings inside the model")
    ap.add_argument("--fps", type=float, nargs="+", default=[30.0])
    ap.add_argument("--speed", nargs="+", default=["native"], choices=list(SPEEDS),
                    help="swing speeds (rows side by side): native, real (tour tempo 3, downswing 0.28 s)")
    ap.add_argument("--body-scale", type=float, default=1.06)
    ap.add_argument("--focal-error", type=float, default=0.05)
    ap.add_argument("--noise-px", type=float, default=2.0)
    ap.add_argument("--mu-bias", type=float, default=0.03)
    ap.add_argument("--ablation", action="store_true")
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--verbose", action="store_true", help="print per-frame errors")
    ap.add_argument("--max-nfev", type=int, default=0, help="override the solver's max_nfev")
    ap.add_argument(
        "--refine-focal",
        choices=("default", "off", "on", "both"),
        default="default",
        help="FitConfig.refine_focal: the default, forced off or on, or both side by side",
    )
    ap.add_argument(
        "--replay",
        nargs=2,
        action="append",
        metavar=("RUN_DIR", "TRUTH_BAG"),
        default=[],
        help="instead of rendering: refit a golf-swing track run's recorded tracker outputs",
    )
    args = ap.parse_args(argv)
    base = FitConfig()
    if args.max_nfev:
        base = replace(base, solver=replace(base.solver, max_nfev=args.max_nfev))
    cfgs = configs(args.ablation, base)
    if args.refine_focal in ("off", "on"):
        cfgs = {k: replace(v, refine_focal=args.refine_focal == "on") for k, v in cfgs.items()}
    elif args.refine_focal == "both":
        cfgs = {
            f"{k}, focal {label}": replace(v, refine_focal=on)
            for k, v in cfgs.items()
            for label, on in (("fixed", False), ("refined", True))
        }
    rows: dict[str, list[dict]] = {k: [] for k in cfgs}
    if args.replay:
        print(f"# motion optimizer on recorded tracker outputs: {[r[0] for r in args.replay]}", flush=True)
    else:
        print(
            f"# motion optimizer accuracy: swings {args.swings}, views {args.views}, "
            f"{'leave-one-out' if args.loo else 'in-model'}, body scale {args.body_scale}, focal error "
            f"{args.focal_error:+.0%}, ground-truth inputs + {args.noise_px:g} px noise, "
            f"{'/'.join(f'{f:g}' for f in args.fps)} fps, speed {'/'.join(args.speed)}",
            flush=True,
        )
    if args.replay:
        for run_dir, truth_bag in args.replay:
            case = replay_case(run_dir, truth_bag)
            for name, cfg in cfgs.items():
                r = run_case(case, cfg)
                r["group"] = "suite's trackers (recorded)"
                rows[name].append(r)
                print(f"{case.name:16s} {name:20s} {_summary(r)}", flush=True)
                if args.verbose:
                    _print_frames(r)
    for key in [] if args.replay else args.swings:
        print(
            f"{key:12s} model floor (best PCA fit, model skeleton, true mu): MPJPE "
            f"{oracle_mpjpe_mm(key, args.loo):.1f} mm",
            flush=True,
        )
        for view, speed, fps in [(v, sp, f) for v in args.views for sp in args.speed for f in args.fps]:
            case = make_case(key, view, args, speed, fps)
            for name, cfg in cfgs.items():
                r = run_case(case, cfg)
                rows[name].append(r)
                print(f"{key:12s} {view:14s} {speed:6s} {fps:2.0f} fps {name:20s} {_summary(r)}", flush=True)
                r["group"] = "GEARS (other golfer)" if key.startswith("gears") else "CMU subject 64"
                if len(args.speed) > 1 or len(args.fps) > 1:
                    r["group"] += f", {speed} speed {fps:g} fps"
                if args.verbose:
                    _print_frames(r)
    print(
        "\n| swings | configuration | MPJPE (mm) | PA-MPJPE (mm) | reproj. median (px) "
        "| wrist depth @top (mm) | median \\|mu err\\| | grip peak fit / true (m/s) | focal / true "
        "| CPU ms/frame | frames fitted |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, all_rows in rows.items():
        for group in sorted({r["group"] for r in all_rows}):
            sel = [r for r in all_rows if r["group"] == group]

            def c(key: str, fmt: str, sel: list[dict] = sel) -> str:
                return _cell([r[key] for r in sel], fmt)

            # coverage: frames with a finite fit over frames with truth, summed over the videos;
            # the error columns average the fitted frames, so they are read with it
            fitted = sum(r["frames_scored"] for r in sel)
            with_truth = sum(r["frames_with_truth"] for r in sel)
            print(
                f"| {group} ({len(sel)} videos) | {name} | {c('mpjpe_mm', '.1f')} | "
                f"{c('pa_mpjpe_mm', '.1f')} | {c('reproj_px', '.2f')} | {c('wrist_depth_top_mm', '.1f')} | "
                f"{c('mu_err_median', '.3f')} | {c('grip_peak_fit', '.1f')} / {c('grip_peak_true', '.1f')} | "
                f"{c('focal_ratio', '.3f')} | {c('ms_per_frame', '.1f')} | {fitted:.0f} / {with_truth:.0f} |"
            )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    raise SystemExit(main())
