"""Tests of the quadrature filter bank and phase data used by the WSL tracker."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from golf_tracking.core.joints.filters import (
    FilterBankConfig,
    band_side,
    demodulated_phase,
    demodulated_phase_gradient,
    filter_regions,
    filter_regions_demodulated,
    filter_spectra,
    phase_data,
    sample_bilinear,
    sample_values,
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
    val, dx, dy, inside = sample_bilinear(resp, pts[..., 0], pts[..., 1])
    assert inside.all()
    phase, amp, gx, gy = phase_data(val, dx, dy)
    # The tuned filter responds most; its phase equals the grating's phase and its gradient k.
    assert np.argmax(amp[0, :, 0]) == 1
    expected = wrap_phase(pts[0] @ k + 0.3)
    np.testing.assert_allclose(wrap_phase(phase[0, 1] - expected), 0.0, atol=0.03)
    np.testing.assert_allclose(gx[0, 1], k[0], atol=0.03)
    np.testing.assert_allclose(gy[0, 1], k[1], atol=0.03)


def test_brightness_and_contrast_do_not_move_phase() -> None:
    rng = np.random.default_rng(3)
    img = rng.random((48, 48))
    cfg = FilterBankConfig()
    a = filter_regions(img[None], cfg)
    b = filter_regions((40.0 + 2.5 * img)[None], cfg)
    pts = rng.uniform(12, 36, (1, 50, 2))
    pa, *_ = phase_data(*sample_bilinear(a, pts[..., 0], pts[..., 1])[:3])
    pb, *_ = phase_data(*sample_bilinear(b, pts[..., 0], pts[..., 1])[:3])
    np.testing.assert_allclose(wrap_phase(pa - pb), 0.0, atol=1e-3)


def test_sample_bilinear_exact_on_grid_and_flags_outside() -> None:
    rng = np.random.default_rng(0)
    resp = (rng.random((2, 3, 10, 12)) + 1j * rng.random((2, 3, 10, 12))).astype(np.complex64)
    pts = np.array([[[3.0, 4.0], [11.0, 9.0], [-1.0, 2.0]], [[0.0, 0.0], [5.5, 2.0], [2.0, 12.0]]])
    val, _, _, inside = sample_bilinear(resp, pts[..., 0], pts[..., 1])
    np.testing.assert_allclose(sample_values(resp, pts[..., 0], pts[..., 1]), val, rtol=1e-6)
    np.testing.assert_allclose(val[0, :, 0], resp[0, :, 4, 3], rtol=1e-6)
    np.testing.assert_allclose(val[0, :, 1], resp[0, :, 9, 11], rtol=1e-3)
    np.testing.assert_allclose(val[1, :, 1], 0.5 * (resp[1, :, 2, 5] + resp[1, :, 2, 6]), rtol=1e-5)
    assert inside.tolist() == [[True, True, False], [True, True, False]]


def test_wrap_phase_range() -> None:
    x = np.linspace(-20, 20, 1001)
    w = wrap_phase(x)
    assert np.all(w >= -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)
    y = x.copy()
    assert wrap_phase(y, inplace=True) is y
    np.testing.assert_array_equal(y, w)
    assert wrap_phase(x) is not x and wrap_phase([4.0])[0] == pytest.approx(4.0 - 2.0 * np.pi)
    with pytest.raises(ValueError, match="float64"):
        wrap_phase(np.zeros(3, np.float32), inplace=True)


def _blurred_noise(n: int, count: int = 1, seed: int = 4) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = rng.random((count, n, n)).astype(np.float32)
    return np.stack([cv2.GaussianBlur(im, (0, 0), 1.0) * 255.0 for im in img])


def _exact_responses(img: np.ndarray, cfg: FilterBankConfig, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(F, P) band-limited responses of ``img`` (N, N) at arbitrary points (the DFT evaluated there)."""
    n = img.shape[0]
    spec = np.fft.fft2(img.astype(np.float64))
    w = 2.0 * np.pi * np.fft.fftfreq(n)
    ex = np.exp(1j * w[None, :] * x[:, None])  # (P, N) along x
    ey = np.exp(1j * w[None, :] * y[:, None])
    g = filter_spectra(cfg, (n, n)).astype(np.complex128)
    return np.einsum("fyx,py,px->fp", spec[None] * g, ey, ex) / n**2


