"""Quadrature band-pass filters and the phase data they give, for the WSL appearance tracker.

Jepson, Fleet & El-Maraghi, "Robust Online Appearance Models for Visual Tracking", IEEE PAMI 25(10),
2003, model a region's appearance by the *phase* of band-pass quadrature filter responses: phase is
nearly invariant to contrast and brightness changes and, where it is stable, its spatial gradient is
close to the filter's tuning frequency, which makes it a good datum for sub-pixel motion. This module
holds the filter side of that: a bank of complex (analytic) Gabor filters, defined in the frequency
domain and applied with one FFT per region of interest, bilinear sampling of the responses at warped
template points, and the phase / amplitude / phase-gradient of those samples. The tracker uses the
demodulated form (:func:`filter_regions_demodulated`): each filter's pass band is a small disc of
the spectrum, so its response, shifted to near zero frequency, lives on a coarser grid (smaller
inverse transforms) and interpolates more accurately than the oscillating response itself.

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

from golf_tracking.core.arrays import ComplexArray, FloatArray
from golf_tracking.core.config import setting

__all__ = [
    "FINE_SPACING",
    "Demodulated",
    "FilterBankConfig",
    "band_side",
    "demodulated_phase",
    "demodulated_phase_gradient",
    "filter_regions",
    "filter_regions_demodulated",
    "filter_spectra",
    "phase_data",
    "sample_bilinear",
    "sample_values",
    "wrap_phase",
]


@dataclass(frozen=True)
class FilterBankConfig:
    """Complex Gabor bank: one scale, ``n_orientations`` orientations over [0, pi).

    ``bandwidth_octaves`` is the full width at half height of the radial frequency response; 1.5
    octaves keeps the spatial support short (sigma ~ 0.39 wavelength) so small regions suffice.
    """

    wavelength_px: float = setting(8.0, "Quadrature filter wavelength, px", lo=3.0, hi=64.0)
    n_orientations: int = setting(4, "Quadrature filter orientations", lo=1, hi=16, param="orientations")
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
def filter_spectra(config: FilterBankConfig, shape: tuple[int, int]) -> ComplexArray:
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
    spectra = filter_spectra(config, (int(regions.shape[-2]), int(regions.shape[-1])))
    resp: ComplexArray = sfft.ifft2(spec[..., None, :, :] * spectra, axes=(-2, -1))
    return resp


# Centre of the band, as a fraction of the tuning wave vector: a little towards the filter's
# DC-cancelling lobe (at 0) from its main lobe (at k), so both fit in the band (at the default bank
# and a 1.5 px grid, |G| outside it <= 6e-7 of its peak) and the demodulated signal is smooth:
# bilinear interpolation of it on that grid has a phase error of 0.025 rad rms on blurred noise,
# against 0.038 rad for the full-resolution responses of :func:`filter_regions`.
_CARRIER_FRACTION = 0.9


@dataclass(frozen=True)
class _Band:
    index: npt.NDArray[np.intp]  # (F, M_h * M_w) flat bins of the (H, W) spectrum, ifft order
    gain: ComplexArray  # (F, M_h, M_w) filter response at those bins times M_h M_w / (H W)
    carrier: FloatArray  # (F, 2) (kx, ky) rad/px of the band centre


@lru_cache(maxsize=32)
def _band(config: FilterBankConfig, shape: tuple[int, int], band: tuple[int, int]) -> _Band:
    h, w = shape
    mh, mw = band
    spectra = filter_spectra(config, shape)
    jy = np.fft.ifftshift(np.arange(-(mh // 2), mh - mh // 2))  # signed bins in fft order
    jx = np.fft.ifftshift(np.arange(-(mw // 2), mw - mw // 2))
    nf = config.n_orientations
    index = np.empty((nf, mh * mw), np.intp)
    carrier = np.empty((nf, 2))
    for f, (kx, ky) in enumerate(config.wave_vectors):
        cx = int(np.round(_CARRIER_FRACTION * kx * w / (2.0 * np.pi)))
        cy = int(np.round(_CARRIER_FRACTION * ky * h / (2.0 * np.pi)))
        index[f] = (((cy + jy) % h)[:, None] * w + ((cx + jx) % w)[None, :]).ravel()
        carrier[f] = (2.0 * np.pi * cx / w, 2.0 * np.pi * cy / h)
    gain = (spectra.reshape(nf, -1)[np.arange(nf)[:, None], index].reshape(nf, mh, mw)
            * np.float32(mh * mw / (h * w)))
    gain.setflags(write=False)
    index.setflags(write=False)
    carrier.setflags(write=False)
    return _Band(index, gain, carrier)


# Band grid spacing, in wavelengths, of the finest pyramid level: 1.5 px at the default 8 px. The
# demodulated signal varies on the scale of the Gaussian envelope (sigma ~0.39 wavelength), so the
# spacing scales with the wavelength; at 3/16 of it the bilinear interpolation error is below that
# of the full-resolution responses (see _CARRIER_FRACTION) and the band holds the whole pass band.
FINE_SPACING = 3.0 / 16.0


def band_side(side: int, spacing_px: float) -> int:
    """Band grid side for a region side (px) and a wanted grid spacing (px): the smallest 2^a 3^b
    (pocketfft's fastest lengths) giving at most that spacing, and at most ``side`` (the full grid)."""
    need = int(np.ceil(side / spacing_px - 1e-9))
    if need >= side:
        return side
    # the next 2^a 3^b may overshoot the side (42 px at 1.125 px needs 38, the next is 48): the full grid
    return min(side, min(2**a * 3**b for a in range(12) for b in range(8) if 2**a * 3**b >= need))


@dataclass(frozen=True)
class Demodulated:
    """Responses of the bank to regions ``(..., H, W)``, demodulated and resampled: the complex
    response at region pixel ``(x, y)`` is ``exp(i (kx x + ky y)) * band[..., f, y / sy, x / sx]``
    with ``(kx, ky) = carrier[f]`` rad/px and ``(sx, sy) = step`` px per band sample.

    Each filter passes a small disc of the spectrum (radius ~1 rad/px at the default 8 px
    wavelength), so a band of part of the frequencies around it holds the whole response: at the
    default 1.5 px grid the inverse transforms are 2.25 times smaller than the full-resolution ones
    of :func:`filter_regions`, and the demodulated signal, nearly free of the carrier, interpolates
    better than the responses themselves.
    ``band`` ``(..., F, M_h, M_w)`` complex64, ``carrier`` ``(F, 2)`` float64, ``step`` ``(2,)``.
    """

    band: ComplexArray
    carrier: FloatArray
    step: tuple[float, float]


def filter_regions_demodulated(regions: npt.NDArray[np.floating], config: FilterBankConfig,
                               band: tuple[int, int] | None = None) -> Demodulated:
    """The bank's responses to ``regions`` ``(..., H, W)`` as :class:`Demodulated` on a band grid
    ``band`` ``(M_h, M_w)`` (default :func:`band_side` of each side at :data:`FINE_SPACING`
    wavelengths; at most ``(H, W)``).

    Circular convolution, as :func:`filter_regions`: responses within ``config.support_px`` of the
    border are unreliable.
    """
    if regions.ndim < 2 or min(regions.shape[-2:]) < 4:
        raise ValueError(f"regions must be (..., H, W) with H, W >= 4, got shape {regions.shape}")
    h, w = int(regions.shape[-2]), int(regions.shape[-1])
    spacing = FINE_SPACING * config.wavelength_px
    mh, mw = band if band is not None else (band_side(h, spacing), band_side(w, spacing))
    if not (2 <= mh <= h and 2 <= mw <= w):
        raise ValueError(f"band grid {(mh, mw)} must be within [2, region shape {(h, w)}]")
    bd = _band(config, (h, w), (int(mh), int(mw)))
    spec = sfft.fft2(regions.astype(np.float32, copy=False), axes=(-2, -1))
    # np.take is several times faster than fancy indexing here; (..., F, M_h * M_w)
    sub = np.take(spec.reshape(spec.shape[:-2] + (h * w,)), bd.index, axis=-1)
    sub = sub.reshape(spec.shape[:-2] + bd.gain.shape) * bd.gain
    out: ComplexArray = sfft.ifft2(sub, axes=(-2, -1))
    return Demodulated(out, bd.carrier, (w / mw, h / mh))


def _band_points(resp: Demodulated, x: FloatArray, y: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Band grid coordinates of region points ``x``, ``y`` (J, N) and the carrier phase (J, F, N)."""
    sx, sy = resp.step
    lin = resp.carrier[:, 0:1] * x[:, None, :]
    lin += resp.carrier[:, 1:2] * y[:, None, :]
    return x * (1.0 / sx), y * (1.0 / sy), lin


def demodulated_phase(resp: Demodulated, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Phase (rad, not wrapped) and amplitude, each ``(J, F, N)`` float64, of ``resp``
    ``(J, F, ...)`` at region points ``x``, ``y`` ``(J, N)`` px (bilinear on the band grid)."""
    xb, yb, lin = _band_points(resp, x, y)
    val = sample_values(resp.band, xb, yb)
    lin += np.arctan2(val.imag, val.real)
    return lin, np.abs(val).astype(np.float64)


def demodulated_phase_gradient(resp: Demodulated, x: FloatArray, y: FloatArray
                               ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`demodulated_phase` and the phase gradient ``(gx, gy)`` (rad/px), all ``(J, F, N)``."""
    xb, yb, lin = _band_points(resp, x, y)
    val, d_dx, d_dy, _ = sample_bilinear(resp.band, xb, yb)
    phase, amp, gx, gy = phase_data(val, d_dx, d_dy)
    sx, sy = resp.step
    gx *= 1.0 / sx  # per band sample -> per px, plus the carrier's
    gx += resp.carrier[:, 0:1]
    gy *= 1.0 / sy
    gy += resp.carrier[:, 1:2]
    lin += phase
    return lin, amp, gx, gy


@lru_cache(maxsize=64)
def _offsets(nj: int, nf: int, h: int, w: int) -> npt.NDArray[np.intp]:
    """``(4, J, F, 1)`` flat offsets of the four bilinear neighbours' planes and corners in a
    ``(J, F, H, W)`` array: plane start + (0, 1, W, W + 1)."""
    plane = (np.arange(nj * nf, dtype=np.intp) * (h * w)).reshape(1, nj, nf, 1)
    out = plane + np.array([0, 1, w, w + 1], np.intp).reshape(4, 1, 1, 1)
    out.setflags(write=False)
    return out


def _corners(responses: ComplexArray, x: FloatArray, y: FloatArray
             ) -> tuple[ComplexArray, ComplexArray, ComplexArray]:
    """Values ``(4, J, F, N)`` of the four bilinear neighbours (00, 01, 10, 11) in ``responses``
    ``(J, F, H, W)`` of points ``x``, ``y`` ``(J, N)``, and the fractional offsets ``(J, 1, N)``
    (complex64, so the blends stay complex64 products); points off the grid are clamped to its
    border cells."""
    nj, nf, h, w = responses.shape
    x0 = np.floor(x)
    y0 = np.floor(y)
    np.minimum(np.maximum(x0, 0.0, out=x0), w - 2.0, out=x0)
    np.minimum(np.maximum(y0, 0.0, out=y0), h - 2.0, out=y0)
    fx = x - x0
    fy = y - y0
    np.minimum(np.maximum(fx, 0.0, out=fx), 1.0, out=fx)
    np.minimum(np.maximum(fy, 0.0, out=fy), 1.0, out=fy)
    idx = _offsets(nj, nf, h, w) + (y0 * w + x0).astype(np.intp)[:, None, :]  # one gather for all
    corners = np.take(responses.reshape(-1), idx)
    return corners, fx.astype(np.complex64)[:, None, :], fy.astype(np.complex64)[:, None, :]


def sample_bilinear(
    responses: ComplexArray, x: FloatArray, y: FloatArray
) -> tuple[ComplexArray, ComplexArray, ComplexArray, npt.NDArray[np.bool_]]:
    """Bilinear samples of ``responses`` ``(J, F, H, W)`` at points ``x``, ``y`` ``(J, N)`` px.

    Returns ``(value, d_dx, d_dy, inside)``: values and their spatial derivatives, each
    ``(J, F, N)`` complex64, and ``inside`` ``(J, N)`` bool (point within the grid; outside points
    are clamped). The derivatives are those of the bilinear interpolant, enough for Gauss-Newton steps.
    """
    h, w = responses.shape[-2:]
    inside = (x >= 0.0) & (x <= w - 1.0) & (y >= 0.0) & (y <= h - 1.0)
    (c00, c01, c10, c11), fx, fy = _corners(responses, x, y)
    d0 = c01 - c00
    d1 = c11 - c10
    top = c00 + fx * d0
    bot = c10 + fx * d1
    d_dy = bot - top
    value = top + fy * d_dy
    d_dx = d0 + fy * (d1 - d0)
    return value, d_dx, d_dy, inside


def sample_values(responses: ComplexArray, x: FloatArray, y: FloatArray) -> ComplexArray:
    """Bilinear samples ``(J, F, N)`` of ``responses`` ``(J, F, H, W)`` at ``x``, ``y`` ``(J, N)``
    (values only: the cheap variant of :func:`sample_bilinear` for inner iterations)."""
    (c00, top, c10, out), fx, fy = _corners(responses, x, y)
    # Blended in place in the gathered corners (same sums as top + fy * (bot - top)).
    top -= c00
    top *= fx
    top += c00
    out -= c10
    out *= fx
    out += c10
    out -= top
    out *= fy
    out += top
    return out


def wrap_phase(x: npt.ArrayLike, inplace: bool = False) -> FloatArray:
    """Wrap angles (rad) to ``[-pi, pi]`` (rounding is ~8x faster than ``%`` here). ``inplace``:
    ``x`` is a float64 array (a temporary) and the result is written into it."""
    a: FloatArray = x if inplace and isinstance(x, np.ndarray) else np.array(x, dtype=np.float64)
    if a.dtype != np.float64:
        raise ValueError(f"wrap_phase in place needs a float64 array, got {a.dtype}")
    r = a * (0.5 / np.pi)
    np.rint(r, out=r)
    r *= 2.0 * np.pi
    a -= r
    return a


def phase_data(
    value: ComplexArray, d_dx: ComplexArray, d_dy: ComplexArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Phase (rad), amplitude and phase gradient ``(gx, gy)`` (rad/px) of samples, float64.

    The phase gradient of a complex response R is ``Im(conj(R) dR) / |R|^2``.
    """
    amp2 = (value.real**2 + value.imag**2).astype(np.float64) + 1e-20
    conj = np.conj(value)
    gx = (conj * d_dx).imag / amp2
    gy = (conj * d_dy).imag / amp2
    phase = np.angle(value).astype(np.float64)
    return phase, np.sqrt(amp2), gx, gy
