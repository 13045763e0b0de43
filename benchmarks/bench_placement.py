"""The whole graph from any camera placement: azimuth, camera height and tilt, distance.

A grid of synthetic swings (:mod:`golf_tracking.core.synth.synthesis`, 640x480, 30 fps, a phone-like
67-degree lens: focal 480 px, CameraInfo 5 % off): every azimuth 0..315 degrees in 45-degree steps (0 =
face-on, 90 = down the line, 180 = from behind the golfer's back) times camera heights 0.8 and 1.6 m and
tilts -10 and +10 degrees (pitch of the optical axis above the horizontal). Each case stands at the
nearest distance (3..8 m in 0.5 m steps) that keeps the whole swing (joints, grip and club head) at
least 10 px inside the image, as a person placing a tripod does. The four CMU subject-64 full swings
rotate across the grid (case k renders swing k mod 4).

Per case: ``golf-swing track`` (the graph in one process, the shipped models) and ``golf-swing eval``
against the bag's ground truth give the phases (frames off, address / top / impact / finish) and the
hands' median image error; the 3-D figures (MPJPE, PA-MPJPE, median reprojection error) come from the
motion fit replayed on the recorded tracker outputs with a leave-one-out model (built from the other
five shipped swings, as in bench_optimizer.py), so that the fitted swing is one the model never saw.
The placement the run estimated (swing.json "camera") is printed against the truth.

Summary: the share of phase events within 1 frame, the median of the hands' medians, the worst MPJPE
(named), all cases, the views from behind the golfer (azimuth 135..225) and the others separately, and
the cameras pitched toward the golfer (0.8 m looking up, 1.6 m looking down) apart from those pitched
past it (which stand 5.5-7 m away to keep the swing in the image, so the golfer is ~130 px tall).

    python benchmarks/bench_placement.py [--azimuths 0 45 ...] [--placements 0.8:10 1.6:-10 ...]
        [--swings 64_04 ...] [--textbook] [--keep DIR] [--json FILE]

``--textbook`` runs the two textbook views instead (face-on and down the line, camera 1.1 m level at
4 m, the default 601 px lens) for the side-by-side check that they do not get worse.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import bench_optimizer as bo  # this directory is on sys.path when run
import numpy as np

from golf_msgs_py import contract
from golf_tracking import swing_json
from golf_tracking.commands.synth import synthesize_to_bag
from golf_tracking.core.fit import FitConfig, ModelPoser, default_table
from golf_tracking.core.geometry.horizon import horizon_row, tilt_from_horizon
from golf_tracking.core.model.motion_model import build_model
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.runner import evaluate
from golf_tracking.pipeline import PipelineError, run_graph

SWINGS = ("64_04", "64_05", "64_07", "64_08")
AZIMUTHS = tuple(float(a) for a in range(0, 360, 45))
PLACEMENTS = ((0.8, 10.0), (0.8, -10.0), (1.6, 10.0), (1.6, -10.0))
FOCAL_PX = 480.0
DISTANCES = tuple(3.0 + 0.5 * k for k in range(11))
MIN_MARGIN_PX = 10.0
PHASES = ("address", "top", "impact", "finish")
BEHIND = (135.0, 225.0)


@dataclasses.dataclass(frozen=True)
class Placement:
    """One case of the grid: where the camera stands and which swing it films."""

    swing: str
    azimuth: float
    height: float | None  # m; None: the textbook 1.1 m
    tilt: float | None  # deg; None: aimed at the hips
    focal: float | None  # px; None: the default lens
    distance: float = 4.0

    @property
    def name(self) -> str:
        h = "1.1" if self.height is None else f"{self.height:g}"
        t = "aim" if self.tilt is None else f"{self.tilt:+g}"
        return f"{self.swing} az{self.azimuth:03.0f} h{h} t{t} d{self.distance:g}"

    def config(self) -> SynthConfig:
        extra: dict[str, Any] = {}
        if self.height is not None:
            extra["camera_height"] = self.height
        return SynthConfig(view=self.azimuth, tilt=self.tilt, focal=self.focal, distance=self.distance,
                           **extra)


def framed(p: Placement) -> Placement:
    """``p`` at the nearest distance of DISTANCES that frames the whole swing (the farthest if none)."""
    mocap = bo._swing(p.swing)
    for d in DISTANCES:
        q = dataclasses.replace(p, distance=d)
        if Synthesizer(mocap, q.config()).framing_margin() >= MIN_MARGIN_PX:
            return q
    return dataclasses.replace(p, distance=DISTANCES[-1])


def loo_fit(run_dir: Path, bag: Path, swing: str) -> dict[str, Any]:
    """The motion fit replayed on a run's recorded tracker outputs with the model left without
    ``swing`` (bench_optimizer.replay_case / run_case)."""
    case = bo.replay_case(str(run_dir), str(bag))
    poser = ModelPoser(build_model([bo._swing(k) for k in bo.SWINGS if k != swing], "full_swing"))
    if default_table(poser).names != default_table(case.poser).names:
        raise SystemExit("the leave-one-out model's observation table differs from the shipped one's")
    # the camera's tilt from the plate's horizon, as the motion_optimizer node finds it
    plate = next(iter(TruthData(bag).topic(contract.BACKGROUND.name).values()))
    row = horizon_row(plate)
    tilt = None if row is None else tilt_from_horizon(case.camera_nominal, row)
    return bo.run_case(dataclasses.replace(case, poser=poser), FitConfig(camera_tilt=tilt))


def camera_error(run_dir: Path, p: Placement, syn: Synthesizer) -> dict[str, float]:
    """Estimated placement (swing.json "camera") minus the truth: azimuth (wrapped), height, tilt."""
    path = run_dir / "swing.json"
    data = json.loads(path.read_text()) if path.is_file() else {}
    est = data.get("camera")
    nan = {"cam_az_err": math.nan, "cam_h_err": math.nan, "cam_tilt_err": math.nan}
    if not est:
        return nan
    true_h = syn.pose.center[2]
    axis = syn.pose.rotation[2]
    true_tilt = math.degrees(math.asin(float(axis[2])))
    daz = (float(est["azimuth_deg"]) - p.azimuth + 180.0) % 360.0 - 180.0
    return {
        "cam_az_err": daz,
        "cam_h_err": float(est["height_m"]) - float(true_h),
        "cam_tilt_err": float(est["tilt_deg"]) - true_tilt,
    }


def run_placement(p: Placement, work: Path) -> dict[str, Any]:
    """Render, track, evaluate and refit one case; returns its figures."""
    bag, out = work / f"{p.name.replace(' ', '_')}_bag", work / f"{p.name.replace(' ', '_')}_run"
    mocap = bo._swing(p.swing)
    synthesize_to_bag(mocap, bag, p.config())
    t0 = time.perf_counter()
    try:
        res = run_graph(bag, out, progress=False)
        swing_json.write(res.result_bag, out / "swing.json", str(bag), swing_json.input_stamps(bag))
    except PipelineError as exc:
        print(f"{p.name}: {str(exc).splitlines()[0]}", file=sys.stderr)
    track_s = time.perf_counter() - t0
    m = evaluate(RunData(out), TruthData(bag))
    fit = loo_fit(out, bag, p.swing)
    row: dict[str, Any] = {"case": p.name, "azimuth": p.azimuth, "height": p.height, "tilt": p.tilt,
                           "distance": p.distance, "track_s": track_s}
    for ph in PHASES:
        v = m.get(f"phase_err_frames_{ph}")
        row[ph] = math.inf if v is None else float(v)
    row["hands_px"] = float(m.get("hands_err_px_median") or math.nan)
    row["mpjpe_mm_shipped"] = float(m.get("mpjpe_mm") or math.nan)
    row["mpjpe_mm"] = fit["mpjpe_mm"]
    row["pa_mpjpe_mm"] = fit["pa_mpjpe_mm"]
    row["reproj_px"] = fit["reproj_px"]
    row.update(camera_error(out, p, Synthesizer(mocap, p.config())))
    return row


def _line(r: dict[str, Any]) -> str:
    ph = " ".join(f"{r[k]:3.0f}" for k in PHASES)
    return (f"{r['case']:32s} phases {ph}  hands {r['hands_px']:5.1f} px  MPJPE {r['mpjpe_mm']:6.1f}  "
            f"PA {r['pa_mpjpe_mm']:5.1f} mm  reproj {r['reproj_px']:5.1f} px  (shipped model "
            f"{r['mpjpe_mm_shipped']:6.1f})  camera err az {r['cam_az_err']:+6.1f} deg "
            f"h {r['cam_h_err']:+5.2f} m tilt {r['cam_tilt_err']:+5.1f} deg")


def summary(rows: list[dict[str, Any]], label: str) -> str:
    """One line over ``rows``: phases within 1 frame, hands, MPJPE (mean, worst named)."""
    if not rows:
        return f"{label}: no cases"
    errs = np.array([[r[k] for k in PHASES] for r in rows], dtype=np.float64)
    within = float(np.mean(errs <= 1.0))
    hands = float(np.nanmedian([r["hands_px"] for r in rows]))
    mp = np.array([r["mpjpe_mm"] for r in rows], dtype=np.float64)
    worst = rows[int(np.nanargmax(np.where(np.isfinite(mp), mp, np.inf)))]
    over = int(np.sum(~(mp <= 50.0)))
    return (f"{label} ({len(rows)} cases): phases within 1 frame {100 * within:.0f} % "
            f"({int(np.sum(errs <= 1.0))} of {errs.size}); hands median {hands:.1f} px (worst case "
            f"{np.nanmax([r['hands_px'] for r in rows]):.1f}); MPJPE mean {np.nanmean(mp):.1f} mm, "
            f"PA-MPJPE mean {np.nanmean([r['pa_mpjpe_mm'] for r in rows]):.1f} mm, worst "
            f"{worst['mpjpe_mm']:.1f} mm ({worst['case']}), {over} case(s) over 50 mm; camera az error "
            f"median |{np.nanmedian(np.abs([r['cam_az_err'] for r in rows])):.1f}| deg")


def toward(row: dict[str, Any]) -> bool:
    """A camera pitched toward the golfer: below the hips looking up, or above them looking down (or
    aimed at them); the others need a long distance to keep the swing in the image."""
    h, t = row.get("height"), row.get("tilt")
    return h is None or t is None or (h - 1.1) * t <= 0.0


def cases(args: argparse.Namespace) -> list[Placement]:
    """The grid of the arguments (module docstring), swings rotating over it."""
    if args.textbook:
        return [Placement(s, az, None, None, None) for s in args.swings for az in (0.0, 90.0)]
    grid = [(az, h, t) for az in args.azimuths for h, t in args.placements]
    return [framed(Placement(args.swings[k % len(args.swings)], az, h, t, FOCAL_PX))
            for k, (az, h, t) in enumerate(grid)]


def _placement(text: str) -> tuple[float, float]:
    try:
        h, t = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"placement must be HEIGHT_M:TILT_DEG, got {text!r}") from None
    return h, t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--azimuths", type=float, nargs="+", default=list(AZIMUTHS), metavar="DEG")
    ap.add_argument("--placements", type=_placement, nargs="+", default=list(PLACEMENTS),
                    metavar="H:TILT", help="camera height m : tilt deg (default: the 2 x 2 grid)")
    ap.add_argument("--swings", nargs="+", default=list(SWINGS), choices=SWINGS)
    ap.add_argument("--textbook", action="store_true", help="face-on and down the line at 1.1 m, level")
    ap.add_argument("--keep", type=Path, help="keep the bags and runs in this folder")
    ap.add_argument("--json", type=Path, help="write the rows to this file")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_placement_") as tmp:
        work = args.keep if args.keep is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for p in cases(args):
            r = run_placement(p, work)
            rows.append(r)
            print(_line(r), flush=True)
    print(summary(rows, "all"))
    print(summary([r for r in rows if BEHIND[0] <= r["azimuth"] <= BEHIND[1]], "from behind (135-225)"))
    print(summary([r for r in rows if not BEHIND[0] <= r["azimuth"] <= BEHIND[1]], "the others"))
    print(summary([r for r in rows if toward(r)], "aimed at the golfer (low looking up, high looking down)"))
    print(summary([r for r in rows if not toward(r)], "aimed past the golfer (far away to frame the swing)"))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
