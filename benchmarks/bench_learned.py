"""Learned person segmentation and BlazePose landmarks on synthetic swings.

Renders the three example-bag swings in memory (same swing, view, body scale and seed as bags/, at
--size) and runs, frame by frame and causally, PersonSegmenter (no plate) -> LandmarkTracker (crop from
the mask, then from the previous landmarks), plus the plate-based ForegroundModel and the fused mask for
comparison. Prints per case:

    mask IoU median / min (learned = selfie segmentation, pose = BlazePose's segmentation of its crop,
    plate, fused = plate + learned), ms/frame of segmentation and of landmarks,
    2-D error of every mapped joint (median / p90 px), all joints and the confident ones (>= 0.5),
    hands (grip) error, and BlazePose's world-landmark MPJPE after aligning the hip centres (mm).

Target: learned IoU >= 0.85 with the plate withheld.

    python benchmarks/bench_learned.py [--size 320x240] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from golf_tracking.core.landmarks.mapping import MAPPED_JOINTS, hands_point, joints_2d, joints_world
from golf_tracking.core.landmarks.tracker import LandmarkTracker
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import ForegroundModel, mask_iou
from golf_tracking.core.segmentation.learned import PersonSegmenter, fuse
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, parse_size

DATA = data_path("cmu_golf")
#: name -> (mocap file, view, body scale, seed): the example bags of bags/make_bags.sh.
CASES: dict[str, tuple[Path, str, float, int]] = {
    "face_on_driver": (DATA / "64_08.bvh", "face-on", 1.0, 1),
    "down_the_line": (DATA / "variant_rig/64_05.bvh", "down-the-line", 1.0, 2),
    "small_golfer": (DATA / "variant_rig/64_07.bvh", "face-on", 0.9, 3),
}
CONFIDENT = 0.5
POSE_THRESHOLD = 0.5  # BlazePose's segmentation: probability above which a pixel is the person


def _stats(values: list[float] | np.ndarray) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    return (float(np.median(v)), float(np.percentile(v, 90))) if v.size else (float("nan"),) * 2


def run_case(name: str, size: tuple[int, int]) -> dict[str, float]:
    """Flat figures of one case (keys as printed)."""
    path, view, scale, seed = CASES[name]
    cfg = SynthConfig(view=view, width=size[0], height=size[1], body_scale=scale, seed=seed)
    syn = Synthesizer(path, cfg)
    seg, tracker = PersonSegmenter(), LandmarkTracker()
    plate = ForegroundModel(background=syn.background)
    names = list(MAPPED_JOINTS)
    gidx = [JOINT_INDEX[n] for n in names]
    hips = [names.index("left_hip"), names.index("right_hip")]
    iou: dict[str, list[float]] = {"learned": [], "pose": [], "plate": [], "fused": []}
    t_seg, t_lm, err, conf, hand, mpjpe = [], [], [], [], [], []
    for f in syn.frames():
        t0 = time.perf_counter()
        s = seg.segment(f.image)
        t1 = time.perf_counter()
        pose = tracker.update(f.image, s.mask)
        t2 = time.perf_counter()
        t_seg.append(t1 - t0)
        t_lm.append(t2 - t1)
        pm = plate.apply(f.image)
        iou["learned"].append(mask_iou(s.mask, f.mask))
        iou["plate"].append(mask_iou(pm, f.mask))
        iou["fused"].append(mask_iou(fuse(pm, s.prob), f.mask))
        lm = pose.landmarks
        if lm is None:
            iou["pose"].append(0.0)
            continue
        iou["pose"].append(mask_iou(lm.person_probability(f.mask.shape) > POSE_THRESHOLD, f.mask))
        uv, c = joints_2d(lm, names)
        err.append(np.linalg.norm(uv - f.joints_px[gidx], axis=1))
        conf.append(c)
        hand.append(float(np.linalg.norm(hands_point(lm)[0] - f.club_px[0])))
        w, g = joints_world(lm, names), f.joints_cam[gidx]
        mpjpe.append(float(np.linalg.norm((w - w[hips].mean(0)) - (g - g[hips].mean(0)), axis=1).mean()))
    e, c = np.asarray(err), np.asarray(conf)
    out: dict[str, float] = {"frames": float(len(t_seg))}
    for kind, v in iou.items():
        out[f"iou_{kind}_median"], out[f"iou_{kind}_min"] = float(np.median(v)), float(np.min(v))
    out["ms_segmentation"] = 1000 * float(np.median(t_seg))
    out["ms_landmarks"] = 1000 * float(np.median(t_lm))
    out["joint_px_median"], out["joint_px_p90"] = _stats(e.ravel())
    out["confident_px_median"], out["confident_px_p90"] = _stats(e[c >= CONFIDENT])
    out["confident_fraction"] = float(np.mean(c >= CONFIDENT))
    for k, n in enumerate(names):
        out[f"px_median_{n}"], out[f"px_p90_{n}"] = _stats(e[:, k])
    out["hands_px_median"], out["hands_px_p90"] = _stats(hand)
    out["world_mpjpe_mm_median"] = 1000 * float(np.median(mpjpe))
    out["world_mpjpe_mm_mean"] = 1000 * float(np.mean(mpjpe))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x240", help="render size WxH (default 320x240, the bags')")
    ap.add_argument("--json", action="store_true", help="print one JSON object {case: figures}")
    args = ap.parse_args()
    size = parse_size(args.size)
    res = {name: run_case(name, size) for name in CASES}
    if args.json:
        print(json.dumps(res, sort_keys=True))
        return
    for name, r in res.items():
        print(f"{name} {args.size}, {r['frames']:.0f} frames")
        print("  mask IoU median/min: " + ", ".join(f"{k} {r[f'iou_{k}_median']:.3f}/{r[f'iou_{k}_min']:.3f}"
                                                    for k in ("learned", "pose", "plate", "fused")))
        print(f"  ms/frame: segmentation {r['ms_segmentation']:.1f}, landmarks {r['ms_landmarks']:.1f}")
        print(f"  joints px median/p90: all {r['joint_px_median']:.1f}/{r['joint_px_p90']:.1f}, confident "
              f"{r['confident_px_median']:.1f}/{r['confident_px_p90']:.1f} "
              f"({100 * r['confident_fraction']:.0f} %), "
              f"hands {r['hands_px_median']:.1f}/{r['hands_px_p90']:.1f}")
        print("  " + "  ".join(f"{n} {r[f'px_median_{n}']:.0f}/{r[f'px_p90_{n}']:.0f}"
                               for n in MAPPED_JOINTS))
        print(f"  world MPJPE (hip-centred) median {r['world_mpjpe_mm_median']:.0f} mm, "
              f"mean {r['world_mpjpe_mm_mean']:.0f} mm")


if __name__ == "__main__":
    main()
