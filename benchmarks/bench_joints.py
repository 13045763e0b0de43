"""Joint tracker benchmark: WSL appearance tracker vs plain NCC template tracking vs OpenCV TrackerMIL.

Same sequences, same initialisation and the same metrics (golf_tracking.evaluation.joints2d) for every
tracker, side by side in one run. Sequences: synthetic swings rendered in memory by
golf_tracking.core.synth.synthesis at 640x480 (both views, the scene's illumination drift, sensor noise, the
arms and club passing over the knees), or any bags with ground truth given with ``--bags``.

Trackers (all initialised at the true joint projections of the first frame, the "mouse clicks"):

* ``wsl``: golf_tracking.core.joints.multi_joint.MultiJointTracker with the background plate (the node's
  defaults);
  the joints whose first-frame patch shows a nearer joint (golf_tracking.core.joints.address_init.
  hidden_at_address, depth order from the address posture fitted to the first frame's silhouette)
  are declared hidden, as the node does;
* ``wsl-auto``: the same, initialised by golf_tracking.core.joints.address_init.fit_address on the first
  frame's silhouette (what ``golf-swing track`` does);
* ``ncc``: a fixed 25x25 template of the first frame, best normalised cross-correlation
  (cv2.matchTemplate TM_CCOEFF_NORMED) within +-16 px of the last position, sub-pixel by a parabola
  fit; a peak below 0.3 counts as a loss (NaN) and the search stays where it was;
* ``mil``: cv2.TrackerMIL (opencv-python-headless 5.1 has it as cv2.TrackerMIL.create) on a 25x25
  box per joint; a failed update counts as a loss.

Every score leaves out the initialisation frame (frame 0, where wsl, ncc and mil are given the truth
and wsl-auto fits the address posture): ``INIT_FRAMES``. Columns: median / p90 error px over all joints
and the frames after it, p90 of the knees in the frames where the
club shaft or the hands pass within 20 px of the knee ("occl"), losses (joint-frames without an
estimate), "vis p90" (p90 over the confident estimates, confidence >= 0.05: joint_err_px_p90_visible)
and "hidden" (joint-frames reported with a position but confidence ~0: joint_occluded_frames), "cover"
(joint-frames with an estimate / joint-frames with truth: joint_coverage; the errors are over the
estimates, so a tracker that loses joints shows here and in "losses"), median
wall and CPU (process) ms per frame for the five joints (tracking only; OpenCV limited to one thread;
on a shared machine the CPU time is the steadier figure).

``--speed native real`` and ``--fps 30 60`` render every synthetic case at each swing speed (``real``:
re-timed to tour speed, tempo 3 and downswing 0.28 s, ``SWING_SPEEDS`` of the synthesizer) and frame
rate, rows side by side.

Usage: python benchmarks/bench_joints.py [--size 640x480] [--frames N] [--bags BAG ...]
       [--trackers wsl wsl-auto ncc mil]  (a subset: every tracker runs on its own, same rows)
       [--speed native real] [--fps 30 60]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.types import Keypoints
from golf_tracking.core.joints.address_init import address_templates, fit_address, hidden_at_address
from golf_tracking.core.joints.frames import to_gray
from golf_tracking.core.joints.multi_joint import MultiJointTracker
from golf_tracking.core.joints.wsl_config import WSLConfig
from golf_tracking.evaluation.joints2d import joint_metrics

NAMES = contract.JOINTS_2D
DATA = Path(__file__).resolve().parents[1] / "src/golf_tracking/golf_tracking/data"
HALF = 12  # NCC / MIL box half size, px at 480 lines (the WSL patch radius)
#: Frames the trackers are initialised on, left out of every score.
INIT_FRAMES = 1


@dataclass
class Sequence:
    name: str
    images: list[np.ndarray]  # BGR
    truth: np.ndarray  # (T, 5, 2) px
    hands: np.ndarray  # (T, 2, 2) px: hands, club head (NaN if unknown)
    mask0: np.ndarray  # (H, W) bool silhouette of the first frame
    background: np.ndarray | None
    stamps: list[int]


def synth_sequences(
    size: tuple[int, int], frames: int | None, speeds: tuple[str, ...] = ("native",),
    rates: tuple[float, ...] = (30.0,),
) -> Iterator[Sequence]:
    from golf_tracking.core.mocap.skeleton import JOINT_INDEX
    from golf_tracking.core.synth.synthesis import SWING_SPEEDS, SynthConfig, Synthesizer

    w, h = size
    cases = [
        ("face-on 64_08", "cmu_golf/64_08.bvh", dict(view="face-on", seed=1)),
        ("down-the-line 64_05", "cmu_golf/variant_rig/64_05.bvh", dict(view="down-the-line", seed=2)),
        ("face-on 64_07 small, drift 0.2", "cmu_golf/variant_rig/64_07.bvh",
         dict(view="face-on", seed=3, body_scale=0.9, drift=0.2)),
        ("down-the-line 64_08, drift 0.2", "cmu_golf/64_08.bvh",
         dict(view="down-the-line", seed=4, drift=0.2)),
    ]
    idx = [JOINT_INDEX[n] for n in NAMES]
    tagged = len(speeds) > 1 or len(rates) > 1 or speeds != ("native",) or rates != (30.0,)
    for (case, mocap, kw0), speed, fps in [(c, sp, f) for c in cases for sp in speeds for f in rates]:
        kw = {**kw0, **SWING_SPEEDS[speed], "fps": fps}
        name = f"{case}, {speed} {fps:.0f} fps" if tagged else case
        syn = Synthesizer(DATA / mocap, SynthConfig(width=w, height=h, **kw))  # type: ignore[arg-type]  # per-case fields
        fr = []
        for f in syn.frames():
            fr.append(f)
            if frames and len(fr) >= frames:
                break
        yield Sequence(name, [f.image for f in fr], np.stack([f.joints_px[idx] for f in fr]),
                       np.stack([f.club_px for f in fr]), fr[0].mask, syn.background,
                       [f.stamp_ns for f in fr])


def bag_sequence(path: Path) -> Sequence:
    from golf_msgs_py.image import bgr_from_image  # noqa: F401  (TruthData converts images already)
    from golf_tracking.evaluation.data import TruthData

    t = TruthData(path)
    imgs = t.topic(contract.IMAGE.name)
    stamps = sorted(imgs)
    gt = t.topic(contract.GT_JOINTS_2D.name)
    club = t.topic(contract.GT_CLUB.name) if t.has(contract.GT_CLUB.name) else {}
    masks = t.topic(contract.GT_MASK.name)
    truth = np.stack([[gt[s].uv[list(gt[s].names).index(n)] for n in NAMES] for s in stamps])
    hands = np.stack([club[s].uv if s in club else np.full((2, 2), np.nan) for s in stamps])
    bg = next(iter(t.topic(contract.BACKGROUND.name).values())) if t.has(contract.BACKGROUND.name) else None

    def bgr(a: np.ndarray) -> np.ndarray:
        return a if a.ndim == 3 else cv2.cvtColor(a, cv2.COLOR_GRAY2BGR)

    return Sequence(path.name, [bgr(imgs[s]) for s in stamps], truth, hands, masks[stamps[0]] > 0,
                    bgr(bg) if bg is not None else None, stamps)


# -- trackers: (first image, initial uv (5, 2), sequence, address depths (5,) m)
#    -> step(image) -> (uv (5, 2), confidence (5,)) ------------------------------------------------------

Step = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def make_wsl(img0: np.ndarray, uv0: np.ndarray, seq: Sequence, depth: np.ndarray) -> Step:
    s = img0.shape[0] / 480.0
    base = WSLConfig()
    cfg = base if s == 1.0 else WSLConfig(
        patch_radius_px=max(int(round(base.patch_radius_px * s)), 4),
        filters=type(base.filters)(wavelength_px=max(base.filters.wavelength_px * s, 4.0)),
        search_margin_px=int(round(base.search_margin_px * s)))
    mt = MultiJointTracker(NAMES, cfg)
    if seq.background is not None:
        mt.tracker.set_background(seq.background)
    mt.initialize(img0, uv0, hidden_at_address(uv0, depth, mt.shared_radius_px))

    def step(im: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obs = mt.step(im)
        return obs.uv, obs.confidence

    return step


def _found(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Baselines have no confidence: 1 where they report a position."""
    return uv, np.all(np.isfinite(uv), axis=1).astype(np.float64)


