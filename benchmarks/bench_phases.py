"""Noise floor of the swing-phase detector: the TRUE club of every shipped full swing (CMU subject 64,
face-on and down-the-line, 30 and 60 fps, projected from the synthesizer's geometry, nothing rendered)
with seeded Gaussian noise added to the hands, through ``core/phases.py:PhaseDetector`` in frame order.

Prints, per noise level (px, at the given image size), the fraction of (case, seed) runs with each phase
event within 1 frame at 30 fps and within 2 frames at 60 fps of the truth keyposes
(``core/keyposes.py``), with and without the true shaft angle (the detector uses it for impact), and
the per-case errors on the noise-free club. This says whether issue 4's phase target is reachable at a
given hands error; white noise is kinder than the tracker's errors, which come in runs.

``--speed native real`` adds the same swings re-timed to tour speed (tempo 3, downswing 0.28 s:
``SWING_SPEEDS``), one block of rows per speed.

    python benchmarks/bench_phases.py [--noise 0 1 2 4 6] [--seeds 20] [--size 640x480]
                                      [--speed native real]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from bench_club import SWINGS  # the same four swings (this directory is on sys.path when run)
from numpy.typing import NDArray

from golf_tracking.core.club.phases import PHASES, PhaseDetector
from golf_tracking.core.synth.synthesis import SWING_SPEEDS, SynthConfig, Synthesizer

VIEWS = ("face-on", "down-the-line")


def true_club(
    mocap: Path, view: str, fps: float, width: int, height: int, speed: str = "native"
) -> tuple[NDArray[np.float64], NDArray[np.int64], dict[str, int]]:
    """(N, 2, 2) px true club (grip, head) per frame, (N,) stamps, truth key frames."""
    cfg = SynthConfig(view=view, fps=fps, width=width, height=height, seed=0, **SWING_SPEEDS[speed])
    syn = Synthesizer(mocap, cfg)
    club = np.array([syn.camera.project(syn.geometry(float(t)).club_cam) for t in syn.times])
    return club, syn.stamps_ns, dict(syn.phase_frames)


def shaft_angle(club: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unwrapped image angle (rad) of the grip -> head direction, as the club tracker reports it."""
    d = club[:, 1] - club[:, 0]
    return np.asarray(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))


def detect(
    hands: NDArray[np.float64],
    angle: NDArray[np.float64] | None,
    stamps: NDArray[np.int64],
    fps: float,
    height: int,
) -> dict[str, int]:
    """Key frames the streaming detector emits (phase -> frame)."""
    det = PhaseDetector(fps, height)
    events = []
    for i, s in enumerate(stamps):
        a = float("nan") if angle is None else float(angle[i])
        events += det.update(i, int(s), hands[i], a)
    events += det.finish_stream()
    return {ev.phase: ev.index for ev in events}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 1.0, 2.0, 4.0, 6.0])
    ap.add_argument("--seeds", type=int, default=20, help="noise draws per case and level")
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--speed", nargs="+", default=["native"], choices=list(SWING_SPEEDS),
                    help="swing speeds (blocks of rows): native, real (tour tempo 3, downswing 0.28 s)")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    for speed in a.speed:
        print(f"\n## {speed} speed")
        report(speed, a, w, h)


def report(speed: str, a: argparse.Namespace, w: int, h: int) -> None:
    """The per-case and per-noise-level rows of one swing speed."""
    cases = [
        (sw, view, fps, *true_club(path, view, fps, w, h, speed))
        for sw, path in SWINGS.items()
        for view in VIEWS
        for fps in (30.0, 60.0)
    ]
    print("noise-free true club, errors a/t/i/f (frames), hands only | hands + true shaft angle:")
    for sw, view, fps, club, stamps, truth in cases:
        row = []
        for angle in (None, shaft_angle(club)):
            got = detect(club[:, 0], angle, stamps, fps, h)
            row.append("/".join(str(abs(got[p] - truth[p])) if p in got else "-" for p in PHASES))
        print(f"  {sw} {view:13s} {fps:2.0f} fps  {row[0]:12s} | {row[1]}")
    print(f"\nfraction within 1 frame at 30 fps (8 cases x {a.seeds} seeds) | within 2 frames at 60 fps")
    print(
        "hands noise px  angle   "
        + " ".join(f"{p:>8s}" for p in PHASES)
        + "   | "
        + " ".join(f"{p:>8s}" for p in PHASES)
    )
    for sigma in a.noise:
        for with_angle in (False, True):
            ok: dict[float, dict[str, list[bool]]] = {f: {p: [] for p in PHASES} for f in (30.0, 60.0)}
            for k, (_, _, fps, club, stamps, truth) in enumerate(cases):
                angle = shaft_angle(club) if with_angle else None
                tol = 1 if fps == 30.0 else 2
                for seed in range(a.seeds if sigma > 0 else 1):
                    noise = np.random.default_rng([seed, k]).normal(0.0, sigma, club[:, 0].shape)
                    got = detect(club[:, 0] + noise, angle, stamps, fps, h)
                    for p in PHASES:
                        ok[fps][p].append(p in got and abs(got[p] - truth[p]) <= tol)
            print(
                f"{sigma:14.1f}  {'true' if with_angle else 'none':5s}  "
                + " ".join(f"{np.mean(ok[30.0][p]):8.2f}" for p in PHASES)
                + "   | "
                + " ".join(f"{np.mean(ok[60.0][p]):8.2f}" for p in PHASES),
                flush=True,
            )


if __name__ == "__main__":
    main()
