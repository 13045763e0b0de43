"""Quadrature band-pass filters and the phase data they give, for the WSL appearance tracker.

Jepson, Fleet & El-Maraghi, "Robust Online Appearance Models for Visual Tracking", IEEE PAMI 25(10),
2003, model a region's appearance by the *phase* of band-pass quadrature filter responses: phase is
nearly invariant to contrast and brightness changes and, where it is stable, its spatial gradient is
close to the filter's tuning frequency, which makes it a good datum for sub-pixel motion. This module
holds the filter side of that: a bank of complex (analytic) Gabor filters, defined in the frequency
domain and applied with one FFT per region of interest, bilinear sampling of the responses at warped
template points, and the phase / amplitude / phase-gradient of those samples.

Conventions: images and regions of interest are ``(H, W)`` float arrays, pixel ``(row, col)``;
points are ``(x, y) = (col, row)`` in the region's pixel grid; wave vectors ``(kx, ky)`` in rad/px;
phases in radians wrapped to ``[-pi, pi]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
import scipy.fft as sfft

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex64]


@dataclass(frozen=True)
class FilterBankConfig:
    """Complex Gabor bank: one scale, ``n_orientations`` orientations over [0, pi).

    ``bandwidth_octaves`` is the full width at half height of the radial frequency response; 1.5
    octaves keeps the spatial support short (sigma ~ 0.39 wavelength) so small regions suffice.
    """

    wavelength_px: float = 8.0
    n_orientations: int = 4
    bandwidth_octaves: float = 1.5

    def __post_init__(self) -> None:
        if not 3.0 <= self.wavelength_px <= 64.0:
            raise ValueError(f"wavelength_px must be in [3, 64], got {self.wavelength_px}")
        if not 1 <= self.n_orientations <= 16:
            raise ValueError(f"n_orientations must be in [1, 16], got {self.n_orientations}")
        if not 0.5 <= self.bandwidth_octaves <= 3.0:
            raise ValueError(f"bandwidth_octaves must be in [0.5, 3], got {self.bandwidth_octaves}")

    @property
    def sigma_px(self) -> float:
        """Spatial standard deviation of the Gaussian envelope, px."""
        b = 2.0**self.bandwidth_octaves
        return float(self.wavelength_px * np.sqrt(np.log(2.0) / 2.0) / np.pi * (b + 1.0) / (b - 1.0))

    @property
    def support_px(self) -> int:
        """Half-width (px) within which a region border corrupts the response (2.5 sigma)."""
        return int(np.ceil(2.5 * self.sigma_px))

    @property
    def wave_vectors(self) -> FloatArray:
        """``(F, 2)`` tuning wave vectors ``(kx, ky)``, rad/px."""
        k = 2.0 * np.pi / self.wavelength_px
        theta = np.arange(self.n_orientations) * np.pi / self.n_orientations
        return np.stack([k * np.cos(theta), k * np.sin(theta)], axis=1)


@lru_cache(maxsize=32)
def _spectra(config: FilterBankConfig, shape: tuple[int, int]) -> ComplexArray:
    """``(F, H, W)`` complex64 frequency responses of the bank on an ``shape`` FFT grid.

    Each filter is a Gaussian centred on its wave vector minus a scaled Gaussian at DC, so the
    response to a constant region is exactly zero (brightness offsets do not move the phase).
    """
    h, w = shape
    wy = 2.0 * np.pi * np.fft.fftfreq(h)[:, None]
    wx = 2.0 * np.pi * np.fft.fftfreq(w)[None, :]
    s2 = config.sigma_px**2
    out = np.empty((config.n_orientations, h, w), np.complex64)
    dc = np.exp(-0.5 * s2 * (wx**2 + wy**2))
    for f, (kx, ky) in enumerate(config.wave_vectors):
        g = np.exp(-0.5 * s2 * ((wx - kx) ** 2 + (wy - ky) ** 2))
        out[f] = g - np.exp(-0.5 * s2 * (kx**2 + ky**2)) * dc
    out.setflags(write=False)
    return out


def filter_regions(regions: npt.NDArray[np.floating], config: FilterBankConfig) -> ComplexArray:
    """Complex responses ``(..., F, H, W)`` complex64 of the bank to ``regions`` ``(..., H, W)``.

    Circular convolution: responses within ``config.support_px`` of the border are unreliable.
    """
    if regions.ndim < 2 or min(regions.shape[-2:]) < 4:
        raise ValueError(f"regions must be (..., H, W) with H, W >= 4, got shape {regions.shape}")
    spec = sfft.fft2(regions.astype(np.float32, copy=False), axes=(-2, -1))
    spectra = _spectra(config, (int(regions.shape[-2]), int(regions.shape[-1])))
    resp: ComplexArray = sfft.ifft2(spec[..., None, :, :] * spectra, axes=(-2, -1))
    return resp


def sample_bilinear(
    responses: ComplexArray, points: FloatArray
) -> tuple[ComplexArray, ComplexArray, ComplexArray, npt.NDArray[np.bool_]]:
    """Bilinear samples of ``responses`` ``(J, F, H, W)`` at ``points`` ``(J, N, 2)`` (x, y) px.

    Returns ``(value, d_dx, d_dy, inside)``: values and their spatial derivatives, each
    ``(J, F, N)`` complex, and ``inside`` ``(J, N)`` bool (point within the grid; outside points are
    clamped). The derivatives are those of the bilinear interpolant, enough for Gauss-Newton steps.
    """
    nj, nf, h, w = responses.shape
    n = points.shape[1]
    x = points[..., 0]
    y = points[..., 1]
    inside = (x >= 0.0) & (x <= w - 1.0) & (y >= 0.0) & (y <= h - 1.0)
    x0 = np.clip(np.floor(x), 0, w - 2).astype(np.intp)
    y0 = np.clip(np.floor(y), 0, h - 2).astype(np.intp)
    fx = np.clip(x - x0, 0.0, 1.0).astype(np.float32)[:, None, :]
    fy = np.clip(y - y0, 0.0, 1.0).astype(np.float32)[:, None, :]
    i00 = y0 * w + x0
    idx = np.concatenate([i00, i00 + 1, i00 + w, i00 + w + 1], axis=1)  # (J, 4N)
    base = (np.arange(nj * nf, dtype=np.intp) * (h * w)).reshape(nj, nf, 1)
    corners = responses.reshape(-1)[base + idx[:, None, :]]  # (J, F, 4N); flat gather is fastest
    c00, c01, c10, c11 = (corners[..., k * n:(k + 1) * n] for k in range(4))
    top = c00 + fx * (c01 - c00)
    bot = c10 + fx * (c11 - c10)
    value = top + fy * (bot - top)
    d_dx = (c01 - c00) + fy * ((c11 - c10) - (c01 - c00))
    d_dy = bot - top
    return value, d_dx, d_dy, inside


def sample_values(responses: ComplexArray, points: FloatArray) -> ComplexArray:
    """Bilinear samples ``(J, F, N)`` of ``responses`` ``(J, F, H, W)`` at ``points`` ``(J, N, 2)``
    (values only: the cheap variant of :func:`sample_bilinear` for inner iterations)."""
    nj, nf, h, w = responses.shape
    n = points.shape[1]
    x = points[..., 0]
    y = points[..., 1]
    x0 = np.clip(np.floor(x), 0, w - 2).astype(np.intp)
    y0 = np.clip(np.floor(y), 0, h - 2).astype(np.intp)
    fx = np.clip(x - x0, 0.0, 1.0).astype(np.float32)[:, None, :]
    fy = np.clip(y - y0, 0.0, 1.0).astype(np.float32)[:, None, :]
    i00 = y0 * w + x0
    idx = np.concatenate([i00, i00 + 1, i00 + w, i00 + w + 1], axis=1)
    base = (np.arange(nj * nf, dtype=np.intp) * (h * w)).reshape(nj, nf, 1)
    corners = responses.reshape(-1)[base + idx[:, None, :]]
    c00, c01, c10, c11 = (corners[..., k * n:(k + 1) * n] for k in range(4))
    top = c00 + fx * (c01 - c00)
    out: ComplexArray = top + fy * ((c10 + fx * (c11 - c10)) - top)
    return out


def wrap_phase(x: npt.ArrayLike) -> FloatArray:
    """Wrap angles (rad) to ``[-pi, pi]`` (rounding is ~8x faster than ``%`` here)."""
    a = np.asarray(x, dtype=np.float64)
    out: FloatArray = a - (2.0 * np.pi) * np.round(a * (0.5 / np.pi))
    return out


def phase_data(
    value: ComplexArray, d_dx: ComplexArray, d_dy: ComplexArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Phase (rad), amplitude and phase gradient (rad/px, trailing axis (x, y)) of samples.

    The phase gradient of a complex response R is ``Im(conj(R) dR) / |R|^2``.
    """
    amp2 = (value.real**2 + value.imag**2).astype(np.float64) + 1e-20
    conj = np.conj(value)
    gx = (conj * d_dx).imag / amp2
    gy = (conj * d_dy).imag / amp2
    phase = np.angle(value).astype(np.float64)
    return phase, np.sqrt(amp2), np.stack([gx, gy], axis=-1)
