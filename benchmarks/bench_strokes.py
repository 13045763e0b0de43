"""Handedness and stroke (full swing or putt) recognised from the images, end to end in memory.

Each case renders a swing (:mod:`golf_tracking.core.synth.synthesis`, default 640x480, 30 fps, the
size and focal not told) and runs the same core code as the nodes, frame by frame: ForegroundModel ->
ClubTracker -> StrokePhases (club_tracker), the address fit with both handedness' templates +
MultiJointTracker (joint_tracker), then the motion optimizer's ModelChooser on the frames it holds back
and MotionFitter with the chosen model. Nothing is told about the golfer: handedness and stroke are
'auto'. Models are left out as in bench_optimizer.py: a full swing is fitted by models built from the
other five swings of the library, a putt by a model of the other putt (the putt library holds two, so
that model is the other putt's mean motion, no components).

Printed per case: the true and detected handedness / stroke, each candidate's cost, MPJPE (root
aligned) and PA-MPJPE mm, the 2-D joints' median error px (head, knees, ankles; every estimate), the
hands' median error px, the phase errors (frames), the optimizer's CPU ms per frame for the fit and for
the choice (amortised over the case's frames). Then the summary: detection rates, left-handed MPJPE
minus right-handed for the same swing, view and seed, putt phases within 1 frame, the worst cases.

    python benchmarks/bench_strokes.py [--swings 64_04 64_05 64_07 64_08] [--putts 64_11 64_13]
        [--views face-on down-the-line] [--seeds 0 1 2] [--hands left right] [--azimuths 45 135]
        [--size 640x480] [--max-frames N]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from golf_tracking.core.club.phases import PHASES, PhaseConfig  # noqa: E402
from golf_tracking.core.club.stroke import StrokePhases  # noqa: E402
from golf_tracking.core.club.tracker import ClubEstimate, ClubTracker  # noqa: E402
from golf_tracking.core.fit import FitConfig, FrameInput, MotionFitter, default_table  # noqa: E402
from golf_tracking.core.fit.choice import ModelChooser  # noqa: E402
from golf_tracking.core.joints.address_init import address_templates  # noqa: E402
from golf_tracking.core.joints.handed_init import fit_address_handed  # noqa: E402
from golf_tracking.core.joints.multi_joint import MultiJointTracker  # noqa: E402
from golf_tracking.core.joints.wsl_config import WSLConfig  # noqa: E402
from golf_tracking.core.metrics import pose3d as m3  # noqa: E402
from golf_tracking.core.mocap.skeleton import JOINT_INDEX  # noqa: E402
from golf_tracking.core.mocap.swings import Swing, load_swing  # noqa: E402
from golf_tracking.core.model.motion_model import MotionModel, build_model, load_default_model  # noqa: E402
from golf_tracking.core.paths import LIBRARY, data_path  # noqa: E402
from golf_tracking.core.segmentation.foreground import ForegroundModel  # noqa: E402
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, parse_size  # noqa: E402

NAMES = ("head", "left_knee", "right_knee", "left_ankle", "right_ankle")
FILES = {Path(f).stem: f for kind in LIBRARY for f in LIBRARY[kind]}
KIND_OF = {Path(f).stem: kind for kind in LIBRARY for f in LIBRARY[kind]}
LOOKAHEAD = 3  # the club tracker's latency: phase events reach the optimizer this many frames early


@dataclass
class Setup:
    size: tuple[int, int]
    max_frames: int
    templates: dict[str, list[Any]]


_SWINGS: dict[str, Swing] = {}


def swing(key: str) -> Swing:
    if key not in _SWINGS:
        _SWINGS[key] = load_swing(data_path(FILES[key]))
    return _SWINGS[key]


def loo_models(key: str) -> dict[str, MotionModel]:
    """{kind: right-handed model without ``key``} for both kinds."""
    out = {}
    for kind, files in LIBRARY.items():
        train = [swing(Path(f).stem) for f in files if Path(f).stem != key]
        out[kind] = build_model(train, kind) if train else load_default_model(kind)
    return out


def wsl_config(height: int) -> WSLConfig:
    """The joint tracker node's configuration at this image height (scale_with_image)."""
    s = height / 480.0
    base = WSLConfig()
    if s == 1.0:
        return base
    return WSLConfig(patch_radius_px=max(int(round(base.patch_radius_px * s)), 4),
                     filters=type(base.filters)(wavelength_px=max(base.filters.wavelength_px * s, 4.0)),
                     search_margin_px=int(round(base.search_margin_px * s)))


