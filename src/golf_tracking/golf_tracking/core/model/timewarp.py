"""Time normalisation of swings: piecewise-linear warp between the key postures and resampling.

A swing's frames between address and finish are mapped to normalised time ``mu`` in [0, 1] so that its
four key postures land at fixed normalised times ``key_times`` (address 0, finish 1), linearly in between;
the motion is then resampled at ``N`` equally spaced ``mu`` (rotations by quaternion slerp, positions
linearly).

Re-timing (:class:`SwingTiming`, :class:`TimeWarp`): the same poses played at another speed. A smooth
(C1), strictly monotonic map from new time to source time, a monotone cubic through the key postures'
times (Fritsch-Carlson / PCHIP), so that each key posture is reached exactly at its new time and the poses
themselves are unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.spatial.transform import Rotation, Slerp

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.keyposes import KeyPostures
from golf_tracking.core.mocap.skeleton import MotionClip
from golf_tracking.core.model.errors import ModelError

__all__ = [
    "SwingTiming",
    "TimeWarp",
    "check_key_times",
    "frames_at",
    "mean_key_times",
    "mu_of_frames",
    "normalised_clip",
    "resample_positions",
    "resample_rotations",
]


def mean_key_times(keys: Sequence[KeyPostures]) -> FloatArray:
    """(4,) normalised key times: each posture's mean fraction of the address->finish duration."""
    if not keys:
        raise ModelError("mean_key_times needs at least one swing")
    k = np.array([kp.as_array() for kp in keys], dtype=np.float64)
    frac = (k - k[:, :1]) / (k[:, 3:] - k[:, :1])
    out = frac.mean(axis=0)
    out[0], out[3] = 0.0, 1.0
    return np.asarray(out)


def check_key_times(key_times: FloatArray) -> FloatArray:
    kt = np.asarray(key_times, dtype=np.float64)
    if kt.shape != (4,) or kt[0] != 0.0 or kt[3] != 1.0 or not np.all(np.diff(kt) > 0):
        raise ModelError(f"key_times must be (4,) increasing from 0 to 1, got {kt}")
    return kt


def frames_at(keys: KeyPostures, key_times: FloatArray, mu: FloatArray) -> FloatArray:
    """Fractional frame indices (...,) of normalised times ``mu`` (...,) for a swing with ``keys``."""
    kt = check_key_times(key_times)
    return np.asarray(np.interp(np.asarray(mu, dtype=np.float64), kt, keys.as_array().astype(np.float64)))


def mu_of_frames(keys: KeyPostures, key_times: FloatArray, frames: FloatArray) -> FloatArray:
    """Inverse warp: normalised time (...,) of fractional frames (...,) (clamped to [0, 1])."""
    kt = check_key_times(key_times)
    return np.asarray(np.interp(np.asarray(frames, dtype=np.float64), keys.as_array().astype(np.float64), kt))


def resample_rotations(rotations: FloatArray, t: FloatArray) -> FloatArray:
    """Slerp (F, ..., 3, 3) rotations at fractional frames t (N,) -> (N, ..., 3, 3)."""
    r = np.asarray(rotations, dtype=np.float64)
    f = r.shape[0]
    inner = r.shape[1:-2]
    flat = r.reshape(f, -1, 3, 3)
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, f - 1)
    out = np.empty((tt.shape[0], flat.shape[1], 3, 3))
    times = np.arange(f, dtype=np.float64)
    for k in range(flat.shape[1]):
        out[:, k] = Slerp(times, Rotation.from_matrix(flat[:, k]))(tt).as_matrix()
    return out.reshape(tt.shape[0], *inner, 3, 3)


def resample_positions(positions: FloatArray, t: FloatArray) -> FloatArray:
    """Linear interpolation of (F, ..., 3) at fractional frames t (N,) -> (N, ..., 3)."""
    p = np.asarray(positions, dtype=np.float64)
    f = p.shape[0]
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, f - 1)
    i0 = np.minimum(np.floor(tt).astype(np.int64), max(f - 2, 0))
    w = (tt - i0).reshape(-1, *([1] * (p.ndim - 1)))
    i1 = np.minimum(i0 + 1, f - 1)
    return np.asarray((1.0 - w) * p[i0] + w * p[i1])


def normalised_clip(clip: MotionClip, keys: KeyPostures, key_times: FloatArray, n: int = 200) -> MotionClip:
    """The clip resampled at ``n`` equally spaced normalised times in [0, 1]; ``frame_rate`` of the
    result is ``n - 1`` samples per unit mu."""
    if n < 2:
        raise ModelError(f"n must be >= 2, got {n}")
    if keys.finish >= clip.num_frames:
        raise ModelError(f"{clip.source}: finish frame {keys.finish} beyond the clip ({clip.num_frames})")
    mu = np.linspace(0.0, 1.0, n)
    t = frames_at(keys, key_times, mu)
    club = None if clip.club is None else resample_positions(clip.club, t)
    return MotionClip(
        clip.skeleton,
        resample_positions(clip.root_positions, t),
        resample_rotations(clip.root_rotations, t),
        resample_rotations(clip.joint_rotations, t),
        float(n - 1),
        clip.source,
        clip.handedness,
        club,
        clip.fit_residual_mm,
    )


