"""Damped least squares over a window: scipy's trust-region / Levenberg-Marquardt with a cheap Jacobian.

The objective is split in two parts (see :class:`LeastSquaresProblem`):

* a non-linear part evaluated on a *batch* of states at once, ``(B, n) -> (B, r)``, with a declared
  sparsity pattern ``(r, n)`` bool. Its Jacobian is computed by forward differences in which columns whose
  rows do not overlap are perturbed together (Curtis-Powell-Reid column grouping). In a window each
  frame's data residuals depend on the shared alpha and on that frame's own mu_t and G_t only, so the
  ``7 f`` per-frame columns collapse to 7 groups, and all groups go through the model in ONE batched
  evaluation;
* a linear part ``A x - b`` (the priors) whose Jacobian ``A`` is exact and free.

:func:`solve` is the product's minimiser; anything with its signature (the :class:`Minimiser` protocol)
can replace it in the fitter (``MotionFitter(..., minimiser=...)``), e.g. a sampling method that only
evaluates ``problem.fun`` and the linear rows on batches of states.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.config import setting
from golf_tracking.core.fit.errors import FitError

__all__ = ["LeastSquaresProblem", "Minimiser", "SolveResult", "SolverConfig", "group_columns", "solve"]

BatchFn = Callable[[FloatArray], FloatArray]


def group_columns(sparsity: NDArray[np.bool_]) -> list[NDArray[np.intp]]:
    """Partition columns into groups with pairwise disjoint row supports (greedy colouring).

    ``sparsity``: (r, n) bool, True where residual i may depend on parameter j. Columns are visited densest
    first, which keeps the shared (dense) columns alone and packs the block-diagonal ones.
    """
    sp = np.asarray(sparsity, dtype=bool)
    if sp.ndim != 2:
        raise FitError(f"sparsity must be (r, n) bool, got shape {sp.shape}")
    order = np.argsort(-sp.sum(axis=0), kind="stable")
    groups: list[list[int]] = []
    used: list[NDArray[np.bool_]] = []
    for j in order:
        col = sp[:, j]
        for g, u in zip(groups, used):
            if not (u & col).any():
                g.append(int(j))
                u |= col
                break
        else:
            groups.append([int(j)])
            used.append(col.copy())
    return [np.array(sorted(g), dtype=np.intp) for g in groups]


@dataclass(frozen=True)
class SolverConfig:
    """Solver settings.

    method: 'lm-budget' (this module's Levenberg-Marquardt with a fixed budget of Jacobians, the
    default: a warm-started window needs one or two steps, and scipy's methods evaluate a Jacobian at
    the last accepted point even when they stop there), 'trf' (scipy trust region, supports robust
    losses and bounds) or 'lm' (scipy / MINPACK Levenberg-Marquardt, no bounds).
    max_nfev: most residual evaluations per window for the scipy methods (Jacobians not counted).
    max_njev: Jacobians per window for 'lm-budget' (each followed by up to ``max_tries`` steps).
    damping: initial Marquardt damping (relative to diag(J^T J)) of 'lm-budget'.
    ftol, xtol, gtol: scipy's termination tolerances.
    fd_step: forward-difference step, in units of each parameter's x_scale.
    loss, f_scale: scipy robust loss on the non-linear rows ('linear' for 'lm').
    """

    method: str = "lm-budget"
    max_nfev: int = 12
    max_njev: int = setting(
        2, "Jacobians (Levenberg-Marquardt steps) per window", lo=1, hi=100, read_only=False,
        param="max_jacobians",
    )
    max_tries: int = 4
    damping: float = 1e-3
    ftol: float = 1e-4
    xtol: float = 1e-4
    gtol: float = 1e-6
    fd_step: float = 1e-3
    loss: str = "linear"
    f_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.method not in ("lm-budget", "trf", "lm"):
            raise FitError(f"SolverConfig.method must be 'lm-budget', 'trf' or 'lm', got {self.method!r}")
        if self.method == "lm-budget" and self.loss != "linear":
            raise FitError("SolverConfig: method 'lm-budget' supports only loss='linear'")
        if self.max_njev < 1 or self.max_tries < 1:
            raise FitError(
                f"SolverConfig: max_njev and max_tries must be >= 1, got {self.max_njev}, {self.max_tries}"
            )
        if self.loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
            raise FitError(f"SolverConfig.loss {self.loss!r} is not a scipy least_squares loss")
        if self.method == "lm" and self.loss != "linear":
            raise FitError("SolverConfig: method 'lm' supports only loss='linear'")
        if self.max_nfev < 1:
            raise FitError(f"SolverConfig.max_nfev must be >= 1, got {self.max_nfev}")
        for name in ("ftol", "xtol", "gtol", "fd_step", "f_scale", "damping"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise FitError(f"SolverConfig.{name} must be positive and finite, got {v}")


@dataclass
class LeastSquaresProblem:
    """``r(x) = [fun(x); A x - b]`` for a state x ``(n,)``.

    fun: batched non-linear residuals ``(B, n) -> (B, r)`` float64 (already weighted).
    sparsity: (r, n) bool dependency pattern of ``fun``.
    x_scale: (n,) typical change of each parameter (rad, m, ...), used for steps and scaling.
    lin_a, lin_b: (p, n) and (p,) linear residual rows (priors); may have p = 0.
    lower, upper: (n,) bounds (only used by 'trf'); +-inf for none.
    """

    fun: BatchFn
    sparsity: NDArray[np.bool_]
    x_scale: FloatArray
    lin_a: FloatArray
    lin_b: FloatArray
    lower: FloatArray | None = None
    upper: FloatArray | None = None
    groups: list[NDArray[np.intp]] = field(default_factory=list)

    def __post_init__(self) -> None:
        n = self.x_scale.shape[0]
        if self.sparsity.ndim != 2 or self.sparsity.shape[1] != n:
            raise FitError(f"sparsity must be (r, {n}), got {self.sparsity.shape}")
        if self.lin_a.shape != (self.lin_b.shape[0], n):
            raise FitError(f"lin_a must be ({self.lin_b.shape[0]}, {n}), got {self.lin_a.shape}")
        if not self.groups:
            self.groups = group_columns(self.sparsity)
        # group of each column (groups partition the columns), to fill the Jacobian in one operation
        self._column_group = np.full(n, -1, dtype=np.intp)
        for gi, g in enumerate(self.groups):
            self._column_group[g] = gi
        if (self._column_group < 0).any():
            raise FitError("LeastSquaresProblem: the column groups do not cover every column")

    @property
    def n(self) -> int:
        return int(self.x_scale.shape[0])

    def residuals(self, x: FloatArray) -> FloatArray:
        """Full residual vector (r + p,) at x (n,)."""
        f = self.fun(x[None])[0]
        return np.concatenate([f, self.lin_a @ x - self.lin_b])

    def jacobian(self, x: FloatArray, f0: FloatArray | None, step: float) -> FloatArray:
        """(r + p, n) Jacobian by grouped forward differences plus the exact linear rows."""
        n = self.n
        h = step * self.x_scale
        xs = np.repeat(x[None], len(self.groups) + (1 if f0 is None else 0), axis=0)
        for gi, g in enumerate(self.groups):
            xs[gi, g] += h[g]
        fs = self.fun(xs)
        base = fs[-1] if f0 is None else f0
        out = np.empty((fs.shape[1] + self.lin_a.shape[0], n))
        # column j is its group's difference, divided by its own step, where its rows may depend on it
        d = (fs[self._column_group] - base).T / h
        np.copyto(out[: fs.shape[1]], np.where(self.sparsity, d, 0.0))
        out[fs.shape[1] :] = self.lin_a
        return out


@dataclass(frozen=True)
class SolveResult:
    """Outcome of one window fit."""

    x: FloatArray
    cost: float  # 0.5 * sum of squared residuals at x
    residuals: FloatArray
    nfev: int
    njev: int
    success: bool
    message: str
    seconds: float


class Minimiser(Protocol):
    """Minimises ``0.5 |r(x)|^2`` of a problem from a warm start x0 (n,) within its bounds:
    :func:`solve`'s signature."""

    def __call__(self, problem: LeastSquaresProblem, x0: FloatArray, config: SolverConfig) -> SolveResult:
        ...


