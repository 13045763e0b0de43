"""The paper's central claim, tested: deterministic window fit vs an annealed particle filter.

The annealed particle filter (APF) of Deutscher, Blake & Reid (CVPR 2000) runs over exactly the same
state (the window's alpha, mu_t, G_t, scale), the same objective (every data term and prior of
:class:`golf_tracking.core.fit.objective.WindowObjective`, as the energy E = 0.5 |r|^2) and the same inputs
as the product's deterministic fit (:class:`golf_tracking.core.fit.fitter.MotionFitter`): only the
minimiser differs (the fitter's public ``minimiser`` parameter). Both start from the same initialisation
of the first frame (the deterministic one, ``init_minimiser``) so that the comparison is about
tracking; each later window starts from the previous estimates (constant-velocity prediction), as in the
product.

APF per window, with N particles and M layers: particles = prediction + Gaussian diffusion (std =
``--spread`` x the solver's x_scale); then for m = 1..M: weights w_i ~ exp(-beta_m E_i) with beta_m
found by bisection so that the particle survival rate sum(w)^2 / (N sum(w^2)) equals ``--survival``
(0.5 as in the paper); resample; diffuse with the covariance shrunk by the survival rate at each layer.
The estimate is the weighted mean of the last layer. Energies of all particles are evaluated in one
batched call (the same vectorised objective the Jacobian uses), so the APF is not handicapped by Python
overhead.

Printed: MPJPE, PA-MPJPE and CPU ms per frame for the deterministic fit and the APF at several particle
counts, side by side in one run (same machine load), on one leave-one-out swing and view.

Usage: python benchmarks/particle_filter.py [--swing 64_08] [--view face-on] [--particles 50 200 600]
       [--layers 8] [--spread 0.3] [--frames 30]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_optimizer as bo  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from golf_tracking.core.fit import (  # noqa: E402
    FitConfig,
    LeastSquaresProblem,
    MotionFitter,
    SolverConfig,
    SolveResult,
    default_table,
)
from golf_tracking.core.metrics import pose3d as m3  # noqa: E402

Array = NDArray[np.float64]


class AnnealedParticleFilter:
    """Window minimiser (:class:`golf_tracking.core.fit.solver.Minimiser`) that is an annealed particle
    filter; plugged into :class:`MotionFitter` as its tracking ``minimiser`` (the first frame keeps the
    deterministic initialisation, ``init_minimiser``)."""

    def __init__(self, *, particles: int, layers: int, survival: float, spread: float, seed: int) -> None:
        self.particles = particles
        self.layers = layers
        self.survival = survival
        self.spread = spread
        self.rng = np.random.default_rng(seed)
        self.evaluations = 0

    def __call__(self, problem: LeastSquaresProblem, x0: Array, config: SolverConfig) -> SolveResult:
        t0 = time.process_time()
        n, d = self.particles, x0.size
        lo = problem.lower if problem.lower is not None else np.full(d, -np.inf)
        hi = problem.upper if problem.upper is not None else np.full(d, np.inf)
        lo_c = np.where(np.isfinite(lo), lo, -1e9)
        hi_c = np.where(np.isfinite(hi), hi, 1e9)
        std = self.spread * problem.x_scale
        x = np.clip(x0 + self.rng.normal(size=(n, d)) * std, lo_c, hi_c)
        x[0] = x0  # keep the prediction itself as one hypothesis
        w = np.full(n, 1.0 / n)
        for _ in range(self.layers):
            e = self._energy(problem, x)
            beta = _beta_for_survival(e, self.survival)
            logw = -beta * (e - e.min())
            w = np.exp(logw)
            w /= w.sum()
            idx = self.rng.choice(n, size=n, p=w)
            std = std * np.sqrt(self.survival)  # diffusion shrinks with the survival rate
            x = np.clip(x[idx] + self.rng.normal(size=(n, d)) * std, lo_c, hi_c)
        e = self._energy(problem, x)
        beta = _beta_for_survival(e, self.survival)
        w = np.exp(-beta * (e - e.min()))
        w /= w.sum()
        est = w @ x
        r = problem.residuals(est)
        return SolveResult(
            x=est,
            cost=0.5 * float(r @ r),
            residuals=r,
            nfev=(self.layers + 1) * n,
            njev=0,
            success=True,
            message="annealed particle filter",
            seconds=time.process_time() - t0,
        )

    def _energy(self, problem: LeastSquaresProblem, x: Array) -> Array:
        """(N,) energies 0.5 |r|^2 of states x (N, n), in one batched evaluation."""
        f = problem.fun(x)
        p = x @ problem.lin_a.T - problem.lin_b
        self.evaluations += x.shape[0]
        return np.asarray(0.5 * ((f * f).sum(axis=1) + (p * p).sum(axis=1)))


def _beta_for_survival(e: Array, target: float) -> float:
    """beta such that the survival rate (sum w)^2 / (N sum w^2) of w = exp(-beta (e - min e)) is target."""
    e = e - e.min()
    n = e.size

    def rate(beta: float) -> float:
        w = np.exp(-beta * e)
        return float(w.sum() ** 2 / (n * (w * w).sum()))

    lo, hi = 0.0, 1.0
    while rate(hi) > target and hi < 1e12:
        hi *= 4.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if rate(mid) > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def run(fitter: MotionFitter, case: bo.Case) -> dict[str, Any]:
    p, cpu = bo.track(fitter, case)
    fitted, with_truth = m3.frame_coverage(p, case.truth)  # the errors average the fitted frames
    return {
        "fitted": f"{fitted}/{with_truth}",
        "mpjpe": 1000 * m3.mpjpe(p, case.truth),
        "pa": 1000 * m3.pa_mpjpe(p, case.truth),
        "ms": 1000 * cpu / len(case.inputs),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--swing", default="64_08", choices=list(bo.SWINGS))
    ap.add_argument("--view", default="face-on")
    ap.add_argument("--particles", type=int, nargs="+", default=[50, 200, 600])
    ap.add_argument("--layers", type=int, default=8)
    ap.add_argument("--survival", type=float, default=0.5)
    ap.add_argument("--spread", type=float, default=0.3, help="prediction diffusion, in x_scale units")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    case_args = argparse.Namespace(
        loo=True,
        fps=30.0,
        body_scale=1.06,
        focal_error=0.05,
        noise_px=2.0,
        mu_bias=0.03,
        inputs="truth",
        max_frames=args.frames,
        seed=args.seed,
    )
    case = bo.make_case(args.swing, args.view, case_args)
    table = default_table(case.poser)
    cfg = FitConfig()
    print(
        f"# deterministic fit vs annealed particle filter: {args.swing} {args.view}, leave-one-out, "
        f"{len(case.inputs)} frames, {args.layers} layers, survival {args.survival}",
        flush=True,
    )
    det = run(MotionFitter(case.poser, case.camera_nominal, table, cfg), case)
    rows = [("deterministic (product)", det)]
    print(
        f"deterministic: MPJPE {det['mpjpe']:.1f} mm  PA {det['pa']:.1f} mm  {det['ms']:.1f} ms/frame",
        flush=True,
    )
    for n in args.particles:
        apf = AnnealedParticleFilter(
            particles=n, layers=args.layers, survival=args.survival, spread=args.spread, seed=args.seed
        )
        fitter = MotionFitter(case.poser, case.camera_nominal, table, cfg, minimiser=apf)
        r = run(fitter, case)
        rows.append((f"APF {n} particles x {args.layers} layers", r))
        print(
            f"APF N={n}: MPJPE {r['mpjpe']:.1f} mm  PA {r['pa']:.1f} mm  {r['ms']:.1f} ms/frame", flush=True
        )
    print("\n| minimiser | MPJPE (mm) | PA-MPJPE (mm) | CPU ms/frame | CPU vs deterministic "
          "| frames fitted |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, r in rows:
        print(f"| {name} | {r['mpjpe']:.1f} | {r['pa']:.1f} | {r['ms']:.1f} | {r['ms'] / det['ms']:.1f}x | "
              f"{r['fitted']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
