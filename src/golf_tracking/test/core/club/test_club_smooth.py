"""Robust hands fit along the shaft (core/club/smooth.py): RANSAC quadratic over a few frames, and the
along-shaft correction that leaves the shaft line alone."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.club.smooth import correct_along_shaft, evaluate_quadratic, robust_quadratic


def _arc(t: np.ndarray) -> np.ndarray:
    """Hands on a quadratic path (px), as over a few frames of a swing."""
    return np.stack([300.0 + 12.0 * t - 0.8 * t**2, 200.0 - 5.0 * t + 0.5 * t**2], axis=1)


def test_fit_ignores_along_shaft_slips() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(-4.0, 4.0)  # 4 past frames, this one, 3 ahead
    p = _arc(t) + rng.normal(0.0, 1.0, (len(t), 2))
    p[2] += [40.0, 25.0]  # a single-frame slip
    p[5] += [-30.0, 10.0]  # and another
    fit = robust_quadratic(t, p, tol=8.0)
    assert fit is not None
    coef, inl = fit
    assert inl.tolist() == [True, True, False, True, True, False, True, True]
    for k in (2, 5):  # the slipped frames' fit is where the hands are
        assert np.linalg.norm(evaluate_quadratic(coef, t, t[k]) - _arc(t[k : k + 1])[0]) < 3.0


def test_no_fit_without_agreement_and_bad_input() -> None:
    rng = np.random.default_rng(4)
    t = np.arange(6.0)
    assert robust_quadratic(t, rng.uniform(0, 400, (6, 2)), tol=4.0) is None  # nothing agrees
    assert robust_quadratic(t[:3], _arc(t[:3]), tol=4.0) is None  # fewer frames than min_inliers
    with pytest.raises(ValueError, match="min_inliers"):
        robust_quadratic(t, _arc(t), tol=4.0, min_inliers=2)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        robust_quadratic(t, _arc(t)[:, :1], tol=4.0)


def test_correction_moves_along_the_shaft_only() -> None:
    hands, head = np.array([100.0, 100.0]), np.array([200.0, 100.0])  # a horizontal shaft
    got = correct_along_shaft(hands, head, np.array([130.0, 95.0]))
    assert got == pytest.approx([130.0, 100.0])  # the line stays; only the position along it moves
