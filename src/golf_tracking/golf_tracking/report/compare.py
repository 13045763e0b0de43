"""``DIR/compare.html``: two runs side by side, time-aligned on their key postures, and their metric
differences (what ``golf-swing compare RUN_A RUN_B --out DIR`` writes).

Alignment: run B's frames are mapped onto run A's frame axis by the piecewise-linear map that sends each
key posture both runs detected to A's frame of it (linear extrapolation beyond the first and last
common posture, with the slope of the nearest segment). With fewer than two common postures the runs are
aligned on their first frame and the page says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from golf_msgs_py import contract
from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.metrics.swing import METRIC_INFO, SwingCurves
from golf_tracking.report.figures import PHASE_COLOURS, png, postures
from golf_tracking.report.html import fmt, img, note, page, section, table
from golf_tracking.report.overlay import write_overlay
from golf_tracking.report.run import RunView, image_bag, load_run


@dataclass(frozen=True)
class Alignment:
    """B's frames on A's axis: ``b_on_a`` (T_B,) float64 frames of A; ``postures`` the key postures used."""

    b_on_a: FloatArray
    postures: tuple[str, ...]


def align(a: RunView, b: RunView) -> Alignment:
    """The key-posture time alignment of B onto A (see the module docstring)."""
    common = tuple(p for p in contract.PHASES if p in a.phases and p in b.phases)
    fb = np.arange(b.frames, dtype=np.float64)
    if len(common) < 2:
        return Alignment(fb, common)
    xb = np.array([b.phases[p] for p in common], dtype=np.float64)
    xa = np.array([a.phases[p] for p in common], dtype=np.float64)
    out = np.interp(fb, xb, xa)
    lo, hi = fb < xb[0], fb > xb[-1]
    out[lo] = xa[0] + (fb[lo] - xb[0]) * (xa[1] - xa[0]) / max(xb[1] - xb[0], 1e-9)
    out[hi] = xa[-1] + (fb[hi] - xb[-1]) * (xa[-1] - xa[-2]) / max(xb[-1] - xb[-2], 1e-9)
    return Alignment(out, common)


def _curves_figure(a: RunView, ca: SwingCurves | None, b: RunView, cb: SwingCurves | None,
                   al: Alignment) -> bytes:
    fig = Figure(figsize=(11, 7.2))
    axes = fig.subplots(2, 2).ravel()
    picks = (
        ("turn (deg)", (("shoulder_turn_deg", None, "shoulder"), ("hip_turn_deg", None, "hip"),
                        ("x_factor_deg", None, "X-factor"))),
        ("hand speed (m/s)", (("hand_speed_mps", None, "grip speed"),)),
        ("head since address (m)", (("head_m", 0, "sway (toward target)"), ("head_m", 2, "lift"))),
        ("pelvis since address (m)", (("pelvis_m", 0, "sway (toward target)"), ("pelvis_m", 1, "thrust"))),
    )
    fa = np.arange(a.frames, dtype=np.float64)
    for ax, (ylab, lines) in zip(axes, picks):
        for k, (attr, col, lab) in enumerate(lines):
            colour = f"C{k}"
            for curves, x, style, who in ((ca, fa, "-", "A"), (cb, al.b_on_a, "--", "B")):
                if curves is None:
                    continue
                y = getattr(curves, attr)
                ax.plot(x, y if col is None else y[:, col], style, color=colour, label=f"{lab} ({who})")
        for p, f in a.phases.items():
            ax.axvline(f, color=PHASE_COLOURS[p], lw=1, ls=":")
        ax.set_ylabel(ylab)
        ax.set_xlabel("frame of run A (B aligned on the key postures)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return png(fig)


def metric_differences(a: dict[str, float], b: dict[str, float]) -> list[list[str]]:
    """[metric, A, B, B - A, unit] for every metric either run has."""
    names = list(METRIC_INFO) + sorted((set(a) | set(b)) - set(METRIC_INFO))
    rows = []
    for n in names:
        unit = METRIC_INFO.get(n, ("", ""))[0]
        va, vb = a.get(n, float("nan")), b.get(n, float("nan"))
        rows.append([n, fmt(va, unit), fmt(vb, unit), fmt(vb - va, unit), unit])
    return rows


def _postures(view: RunView, input_bag: Path | None, title: str) -> bytes:
    kept = write_overlay(view, image_bag(view, input_bag), view.run_dir, keep=tuple(view.phases.values()),
                         video=False).kept
    return postures(view, {f: d for f, (_, d) in kept.items()}, title)


def write_compare(run_a: str | Path, run_b: str | Path, out_dir: str | Path, *, handedness: str = "right",
                  input_a: str | Path | None = None, input_b: str | Path | None = None) -> Path:
    """Write ``out_dir/compare.html`` for two finished runs; returns its path (ReportError as
    :func:`golf_tracking.report.run.load_run`)."""
    a, b = load_run(run_a), load_run(run_b)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    al = align(a, b)
    how = (f"aligned on {', '.join(al.postures)}" if len(al.postures) >= 2 else
           "fewer than two common key postures: aligned on the first frame")
    parts = [
        section("Key postures",
                img(_postures(a, Path(input_a) if input_a else None, f"A: {a.source}"), "postures of A"),
                img(_postures(b, Path(input_b) if input_b else None, f"B: {b.source}"), "postures of B")),
        section("Curves", img(_curves_figure(a, a.curves(handedness), b, b.curves(handedness), al),
                              "aligned curves"), note(f"B {how}. Solid: A, dashed: B.")),
        section("Metrics", table(["metric", "A", "B", "B - A", "unit"], metric_differences(
            a.metrics_for(handedness), b.metrics_for(handedness)), numeric=(1, 2, 3)),
                note("Definitions: docs/METRICS.md.")),
    ]
    sub = f"A = {a.run_dir} ({a.source}), B = {b.run_dir} ({b.source}); B {how}"
    path = out / "compare.html"
    path.write_text(page("Golf swing comparison", sub, parts), encoding="utf-8")
    return path
