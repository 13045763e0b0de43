"""Tests for the grouped-finite-difference least-squares solver."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.fit.solver import LeastSquaresProblem, SolverConfig, group_columns, solve

F = 3  # frames
M = 2  # shared parameters


def _toy(seed: int = 0) -> tuple[LeastSquaresProblem, np.ndarray]:
    """Shared a (M,) + per-frame (p_t, q_t); residuals per frame are non-linear in (a, p_t, q_t)."""
    rng = np.random.default_rng(seed)
    truth = rng.normal(size=M + 2 * F) * 0.5
    xs = np.linspace(-1, 1, 7)

    def model(x: np.ndarray) -> np.ndarray:  # (B, n) -> (B, F*7)
        a = x[:, :M]
        out = []
        for t in range(F):
            p, q = x[:, M + 2 * t], x[:, M + 2 * t + 1]
            out.append(np.sin(a[:, :1] * xs + p[:, None]) + a[:, 1:2] * q[:, None] * xs**2 + q[:, None] ** 3)
        return np.concatenate(out, axis=1)

    obs = model(truth[None])[0]

    def fun(x: np.ndarray) -> np.ndarray:
        return model(x) - obs

    sp = np.zeros((F * 7, M + 2 * F), dtype=bool)
    sp[:, :M] = True
    for t in range(F):
        sp[7 * t : 7 * t + 7, M + 2 * t : M + 2 * t + 2] = True
    # A weak linear prior tying q_0 to q_1 (exact Jacobian rows).
    lin_a = np.zeros((1, M + 2 * F))
    lin_a[0, M + 1], lin_a[0, M + 3] = 1e-3, -1e-3
    lin_b = np.array([1e-3 * (truth[M + 1] - truth[M + 3])])
    prob = LeastSquaresProblem(fun, sp, np.full(M + 2 * F, 0.1), lin_a, lin_b)
    return prob, truth


def test_groups_pack_block_diagonal_columns() -> None:
    prob, _ = _toy()
    sizes = sorted(len(g) for g in prob.groups)
    assert len(prob.groups) == M + 2  # 2 shared alone + 2 groups of F per-frame columns
    assert sizes == [1, 1, F, F]
    # No two columns in a group share a row.
    for g in prob.groups:
        assert (prob.sparsity[:, g].sum(axis=1) <= 1).all()


def test_grouped_jacobian_matches_dense_finite_differences() -> None:
    prob, truth = _toy()
    x = truth + 0.1
    jac = prob.jacobian(x, None, 1e-5)
    dense = np.empty_like(jac)
    r0 = prob.residuals(x)
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = 1e-7
        dense[:, j] = (prob.residuals(x + e) - r0) / 1e-7
    np.testing.assert_allclose(jac, dense, atol=1e-4)


@pytest.mark.parametrize("method", ["lm-budget", "trf", "lm"])
def test_solve_recovers_truth(method: str) -> None:
    prob, truth = _toy(3)
    x0 = truth + np.random.default_rng(4).normal(size=truth.size) * 0.1
    cfg = SolverConfig(method=method, max_nfev=100, max_njev=60, ftol=1e-14, xtol=1e-12, gtol=1e-14)
    res = solve(prob, x0, cfg)
    np.testing.assert_allclose(res.x, truth, atol=1e-5)
    assert res.cost < 1e-12 and res.success


def test_bad_input() -> None:
    prob, truth = _toy()
    with pytest.raises(ValueError, match="x0 must have shape"):
        solve(prob, truth[:-1], SolverConfig())
    with pytest.raises(ValueError, match="non-finite"):
        solve(prob, truth * np.nan, SolverConfig())
    with pytest.raises(ValueError, match="'lm' supports only"):
        SolverConfig(method="lm", loss="huber")
    with pytest.raises(ValueError, match="sparsity must be"):
        group_columns(np.zeros(3, dtype=bool))


def test_lm_budget_respects_its_jacobian_budget_and_bounds() -> None:
    prob, truth = _toy(5)
    x0 = truth + 0.2
    one = solve(prob, x0, SolverConfig(max_njev=1))
    assert one.njev == 1 and one.cost < 0.5 * float(prob.residuals(x0) @ prob.residuals(x0))
    lo = np.full(truth.size, -np.inf)
    lo[0] = truth[0] + 0.1  # the optimum is outside: the solution sits on the bound
    prob.lower, prob.upper = lo, np.full(truth.size, np.inf)
    res = solve(prob, x0, SolverConfig(max_njev=20))
    assert res.x[0] == pytest.approx(lo[0]) and res.success