# -- re-timing -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SwingTiming:
    """Durations of a swing's three phases, s: ``backswing`` (address -> top), ``downswing``
    (top -> impact) and ``follow`` (impact -> finish)."""

    backswing: float
    downswing: float
    follow: float

    def __post_init__(self) -> None:
        for name in ("backswing", "downswing", "follow"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ModelError(f"{name} duration must be > 0 s, got {v}")

    @property
    def tempo(self) -> float:
        """Backswing over downswing duration (the golfer's "tempo", ~3 for tour players)."""
        return self.backswing / self.downswing

    @classmethod
    def of_keys(cls, keys: KeyPostures, frame_rate: float) -> SwingTiming:
        """The timing of a clip's key postures (frames) at ``frame_rate`` Hz."""
        k = keys.as_array().astype(np.float64) / frame_rate
        return cls(float(k[1] - k[0]), float(k[2] - k[1]), float(k[3] - k[2]))

    def retimed(
        self, tempo: float | None = None, downswing: float | None = None, follow: float | None = None
    ) -> SwingTiming:
        """The timing with a new ``tempo`` and ``downswing`` (s); each left None keeps this swing's
        value. The follow-through (None) is scaled by the same factor as the backswing (it stays as
        long relative to the backswing as in the source swing)."""
        for name, v in (("tempo", tempo), ("downswing", downswing), ("follow", follow)):
            if v is not None and not (math.isfinite(v) and 0.0 < v <= 20.0):
                raise ModelError(f"{name} must be in (0, 20], got {v}")
        down = self.downswing if downswing is None else float(downswing)
        back = down * (self.tempo if tempo is None else float(tempo))
        fol = self.follow * back / self.backswing if follow is None else float(follow)
        return SwingTiming(back, down, fol)


class TimeWarp:
    """Smooth, strictly increasing map from new time ``t`` (s) to source time (s): the monotone cubic
    through the knots ``(new_knots[k], source_knots[k])`` (both (K,) strictly increasing, K >= 2), C1,
    with Fritsch-Carlson slopes at the inner knots (the weighted harmonic mean of the two neighbouring
    segments' slopes, which keeps it monotonic) and the end segments' own slopes at the ends; continued
    linearly outside the knots."""

    def __init__(self, new_knots: FloatArray, source_knots: FloatArray) -> None:
        x = np.asarray(new_knots, dtype=np.float64)
        y = np.asarray(source_knots, dtype=np.float64)
        if x.ndim != 1 or x.shape != y.shape or x.size < 2:
            raise ModelError(f"knots must be two (K>=2,) arrays, got {x.shape} and {y.shape}")
        if not (np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)):
            raise ModelError("time warp knots must be strictly increasing")
        self.new_knots = x
        self.source_knots = y
        h, secant = np.diff(x), np.diff(y) / np.diff(x)
        slopes = np.empty_like(x)
        slopes[0], slopes[-1] = secant[0], secant[-1]
        w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
        slopes[1:-1] = (w1 + w2) / (w1 / secant[:-1] + w2 / secant[1:])
        self._f = CubicHermiteSpline(x, y, slopes, extrapolate=False)
        self._df = self._f.derivative()
        self._end_slopes = (float(slopes[0]), float(slopes[-1]))

    @classmethod
    def between_keys(
        cls, source_keys_s: FloatArray, timing: SwingTiming, before_s: float, after_s: float
    ) -> TimeWarp:
        """The warp that plays a swing whose key postures are at source times ``source_keys_s`` (4,) s
        with ``timing`` instead, new time 0 at source time ``address - before_s``; ``before_s`` and
        ``after_s`` (>= 0) of source time before address and after finish are played at their own
        speed. New key times: ``before_s + cumsum(0, backswing, downswing, follow)``."""
        k = np.asarray(source_keys_s, dtype=np.float64)
        if k.shape != (4,) or not np.all(np.diff(k) > 0):
            raise ModelError(f"source key times must be (4,) increasing, got {k}")
        if before_s < 0.0 or after_s < 0.0:
            raise ModelError(f"before_s and after_s must be >= 0, got {before_s}, {after_s}")
        durations = [timing.backswing, timing.downswing, timing.follow]
        new = before_s + np.concatenate([[0.0], np.cumsum(durations)])
        xs, ys = [new], [k]
        if before_s > 0.0:
            xs.insert(0, np.array([0.0]))
            ys.insert(0, np.array([k[0] - before_s]))
        if after_s > 0.0:
            xs.append(np.array([new[3] + after_s]))
            ys.append(np.array([k[3] + after_s]))
        return cls(np.concatenate(xs), np.concatenate(ys))

    def __call__(self, t: FloatArray | float) -> FloatArray:
        """Source times (...,) s of new times ``t`` (...,) s."""
        tt = np.asarray(t, dtype=np.float64)
        x0, x1 = self.new_knots[0], self.new_knots[-1]
        inside = np.asarray(self._f(np.clip(tt, x0, x1)), dtype=np.float64)
        below = self.source_knots[0] + self._end_slopes[0] * (tt - x0)
        above = self.source_knots[-1] + self._end_slopes[1] * (tt - x1)
        return np.asarray(np.where(tt < x0, below, np.where(tt > x1, above, inside)))

    def rate(self, t: FloatArray | float) -> FloatArray:
        """Slope d(source time)/d(new time) (...,) at new times ``t`` (the speed-up factor, > 0)."""
        tt = np.clip(np.asarray(t, dtype=np.float64), self.new_knots[0], self.new_knots[-1])
        return np.asarray(self._df(tt), dtype=np.float64)