def front_end(key: str, view: str | float, seed: int, hand: str, st: Setup) -> dict[str, Any]:
    """Render the case and run the trackers: what the motion optimizer receives."""
    w, h = st.size
    syn = Synthesizer(swing(key), SynthConfig(view=view, width=w, height=h, seed=seed, handedness=hand))
    models = loo_models(key)
    fps = syn.config.fps
    fg = ForegroundModel(background=syn.background)
    club = ClubTracker()
    phases = StrokePhases(fps, h, PhaseConfig(key_times=tuple(models["full_swing"].key_times)))
    joints: MultiJointTracker | None = None
    frames, masks, uv2, conf2 = [], [], [], []
    est: dict[int, ClubEstimate] = {}
    mu: dict[int, float] = {}
    events: list[Any] = []
    init_hand = ""

    def take(out: list[ClubEstimate]) -> None:
        for e in out:
            est[e.index] = e
            hands = e.hands if e.valid else np.full(2, np.nan)
            head = e.head if e.valid else np.full(2, np.nan)
            events.extend(phases.update(e.index, e.stamp_ns, hands, head, e.angle))
            mu[e.index] = phases.mu_for(e.index)

    for fr in syn.frames():
        if st.max_frames and fr.index >= st.max_frames:
            break
        mask = fg.apply(fr.image)
        take(club.push(fr.index, fr.stamp_ns, fr.image, mask, syn.background))
        if joints is None:
            fit = fit_address_handed(mask, st.templates)
            init_hand = fit.handedness
            joints = MultiJointTracker(NAMES, wsl_config(h))
            joints.tracker.set_background(syn.background)
            joints.initialize(fr.image, fit.fit.uv)
            uv, cf = fit.fit.uv, np.full(len(NAMES), fit.fit.iou)
        else:
            obs = joints.step(fr.image)
            uv, cf = obs.uv, obs.confidence
        frames.append(fr)
        masks.append(mask > 127)
        uv2.append(uv)
        conf2.append(cf)
    take(club.flush())
    events.extend(phases.finish_stream())

    hand_of = {"right": models, "left": {k: m.mirrored() for k, m in models.items()}}
    chooser = ModelChooser(model_of=lambda kind, hd: hand_of[hd][kind])
    table = default_table(chooser.poser)
    return {"syn": syn, "frames": frames, "masks": masks, "uv2": uv2, "conf2": conf2, "est": est, "mu": mu,
            "events": events, "chooser": chooser, "table": table, "init_hand": init_hand}


def run_case(key: str, view: str | float, seed: int, hand: str, st: Setup) -> dict[str, Any]:
    fe = front_end(key, view, seed, hand, st)
    syn, frames, masks, uv2, conf2 = fe["syn"], fe["frames"], fe["masks"], fe["uv2"], fe["conf2"]
    est, mu, events, chooser, table, init_hand = (fe[k] for k in ("est", "mu", "events", "chooser", "table",
                                                                   "init_hand"))
    inputs = []
    for k, fr in enumerate(frames):
        uv = np.full((len(table.names), 2), np.nan)
        cf = np.zeros(len(table.names))
        uv[: len(NAMES)], cf[: len(NAMES)] = uv2[k], conf2[k]
        e = est[fr.index]
        cp = np.stack([e.hands, e.head]) if e.valid else np.full((2, 2), np.nan)
        uv[len(NAMES):], cf[len(NAMES):] = cp, (e.confidence if e.valid else 0.0)
        inputs.append(FrameInput(fr.stamp_ns, fr.image, masks[k], uv, cf, cp, mu[fr.index]))
    # the optimizer holds frames until the chooser is ready (phase events arrive LOOKAHEAD frames early)
    n_held = len(inputs)
    for k, fin in enumerate(inputs):
        for ev in events:
            if ev.detected_index <= k + LOOKAHEAD:
                chooser.phase(ev.phase, ev.stamp_ns)
        chooser.hold(fin)
        if chooser.ready(force=k == len(inputs) - 1):
            n_held = k + 1
            break
    held = chooser.take_held()
    c0 = time.process_time()
    choice = chooser.decide(held, syn.nominal_camera, FitConfig(), table)
    t_choice = time.process_time() - c0
    fitter = MotionFitter(chooser.poser, syn.nominal_camera, table, FitConfig())
    c0 = time.process_time()
    results = [fitter.process(fin) for fin in inputs]
    t_fit = time.process_time() - c0
    pred = np.array([r.joints for r in results])
    truth = np.array([fr.joints_cam for fr in frames])
    jt = np.array([fr.joints_px[[JOINT_INDEX[n] for n in NAMES]] for fr in frames])
    jerr = np.linalg.norm(np.array(uv2) - jt, axis=-1)
    herr = [float(np.linalg.norm(est[fr.index].hands - fr.club_px[0]))
            for fr in frames if est[fr.index].valid]
    detected = {ev.phase: ev.index for ev in events}
    truth_ph = syn.phase_frames
    return {
        "case": f"{key} {view} s{seed} {hand}",
        "key": key, "view": str(view), "seed": seed, "hand": hand, "kind": KIND_OF[key],
        "got_hand": choice.handedness, "got_kind": choice.kind, "init_hand": init_hand,
        "costs": choice.costs, "held": n_held,
        "mpjpe": 1000 * m3.mpjpe(pred, truth), "pa": 1000 * m3.pa_mpjpe(pred, truth),
        "joints_px": float(np.nanmedian(jerr)), "hands_px": float(np.median(herr)) if herr else float("nan"),
        "phase_err": {p: (abs(detected[p] - truth_ph[p]) if p in detected and p in truth_ph else None)
                      for p in PHASES},
        "fit_ms": 1000 * t_fit / len(inputs), "choice_ms": 1000 * t_choice / len(inputs),
        "per_frame": [(int(round(1000 * float(np.nanmean(e)))), round(r.mu, 2), round(fr.mu, 2),
                       round(float(fin.mu_init), 2), round(r.scale, 3))
                      for e, r, fr, fin in zip(m3.joint_errors(pred, truth), results, frames, inputs)],
    }


