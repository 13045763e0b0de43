"""``DIR/report.html`` and ``DIR/overlay.*`` of one run (what ``golf-swing track`` and ``golf-swing report``
write).

The page shows, from the run's own output (swing.json and the result bag) and its input images: the
four key postures with the fitted skeleton, club and 2-D joints drawn; the 3-D swing from above and
from the side with the hand path; the club shaft over the swing; mu_t per frame; the turn, X-factor,
hand-speed, head and segment-speed curves; the metrics table (units and meanings from
:data:`golf_tracking.core.metrics.swing.METRIC_INFO`); and where each stage was unsure.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from golf_msgs_py import contract
from golf_tracking.report.figures import (
    body_curves,
    club_trajectory,
    confidence,
    mu_curve,
    postures,
    swing_3d,
)
from golf_tracking.report.html import img, metric_rows, note, page, section, table
from golf_tracking.report.overlay import Overlay, write_overlay
from golf_tracking.report.run import RunView, image_bag, load_run


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`write_report` wrote: the page, the overlay video (None without images) and its codec."""

    html: Path
    overlay: Path | None
    codec: str


def ranges(frames: np.ndarray) -> str:
    """'3-7, 12, 20-21' for sorted frame indices; 'none' when empty."""
    f = [int(x) for x in frames]
    if not f:
        return "none"
    out, start = [], f[0]
    for a, b in zip(f, f[1:] + [None]):
        if b is None or b != a + 1:
            out.append(f"{start}" if start == a else f"{start}-{a}")
            start = b if b is not None else a
    return ", ".join(out)


def confidence_rows(view: RunView) -> list[list[str]]:
    """[stage, frames ok / T, where it was unsure] per tracker stage."""
    t = view.frames
    club_miss = np.flatnonzero(view.club_conf <= 0)
    rows = [["club shaft (club_tracker)", f"{t - club_miss.size}/{t}", f"missed: {ranges(club_miss)}"]]
    for k, name in enumerate(view.joint_names_2d):
        lost = np.flatnonzero(view.joints_conf[:, k] <= 0)
        rows.append([f"2-D {name} (joint_tracker)", f"{t - lost.size}/{t}", f"lost: {ranges(lost)}"])
    nofit = np.flatnonzero(~np.isfinite(view.joints_3d).all(axis=(1, 2)))
    rows.append(["3-D fit (motion_optimizer)", f"{t - nofit.size}/{t}", f"no fit: {ranges(nofit)}"])
    res = view.residual
    if np.isfinite(res).any():
        med = float(np.nanmedian(res))
        high = np.flatnonzero(res > 2.0 * med)
        rows.append(["fit residual (total)", f"median {med:.3f}, max {float(np.nanmax(res)):.3f}",
                     f"above twice the median: {ranges(high)}"])
    missing = [p for p in contract.PHASES if p not in view.phases]
    rows.append(["key postures (club_tracker)", f"{len(view.phases)}/{len(contract.PHASES)}",
                 f"not detected: {', '.join(missing) or 'none'}"])
    return rows


def camera_line(camera: dict[str, Any] | None) -> str:
    """One line on where the camera stood (swing.json "camera"), or '' when the fit gave none."""
    if not camera:
        return ""
    az = float(camera["azimuth_deg"])
    near = min(((abs((az - a + 180.0) % 360.0 - 180.0), n) for a, n in _VIEWS), key=lambda x: x[0])
    view = near[1] if near[0] <= 15.0 else f"between {_between(az)}"
    return (f"camera: azimuth {az:.0f} deg ({view}), {float(camera['height_m']):.2f} m high, tilt "
            f"{float(camera['tilt_deg']):+.1f} deg, {float(camera['distance_m']):.1f} m away")


_VIEWS = ((0.0, "face-on"), (90.0, "down the line"), (180.0, "from behind"), (270.0, "from the target side"))


def _between(az: float) -> str:
    k = int(az // 90.0) % 4
    return f"{_VIEWS[k][1]} and {_VIEWS[(k + 1) % 4][1]}"


def _video(overlay: Overlay, out_dir: Path) -> str:
    if overlay.path is None:
        return note("No overlay video: the run's images were not found (record them with "
                    "--record-images, or give the input bag).")
    rel = overlay.path.relative_to(out_dir) if overlay.path.is_relative_to(out_dir) else overlay.path
    mime = "video/webm" if overlay.path.suffix == ".webm" else "video/mp4"
    return (f'<video controls preload="metadata"><source src="{rel}" type="{mime}"></video>'
            + note(f"{rel}: {overlay.codec}, {overlay.frames} frames at the input rate"))


def report_sections(view: RunView, kept: dict[int, tuple[np.ndarray, np.ndarray]],
                    handedness: str = "right") -> list[str]:
    """Every section of the single-run page except the video."""
    curves = view.curves(handedness)
    drawn = {f: d for f, (_, d) in kept.items()}
    adr = view.phases.get("address")
    background = kept[adr][0] if adr is not None and adr in kept else (
        next(iter(kept.values()))[0] if kept else None)
    return [
        section("Key postures", img(postures(view, drawn), "key postures"),
                note("Fitted skeleton (projected with the run's camera) in yellow, club shaft in red, "
                     "2-D tracked joints in blue.")),
        section("3-D swing", img(swing_3d(view, curves), "3-D swing from above and from the side")),
        section("Club shaft", img(club_trajectory(view, background), "club shaft trajectory")),
        section("Swing time mu_t", img(mu_curve(view), "mu_t per frame")),
        section("Body curves", img(body_curves(view, curves), "turns, hand speed, head, speeds")),
        section("Metrics", table(["metric", "value", "unit", "meaning"],
                                 metric_rows(view.metrics_for(handedness)), numeric=(1,)),
                note(f"Lead side: {'left' if handedness == 'right' else 'right'} ({handedness}-handed "
                     "golfer). Definitions: docs/METRICS.md.")),
        section("Confidence", img(confidence(view), "per-stage confidence"),
                table(["stage", "frames", "where it was unsure"], confidence_rows(view))),
    ]


def write_report(run_dir: str | Path, input_bag: str | Path | None = None, *, handedness: str = "right",
                 video: bool = True) -> ReportFiles:
    """Write ``run_dir/report.html`` (and the overlay video when ``video`` and the images are found);
    ReportError when run_dir is not a finished run."""
    out = Path(run_dir)
    view = load_run(out)
    bag = image_bag(view, input_bag)
    overlay = write_overlay(view, bag, out, keep=tuple(view.phases.values()), video=video)
    phases = ", ".join(f"{p} {f}" for p, f in view.phases.items()) or "none detected"
    sub = f"{view.source}: {view.frames} frames at {view.fps:.2f} fps; key postures (frame): {phases}"
    cam = camera_line(json.loads((out / "swing.json").read_text(encoding="utf-8")).get("camera"))
    sub += f"; {cam}" if cam else ""
    parts = ([section("Overlay video", _video(overlay, out))] if video else []) + report_sections(
        view, overlay.kept, handedness)
    path = out / "report.html"
    path.write_text(page("Golf swing report", sub, parts), encoding="utf-8")
    return ReportFiles(path, overlay.path, overlay.codec)