def solve(problem: LeastSquaresProblem, x0: FloatArray, config: SolverConfig) -> SolveResult:
    """Minimise ``0.5 |r(x)|^2`` from ``x0`` (warm start) with scipy.optimize.least_squares."""
    x0 = np.asarray(x0, dtype=np.float64).copy()
    if x0.shape != (problem.n,):
        raise FitError(f"x0 must have shape ({problem.n},), got {x0.shape}")
    if not np.isfinite(x0).all():
        raise FitError("x0 has non-finite entries")
    t0 = time.process_time()
    n_fun = problem.sparsity.shape[0]
    cache: dict[str, FloatArray] = {}

    def fun(x: FloatArray) -> FloatArray:
        r = problem.residuals(x)
        cache["x"], cache["r"] = x.copy(), r
        return r

    def jac(x: FloatArray, *_: object) -> FloatArray:
        f0 = cache["r"][:n_fun] if "x" in cache and np.array_equal(cache["x"], x) else None
        return problem.jacobian(x, f0, config.fd_step)

    lo = problem.lower if problem.lower is not None else np.full(problem.n, -np.inf)
    hi = problem.upper if problem.upper is not None else np.full(problem.n, np.inf)
    if config.method == "lm-budget":
        return _lm_budget(problem, x0, lo, hi, config, t0)
    if config.method == "trf":
        # Strictly inside the bounds, as scipy requires.
        eps = 1e-9 * np.maximum(1.0, np.abs(x0))
        x0 = np.minimum(np.maximum(x0, lo + eps), hi - eps)
        res = least_squares(
            fun,
            x0,
            jac=jac,
            method="trf",
            x_scale=problem.x_scale,
            bounds=(lo, hi),
            ftol=config.ftol,
            xtol=config.xtol,
            gtol=config.gtol,
            max_nfev=config.max_nfev,
            loss=config.loss,
            f_scale=config.f_scale,
            tr_solver="exact",
        )
    else:
        res = least_squares(
            fun,
            x0,
            jac=jac,
            method="lm",
            x_scale=problem.x_scale,
            ftol=config.ftol,
            xtol=config.xtol,
            gtol=config.gtol,
            max_nfev=config.max_nfev,
        )
    r = res.fun
    return SolveResult(
        x=np.asarray(res.x),
        cost=0.5 * float(r @ r),
        residuals=np.asarray(r),
        nfev=int(res.nfev),
        njev=int(res.njev or 0),
        success=bool(res.status > 0),
        message=str(res.message),
        seconds=time.process_time() - t0,
    )


