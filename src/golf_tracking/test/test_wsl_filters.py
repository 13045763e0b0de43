"""Tests of the quadrature filter bank and phase data used by the WSL tracker."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.wsl_filters import (
    FilterBankConfig,
    filter_regions,
    phase_data,
    sample_bilinear,
    wrap_phase,
)


def _grating(k: np.ndarray, shape: tuple[int, int] = (64, 64), phase0: float = 0.3) -> np.ndarray:
    y, x = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float64)
    return np.cos(k[0] * x + k[1] * y + phase0)


def test_config_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="wavelength_px"):
        FilterBankConfig(wavelength_px=1.0)
    with pytest.raises(ValueError, match="n_orientations"):
        FilterBankConfig(n_orientations=0)
    with pytest.raises(ValueError, match="bandwidth_octaves"):
        FilterBankConfig(bandwidth_octaves=5.0)


def test_sigma_follows_bandwidth() -> None:
    narrow = FilterBankConfig(bandwidth_octaves=1.0)
    wide = FilterBankConfig(bandwidth_octaves=2.0)
    assert narrow.sigma_px > wide.sigma_px
    # One octave: sigma = 0.5622 wavelength (standard Gabor relation).
    assert narrow.sigma_px == pytest.approx(0.5622 * narrow.wavelength_px, rel=1e-3)


def test_constant_region_gives_zero_response() -> None:
    cfg = FilterBankConfig()
    resp = filter_regions(np.full((48, 48), 200.0), cfg)
    assert resp.shape == (cfg.n_orientations, 48, 48)
    assert np.abs(resp).max() < 1e-3


def test_grating_phase_is_linear_at_tuning_frequency() -> None:
    cfg = FilterBankConfig(wavelength_px=8.0, n_orientations=4)
    k = cfg.wave_vectors[1]  # 45 degrees
    img = _grating(k)
    resp = filter_regions(img[None], cfg)  # (1, F, H, W)
    pts = np.array([[[20.0, 30.0], [20.5, 30.25], [33.3, 21.7]]])
    val, dx, dy, inside = sample_bilinear(resp, pts)
    assert inside.all()
    phase, amp, grad = phase_data(val, dx, dy)
    # The tuned filter responds most; its phase equals the grating's phase and its gradient k.
    assert np.argmax(amp[0, :, 0]) == 1
    expected = wrap_phase(pts[0] @ k + 0.3)
    np.testing.assert_allclose(wrap_phase(phase[0, 1] - expected), 0.0, atol=0.03)
    np.testing.assert_allclose(grad[0, 1], np.broadcast_to(k, (3, 2)), atol=0.03)


def test_brightness_and_contrast_do_not_move_phase() -> None:
    rng = np.random.default_rng(3)
    img = rng.random((48, 48))
    cfg = FilterBankConfig()
    a = filter_regions(img[None], cfg)
    b = filter_regions((40.0 + 2.5 * img)[None], cfg)
    pts = rng.uniform(12, 36, (1, 50, 2))
    pa, *_ = phase_data(*sample_bilinear(a, pts)[:3])
    pb, *_ = phase_data(*sample_bilinear(b, pts)[:3])
    np.testing.assert_allclose(wrap_phase(pa - pb), 0.0, atol=1e-3)


def test_sample_bilinear_exact_on_grid_and_flags_outside() -> None:
    rng = np.random.default_rng(0)
    resp = (rng.random((2, 3, 10, 12)) + 1j * rng.random((2, 3, 10, 12))).astype(np.complex64)
    pts = np.array([[[3.0, 4.0], [11.0, 9.0], [-1.0, 2.0]], [[0.0, 0.0], [5.5, 2.0], [2.0, 12.0]]])
    val, _, _, inside = sample_bilinear(resp, pts)
    np.testing.assert_allclose(val[0, :, 0], resp[0, :, 4, 3], rtol=1e-6)
    np.testing.assert_allclose(val[0, :, 1], resp[0, :, 9, 11], rtol=1e-3)
    np.testing.assert_allclose(val[1, :, 1], 0.5 * (resp[1, :, 2, 5] + resp[1, :, 2, 6]), rtol=1e-5)
    assert inside.tolist() == [[True, True, False], [True, True, False]]


def test_wrap_phase_range() -> None:
    x = np.linspace(-20, 20, 1001)
    w = wrap_phase(x)
    assert np.all(w >= -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)


def test_filter_regions_rejects_bad_shape() -> None:
    with pytest.raises(ValueError, match="regions"):
        filter_regions(np.zeros(10), FilterBankConfig())