def make_ncc(img0: np.ndarray, uv0: np.ndarray, seq: Sequence, depth: np.ndarray) -> Step:
    s = img0.shape[0] / 480.0
    half = max(int(round(HALF * s)), 4)
    search = max(int(round(16 * s)), 4)
    g0 = to_gray(img0)
    tmpls = [cv2.getRectSubPix(g0, (2 * half + 1, 2 * half + 1), (float(u), float(v))) for u, v in uv0]
    pos = uv0.copy()

    def step(im: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = to_gray(im)
        out = np.full_like(pos, np.nan)
        side = 2 * (half + search) + 1
        for j, t in enumerate(tmpls):
            c = np.round(pos[j])
            win = cv2.getRectSubPix(g, (side, side), (float(c[0]), float(c[1])))
            r = cv2.matchTemplate(win, t, cv2.TM_CCOEFF_NORMED)
            iy, ix = np.unravel_index(int(np.argmax(r)), r.shape)
            if r[iy, ix] < 0.3:
                continue
            dx = dy = 0.0
            if 0 < ix < r.shape[1] - 1:
                a, b, cc = r[iy, ix - 1], r[iy, ix], r[iy, ix + 1]
                dx = 0.5 * (a - cc) / (a - 2 * b + cc) if a - 2 * b + cc < 0 else 0.0
            if 0 < iy < r.shape[0] - 1:
                a, b, cc = r[iy - 1, ix], r[iy, ix], r[iy + 1, ix]
                dy = 0.5 * (a - cc) / (a - 2 * b + cc) if a - 2 * b + cc < 0 else 0.0
            pos[j] = c + [ix + dx - search, iy + dy - search]
            out[j] = pos[j]
        return _found(out)

    return step


def make_mil(img0: np.ndarray, uv0: np.ndarray, seq: Sequence, depth: np.ndarray) -> Step:
    s = img0.shape[0] / 480.0
    half = max(int(round(HALF * s)), 4)
    trackers = []
    for u, v in uv0:
        t = cv2.TrackerMIL.create()  # the pinned opencv-python-headless 5.1 has it
        t.init(img0, (int(round(u)) - half, int(round(v)) - half, 2 * half + 1, 2 * half + 1))
        trackers.append(t)

    def step(im: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = np.full((len(trackers), 2), np.nan)
        for j, t in enumerate(trackers):
            ok, (x, y, w, h) = t.update(im)
            if ok:
                out[j] = (x + (w - 1) / 2.0, y + (h - 1) / 2.0)
        return _found(out)

    return step


TRACKERS: dict[str, Callable[[np.ndarray, np.ndarray, Sequence, np.ndarray], Step]] = {
    "wsl": make_wsl, "wsl-auto": make_wsl, "ncc": make_ncc, "mil": make_mil,
}


def occluded_knees(seq: Sequence, radius: float) -> np.ndarray:
    """(T, 5) bool: knee-frames where the club segment (hands -> club head) passes within radius px."""
    out = np.zeros(seq.truth.shape[:2], bool)
    a = seq.hands[:, 0]
    b = seq.hands[:, 1]
    for j, n in enumerate(NAMES):
        if "knee" not in n:
            continue
        p = seq.truth[:, j]
        ab = b - a
        t = np.clip(np.sum((p - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-9), 0, 1)
        d = np.linalg.norm(a + t[:, None] * ab - p, axis=1)
        out[:, j] = np.nan_to_num(d, nan=np.inf) < radius
    return out


def run(seq: Sequence, templates: list, trackers: list[str]) -> list[dict[str, float | str]]:
    rows: list[dict[str, float | str]] = []
    occl = occluded_knees(seq, 20.0 * seq.images[0].shape[0] / 480.0)
    fit = fit_address(seq.mask0, templates)  # the address posture: wsl-auto's start, depth order
    for name in trackers:
        make = TRACKERS[name]
        uv0 = fit.uv if name == "wsl-auto" else seq.truth[0]
        step = make(seq.images[0], uv0, seq, fit.depth)
        est = [uv0]
        confs = [np.ones(len(NAMES))]
        times = []
        cpu = []
        for im in seq.images[1:]:
            t0 = time.perf_counter()
            c0 = time.process_time()
            uv, cf = step(im)
            cpu.append(time.process_time() - c0)
            times.append(time.perf_counter() - t0)
            est.append(uv)
            confs.append(cf)
        ms = 1e3 * float(np.median(times))  # the median resists the shared machine's spikes
        cpu_ms = 1e3 * float(np.median(cpu))
        e = np.stack(est)
        ones = np.ones(len(NAMES))
        # scored from frame INIT_FRAMES on: frame 0 is the initialisation (the truth for wsl, ncc, mil)
        scored = slice(INIT_FRAMES, None)
        m = joint_metrics({s: Keypoints(s, "c", NAMES, u, c) for s, u, c in zip(seq.stamps, e, confs)},
                          {s: Keypoints(s, "c", NAMES, g, ones)
                           for s, g in zip(seq.stamps[scored], seq.truth[scored])})
        err = np.linalg.norm(e - seq.truth, axis=2)[scored]
        oe = err[occl[scored]]
        oe = oe[np.isfinite(oe)]
        rows.append({"case": seq.name, "tracker": name, "median": m["joint_err_px_median"],
                     "p90": m["joint_err_px_p90"],
                     "occl_p90": float(np.percentile(oe, 90)) if oe.size else float("nan"),
                     "occl_n": float(occl.sum()), "losses": m["joint_losses"], "ms": ms, "cpu_ms": cpu_ms,
                     "vis_p90": m["joint_err_px_p90_visible"], "hidden": m["joint_occluded_frames"],
                     "coverage": m["joint_coverage"],
                     **{f"p90_{n}": m[f"joint_err_px_p90_{n}"] for n in NAMES}})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="640x480", help="synthetic image size WxH")
    ap.add_argument("--frames", type=int, default=0, help="frames per synthetic sequence (0 = all)")
    ap.add_argument("--bags", nargs="*", type=Path, default=[], help="ground-truth bags instead")
    ap.add_argument("--trackers", nargs="+", choices=list(TRACKERS), default=list(TRACKERS),
                    help="trackers to run (default all)")
    ap.add_argument("--speed", nargs="+", default=["native"], choices=["native", "real"],
                    help="swing speeds of the synthetic cases: native, real (tour tempo 3, downswing 0.28 s)")
    ap.add_argument("--fps", type=float, nargs="+", default=[30.0], help="frame rates of the synthetic cases")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    w, h = (int(v) for v in args.size.lower().split("x"))
    seqs: Iterator[Sequence] = iter([bag_sequence(b) for b in args.bags]) if args.bags else \
        synth_sequences((w, h), args.frames or None, tuple(args.speed), tuple(args.fps))
    mil = "cv2.TrackerMIL.create" if hasattr(cv2, "TrackerMIL") else "missing"
    print(f"cv2 {cv2.__version__}, TrackerMIL: {mil}, cv2 threads: {cv2.getNumThreads()}")
    head = (f"{'case':34s} {'tracker':9s} {'median':>7s} {'p90':>7s} {'occl p90':>9s} {'losses':>7s} "
            f"{'vis p90':>8s} {'hidden':>7s} {'cover':>6s} {'ms/frame':>9s} {'cpu ms':>7s}   p90 per joint ("
            + ", ".join(NAMES) + ")")
    print(head)
    print("-" * len(head))
    templates_cache: dict[tuple[int, int], list] = {}
    for seq in seqs:
        hw = seq.images[0].shape[:2]
        if hw not in templates_cache:
            templates_cache[hw] = address_templates(NAMES, width=hw[1], height=hw[0])
        for r in run(seq, templates_cache[hw], args.trackers):
            per = " ".join(f"{r[f'p90_{n}']:5.1f}" for n in NAMES)
            print(f"{r['case']:34s} {r['tracker']:9s} {r['median']:7.2f} {r['p90']:7.2f} "
                  f"{r['occl_p90']:9.2f} {int(r['losses']):7d} {r['vis_p90']:8.2f} {int(r['hidden']):7d} "
                  f"{r['coverage']:6.3f} {r['ms']:9.2f} {r['cpu_ms']:7.2f}   {per}")
        print(f"{'':34s} ({len(seq.images)} frames, {int(occluded_knees(seq, 20.0 * hw[0] / 480).sum())} "
              "occluded knee-frames)")


if __name__ == "__main__":
    main()