def test_demodulated_responses_equal_the_full_ones_on_their_grid() -> None:
    cfg = FilterBankConfig()
    img = _blurred_noise(54, 3)
    full = filter_regions(img, cfg)
    dem = filter_regions_demodulated(img, cfg, (27, 27))  # 2 px grid: exact on even pixels
    assert dem.band.shape == (3, cfg.n_orientations, 27, 27) and dem.step == (2.0, 2.0)
    ys, xs = np.mgrid[0:54:2, 0:54:2]
    carrier = np.exp(1j * (dem.carrier[:, 0, None, None] * xs + dem.carrier[:, 1, None, None] * ys))
    err = np.abs(dem.band * carrier - full[..., ::2, ::2]).max() / np.abs(full).max()
    assert err < 1e-3  # float32 transforms and the filter tail outside a half band (6.7e-4 of the peak)


def test_demodulated_phase_interpolates_better_than_the_full_responses() -> None:
    """Bilinear interpolation of the demodulated signal on the default 1.5 px band grid against the
    exact band-limited responses at random sub-pixel points, and against bilinear interpolation of
    the full-resolution responses (0.025 vs 0.038 rad rms measured)."""
    cfg = FilterBankConfig()
    img = _blurred_noise(54)
    rng = np.random.default_rng(0)
    x = rng.uniform(12, 40, 300)
    y = rng.uniform(12, 40, 300)
    exact = _exact_responses(img[0], cfg, x, y)
    dem = filter_regions_demodulated(img, cfg)
    assert dem.band.shape[-2:] == (36, 36)  # 1.5 px grid
    phase, amp = demodulated_phase(dem, x[None], y[None])
    phase_g, amp_g, gx, gy = demodulated_phase_gradient(dem, x[None], y[None])
    np.testing.assert_allclose(phase_g, phase, atol=1e-9)
    np.testing.assert_allclose(amp_g, amp, rtol=1e-6)
    full = sample_values(filter_regions(img, cfg), x[None], y[None])[0]
    ref = np.angle(exact)
    sel = np.abs(exact) > 0.15 * np.abs(exact).mean()

    def rms(p: np.ndarray) -> float:
        return float(np.sqrt(np.mean(wrap_phase(p - ref)[sel] ** 2)))

    dem_err, full_err = rms(phase[0]), rms(np.angle(full))
    assert dem_err < 0.03 and dem_err < 0.8 * full_err, (dem_err, full_err)
    np.testing.assert_allclose(amp[0][sel], np.abs(exact)[sel], rtol=0.25)
    # Phase gradient: close to the tuning wave vector where the phase is regular.
    k = cfg.wave_vectors[:, :, None]
    regular = sel & (np.hypot(gx[0] - k[:, 0], gy[0] - k[:, 1]) < 0.3)
    assert regular.mean() > 0.5


def test_band_side_and_bad_band() -> None:
    # Smallest 2^a 3^b giving at most the spacing; the full grid when the spacing is below 1 px.
    assert [band_side(n, 1.5) for n in (50, 54, 40, 64)] == [36, 36, 27, 48]
    assert band_side(50, 2.0) == 27 and band_side(30, 0.75) == 30
    # never past the region: 42 px at 1.125 px needs 38 samples, the next 2^a 3^b (48) would not fit
    assert band_side(42, 1.125) == 42
    with pytest.raises(ValueError, match="band grid"):
        filter_regions_demodulated(np.zeros((1, 20, 20)), FilterBankConfig(), (24, 24))
    with pytest.raises(ValueError, match="regions"):
        filter_regions_demodulated(np.zeros(10), FilterBankConfig())


def test_filter_regions_rejects_bad_shape() -> None:
    with pytest.raises(ValueError, match="regions"):
        filter_regions(np.zeros(10), FilterBankConfig())