def _lm_budget(
    problem: LeastSquaresProblem, x0: FloatArray, lo: FloatArray,
    hi: FloatArray, config: SolverConfig, t0: float
) -> SolveResult:
    """Levenberg-Marquardt with Marquardt's diagonal scaling, bounds by projection, at most
    ``max_njev`` Jacobians; every step is accepted only if it lowers the cost."""
    n_fun = problem.sparsity.shape[0]
    x = np.clip(x0, lo, hi)
    r = problem.residuals(x)
    cost = 0.5 * float(r @ r)
    nfev, njev = 1, 0
    lam = config.damping
    message = "Jacobian budget used"
    success = True
    xs = problem.x_scale
    while njev < config.max_njev:
        jac = problem.jacobian(x, r[:n_fun], config.fd_step) * xs  # columns in x_scale units
        njev += 1
        a = jac.T @ jac
        g = jac.T @ r
        if float(np.abs(g).max(initial=0.0)) < config.gtol:
            message = "gradient below gtol"
            break
        diag = np.maximum(np.diag(a), 1e-12 * max(1.0, float(np.diag(a).max(initial=0.0))))
        accepted = False
        for _ in range(config.max_tries):
            try:
                step = -np.linalg.solve(a + lam * np.diag(diag), g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = np.clip(x + step * xs, lo, hi)
            r_new = problem.residuals(x_new)
            nfev += 1
            c_new = 0.5 * float(r_new @ r_new)
            if np.isfinite(c_new) and c_new < cost:
                accepted = True
                reduction = (cost - c_new) / max(cost, 1e-300)
                x, r, cost = x_new, r_new, c_new
                lam = max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        if not accepted:
            message = "no step lowered the cost"
            r0 = problem.residuals(x0)
            success = cost < 0.5 * float(r0 @ r0) or njev > 1
            break
        if reduction < config.ftol:
            message = "relative cost reduction below ftol"
            break
    return SolveResult(
        x=x,
        cost=cost,
        residuals=r,
        nfev=nfev,
        njev=njev,
        success=success,
        message=message,
        seconds=time.process_time() - t0,
    )
