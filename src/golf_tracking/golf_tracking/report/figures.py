"""The report's figures as PNG bytes (matplotlib, Agg canvas: no display, no pyplot state).

Each function takes a :class:`golf_tracking.report.run.RunView` (and what it needs besides) and returns
one PNG. Golfer coordinates (the 3-D views) are metres along (toward the target, toward the ball, up)
from the pelvis at address (:mod:`golf_tracking.core.metrics.kinematics`); times are frame indices of
the input, key postures marked by vertical lines.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from golf_msgs_py import contract
from golf_tracking.core.arrays import FloatArray, UInt8Array
from golf_tracking.core.metrics.swing import SEQUENCE, SwingCurves
from golf_tracking.core.mocap.skeleton import BONES, JOINT_INDEX
from golf_tracking.report.run import RunView

PHASE_COLOURS = {"address": "tab:green", "top": "tab:orange", "impact": "tab:red", "finish": "tab:purple"}
DPI = 100


def png(fig: Figure) -> bytes:
    """The figure rendered as PNG bytes."""
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _mark_phases(ax: Axes, phases: dict[str, int], label: bool = True) -> None:
    for p, f in phases.items():
        ax.axvline(f, color=PHASE_COLOURS.get(p, "grey"), lw=1, ls="--", label=p if label else None)


def _legend(ax: Axes, loc: Literal["best", "upper right"] = "best") -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc=loc)


def _empty(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="grey")
    ax.set_xticks([])
    ax.set_yticks([])


def _rgb(bgr: UInt8Array) -> UInt8Array:
    return np.ascontiguousarray(bgr[:, :, ::-1])


def postures(view: RunView, drawn: dict[int, UInt8Array], title: str = "") -> bytes:
    """The four key postures side by side (frames with the run's estimates drawn, BGR)."""
    fig = Figure(figsize=(12, 3.4))
    axes = fig.subplots(1, len(contract.PHASES))
    for ax, p in zip(axes, contract.PHASES):
        f = view.phases.get(p)
        if f is not None and f in drawn:
            ax.imshow(_rgb(drawn[f]))
            ax.set_title(f"{p} (frame {f})")
            ax.axis("off")
        else:
            _empty(ax, f"{p}: not detected" if f is None else f"{p}: no image")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return png(fig)


def golfer_points(view: RunView, curves: SwingCurves) -> FloatArray:
    """(T, J, 3) fitted joints in golfer coordinates, m (see the module docstring)."""
    origin = view.joints_3d[curves.address_index, JOINT_INDEX["pelvis"]]
    return curves.axes.coordinates(view.joints_3d - origin)


def _stick(ax: Axes, pose: FloatArray, dims: tuple[int, int], colour: str, label: str) -> None:
    for n, (a, b) in enumerate(BONES):
        ax.plot(pose[[a, b], dims[0]], pose[[a, b], dims[1]], color=colour, lw=1.5,
                label=label if n == 0 else None)


def swing_3d(view: RunView, curves: SwingCurves | None) -> bytes:
    """The fitted 3-D swing from above and from the side (face-on), key-posture skeletons + hand path."""
    fig = Figure(figsize=(11, 4.6))
    top, side = fig.subplots(1, 2)
    if curves is None:
        for ax in (top, side):
            _empty(ax, "no 3-D fit of the address frame")
        return png(fig)
    g = golfer_points(view, curves)
    grip = curves.grip_m
    for ax, dims, name, ylab in ((top, (0, 1), "from above", "toward the ball (m)"),
                                 (side, (0, 2), "from the side (face-on)", "up (m)")):
        for p, f in view.phases.items():
            if np.isfinite(g[f]).all():
                _stick(ax, g[f], dims, PHASE_COLOURS[p], p)
        ax.plot(grip[:, dims[0]], grip[:, dims[1]], color="black", lw=1, label="hand path")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(name)
        ax.set_xlabel("toward the target (m)")
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
    _legend(top, loc="best")
    fig.tight_layout()
    return png(fig)


def club_trajectory(view: RunView, background: UInt8Array | None) -> bytes:
    """The club shaft (hands -> club head) of every frame where it was found, coloured by frame."""
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    if background is not None:
        ax.imshow(_rgb(background), alpha=0.55)
    ok = np.isfinite(view.hands_px).all(axis=1) & np.isfinite(view.club_head_px).all(axis=1)
    if not ok.any():
        _empty(ax, "the club was never found")
        return png(fig)
    idx = np.flatnonzero(ok)
    segments = list(np.stack([view.hands_px[idx], view.club_head_px[idx]], axis=1))  # (2, 2) each
    shafts = LineCollection(segments, cmap="viridis", linewidths=1.2)
    shafts.set_array(idx.astype(np.float64))
    ax.add_collection(shafts)
    fig.colorbar(shafts, ax=ax, label="frame")
    ax.plot(view.hands_px[:, 0], view.hands_px[:, 1], color="white", lw=1, ls=":")
    if view.camera is not None:
        ax.set_xlim(0, view.camera.width)
        ax.set_ylim(view.camera.height, 0)
    else:
        ax.invert_yaxis()
    ax.set_title(f"club shaft over the swing ({int(ok.sum())} of {view.frames} frames)")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    fig.tight_layout()
    return png(fig)


def mu_curve(view: RunView) -> bytes:
    """The fitted normalised swing time mu_t (and the club tracker's initial guess) per frame."""
    fig = Figure(figsize=(8, 3.4))
    ax = fig.subplots()
    frames = np.arange(view.frames)
    if np.isfinite(view.mu).any():
        ax.plot(frames, view.mu, ".-", label="fitted mu_t")
    if np.isfinite(view.mu_init).any():
        ax.plot(frames, view.mu_init, color="grey", lw=1, label="initial mu (club tracker)")
    _mark_phases(ax, view.phases)
    ax.set_xlabel("frame")
    ax.set_ylabel("mu (normalised swing time)")
    ax.grid(alpha=0.3)
    _legend(ax)
    fig.tight_layout()
    return png(fig)


def body_curves(view: RunView, curves: SwingCurves | None) -> bytes:
    """Hip and shoulder turn and X-factor, hand speed, head position and segment speeds per frame."""
    fig = Figure(figsize=(11, 7.2))
    axes = fig.subplots(2, 2).ravel()
    if curves is None:
        for ax in axes:
            _empty(ax, "no 3-D fit of the address frame")
        return png(fig)
    f = np.arange(view.frames)
    series: Sequence[tuple[Axes, str, list[tuple[FloatArray, str]]]] = (
        (axes[0], "turn (deg, + = away from the target)",
         [(curves.shoulder_turn_deg, "shoulder turn"), (curves.hip_turn_deg, "hip turn"),
          (curves.x_factor_deg, "X-factor")]),
        (axes[1], "hand speed (m/s)", [(curves.hand_speed_mps, "grip speed")]),
        (axes[2], "head displacement since address (m)",
         [(curves.head_m[:, 0], "toward the target (sway)"), (curves.head_m[:, 1], "toward the ball"),
          (curves.head_m[:, 2], "up (lift)")]),
        (axes[3], "angular speed (deg/s)", [(curves.segment_speeds_dps[s], s) for s in SEQUENCE]),
    )
    for ax, ylab, lines in series:
        for y, lab in lines:
            ax.plot(f, y, label=lab)
        _mark_phases(ax, view.phases, label=False)
        ax.set_ylabel(ylab)
        ax.set_xlabel("frame")
        ax.grid(alpha=0.3)
        _legend(ax)
    fig.tight_layout()
    return png(fig)


def confidence(view: RunView) -> bytes:
    """Where the trackers were unsure: club confidence, 2-D joints tracked, fit residual, per frame."""
    fig = Figure(figsize=(11, 5.6))
    a, b, c = fig.subplots(3, 1, sharex=True)
    f = np.arange(view.frames)
    a.bar(f, view.club_conf, color=np.where(view.club_conf > 0, "tab:blue", "tab:red"), width=0.9)
    miss = np.flatnonzero(view.club_conf <= 0)
    if miss.size:
        a.plot(miss, np.zeros(miss.size), "rx", label="club missed")
    a.set_ylabel("club conf.")
    a.set_ylim(0, 1.05)
    tracked = (view.joints_conf > 0).sum(axis=1)
    b.step(f, tracked, where="mid", label="2-D joints tracked")
    b.set_ylim(-0.2, len(view.joint_names_2d) + 0.2)
    b.set_ylabel(f"joints (of {len(view.joint_names_2d)})")
    c.plot(f, view.residual, ".-", color="tab:purple")
    nofit = np.flatnonzero(~np.isfinite(view.joints_3d).all(axis=(1, 2)))
    if nofit.size:
        c.plot(nofit, np.zeros(nofit.size), "kx", label="no 3-D fit")
    c.set_ylabel("fit residual")
    c.set_xlabel("frame")
    for ax in (a, b, c):
        _mark_phases(ax, view.phases, label=False)
        ax.grid(alpha=0.3)
        _legend(ax, loc="upper right")
    fig.tight_layout()
    return png(fig)