def _line(r: dict[str, Any]) -> str:
    costs = " ".join(f"{k.replace('full_swing', 'swing')} {v:.1f}" for k, v in r["costs"].items())
    ph = " ".join(f"{p[0]}{'-' if e is None else e}" for p, e in r["phase_err"].items())
    ok = "ok" if (r["got_hand"], r["got_kind"]) == (r["hand"], r["kind"]) else "WRONG"
    return (f"{r['case']:<28} -> {r['got_hand']:<5} {r['got_kind']:<10} {ok:<5} (init {r['init_hand']}, "
            f"held {r['held']}; {costs}) MPJPE {r['mpjpe']:.1f} PA {r['pa']:.1f} joints {r['joints_px']:.2f} "
            f"hands {r['hands_px']:.2f} px phases {ph} fit {r['fit_ms']:.1f} + choice {r['choice_ms']:.1f} "
            "ms/frame")


def summary(rows: list[dict[str, Any]]) -> None:
    print("\nsummary")
    for kind in ("full_swing", "putt"):
        for hand in ("right", "left"):
            sel = [r for r in rows if r["kind"] == kind and r["hand"] == hand]
            if not sel:
                continue
            hd = sum(r["got_hand"] == hand for r in sel)
            kd = sum(r["got_kind"] == kind for r in sel)
            mp = [r["mpjpe"] for r in sel]
            jp = [r["joints_px"] for r in sel]
            worst = max(sel, key=lambda r: r["mpjpe"])
            print(f"  {kind} {hand}: {len(sel)} cases, handedness right {hd}/{len(sel)}, stroke right "
                  f"{kd}/{len(sel)}; MPJPE mean {np.mean(mp):.1f} mm (worst {worst['case']} "
                  f"{worst['mpjpe']:.1f}); joints median of medians {np.median(jp):.2f} px (worst "
                  f"{max(jp):.2f}); fit {np.mean([r['fit_ms'] for r in sel]):.1f} + choice "
                  f"{np.mean([r['choice_ms'] for r in sel]):.1f} ms/frame")
            errs = [e for r in sel for e in r["phase_err"].values()]
            within = [e is not None and e <= 1 for e in errs]
            by = {p: np.mean([r["phase_err"][p] is not None and r["phase_err"][p] <= 1 for r in sel])
                  for p in PHASES}
            print(f"    phases within 1 frame {np.mean(within):.2f} ({sum(within)}/{len(errs)} events); by "
                  "phase " + " ".join(f"{p} {v:.2f}" for p, v in by.items()))
    pairs: dict[tuple[str, str, int], dict[str, dict[str, Any]]] = {}
    for r in rows:
        pairs.setdefault((r["key"], r["view"], r["seed"]), {})[r["hand"]] = r
    diffs: list[tuple[tuple[str, str, int], float]] = [
        (k, float(p["left"]["mpjpe"] - p["right"]["mpjpe"])) for k, p in pairs.items() if len(p) == 2]
    if diffs:
        d = np.array([x for _, x in diffs])
        worst_pair = max(diffs, key=lambda x: x[1])
        print(f"  left minus right MPJPE, same swing / view / seed: mean {d.mean():+.1f} mm, max "
              f"{d.max():+.1f} ({' '.join(map(str, worst_pair[0]))}), {len(d)} pairs")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--swings", nargs="*", default=["64_04", "64_05", "64_07", "64_08"])
    ap.add_argument("--putts", nargs="*", default=["64_11", "64_13"])
    ap.add_argument("--views", nargs="*", default=["face-on", "down-the-line"])
    ap.add_argument("--azimuths", nargs="*", type=float, default=[], help="extra views, deg")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--hands", nargs="+", default=["left", "right"], choices=("left", "right"))
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--verbose", action="store_true", help="per frame: MPJPE, mu, true mu, mu_init, scale")
    args = ap.parse_args()
    w, h = parse_size(args.size)
    templates = {hd: address_templates(NAMES, width=w, height=h, handedness=hd) for hd in ("right", "left")}
    st = Setup((w, h), args.max_frames, templates)
    rows = []
    views: list[str | float] = [*args.views, *args.azimuths]
    for key in [*args.swings, *args.putts]:
        for view in views:
            for seed in args.seeds:
                for hand in args.hands:
                    r = run_case(key, view, seed, hand, st)
                    rows.append(r)
                    print(_line(r), flush=True)
                    if args.verbose:
                        print("   (mm, mu, true mu, mu_init, scale):", r["per_frame"])
    summary(rows)


if __name__ == "__main__":
    main()
