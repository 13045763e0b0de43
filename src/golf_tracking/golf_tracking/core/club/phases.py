"""Swing phases (address, top of backswing, impact, finish) from the tracked club, as the swing unfolds,
and the initial normalised swing time ``mu`` of every frame.

The key postures are defined on the image trajectory of the hands (the club tracker's grip point) the
way :mod:`golf_tracking.core.mocap.keyposes` defines them on mocap, so that image and model agree: with the
hands' image height ``y = -v`` and speed ``s`` (px/s), both smoothed over ~50 ms,

* impact: lowest hands after the top (in 3-D: within 0.1 s of the peak hand speed; the image speed
  peak is not used, since down the line much of the hands' motion is along the line of sight), then,
  when the shaft angle is given, moved to the nearest frame (within 0.1 s) where the shaft is back at
  its address angle (the crossing interpolated), which on the true club is within 1 frame of impact;
* top: highest hands in the 1.5 s before impact (the shaft's rotation reverses there), taken as the
  middle of the plateau of frames within 3 % of the image height of the highest, then moved to the
  peak of a robust two-sided quadratic (each side its own curvature: the hands rise to the top slowly
  and fall from it fast, three times as fast at tour tempo) fitted to the hands' height within 0.35 s
  of it and within half of its drop to impact, the two curvatures tied by a ridge (the tracker's
  errors at the top come in runs of a few frames, which shift the plateau but not the fit);
* address: takeaway onset, the last frame before the backswing's fastest hands where ``s`` is below
  a fraction of the peak speed (the club is still behind the ball): 6.5 % face-on, 5 % down the
  line, told apart by the hands' backswing being wide or narrow in the image (the truth's 0.25 m/s
  is 5.3-6.6 % of these golfers' peak, and down the line the image sees less of the takeaway, which
  runs along the line of sight, than of the downswing); the peak is taken within 0.2 s of the
  hands' impact (the truth has it within 0.1 s of impact), so that a tracking jump elsewhere (the
  tracker's first frames, the top) does not inflate it;
* finish: the first frame 0.25 .. 0.9 s after impact whose ``s`` is within 4 % of the peak speed
  (within 0.1 s of the hands' impact) of the slowest hands there (the rotation stops; the truth's
  rule, with 1 % of its 3-D peak: the slowest frame alone is any frame of a resting tail once the
  hands jitter).

Streaming: :meth:`PhaseDetector.update` takes the final club estimates in frame order and returns the
events it can decide. Impact is confirmed once the hands have risen again after their lowest point
(a few frames after impact; address and top are emitted with it); finish 0.9 s after impact or at
:meth:`PhaseDetector.finish_stream`. After a finish the detector re-arms for the next swing.

``mu``: :func:`mu_from_keys` interpolates a monotone cubic (PCHIP) through the detected key postures'
(frame time, model time) pairs. :meth:`PhaseDetector.mu_for` gives a frame's ``mu`` at the time its
estimate is final: from the keys found so far, advanced at the nominal swing rate toward the next key
(clamped below it) where the next key is not known yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import median_filter

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubError
from golf_tracking.core.config import setting
from golf_tracking.core.mocap.keyposes import moving_average

__all__ = [
    "DEFAULT_KEY_TIMES",
    "PHASES",
    "PhaseConfig",
    "PhaseDetection",
    "PhaseDetector",
    "fill_gaps",
    "mu_from_keys",
    "robust_peak",
    "robust_vertex",
    "still_fraction",
]

PHASES: tuple[str, ...] = ("address", "top", "impact", "finish")

#: Default normalised model times of the key postures (address 0 and finish 1 by construction of the
#: time warp; top and impact: the CMU subject-64 swings' mean). The node takes the shipped motion
#: model's values when it has them.
DEFAULT_KEY_TIMES: tuple[float, float, float, float] = (0.0, 0.45, 0.70, 1.0)


@dataclass(frozen=True)
class PhaseConfig:
    """Parameters of :class:`PhaseDetector`. Speeds in image heights per second (scale-free)."""

    key_times: tuple[float, float, float, float] = setting(
        DEFAULT_KEY_TIMES,
        "Normalised model times of address, top, impact, finish for mu_init (empty = the shipped motion "
        "model's)",
    )
    smooth_s: float = 0.05
    median_s: float = 0.15  # running-median window against tracking outliers (0 = off)
    impact_window_s: float = 0.1  # impact: lowest hands within this of the peak speed
    top_window_s: float = 1.5
    top_plateau: float = 0.03  # image heights below the highest hands that still count as the top
    top_fit_s: float = 0.35  # top: vertex of a robust quadratic over this much either side (0 = off)
    top_fit_rounds: int = 3  # ... recentred this many times on the vertex
    top_two_sided: bool = True  # ... the quadratic's two sides curved apart (slow rise, fast fall),
    top_band: float = 0.5  # ... over the frames around the top within this share of its drop to impact
    top_tie: float = 1.0  # ... the two curvatures tied with this weight (robust_peak's ``tie``)
    still_fraction: float = 0.05  # address: speed below this fraction of the peak (down the line)
    still_fraction_lateral: float = 0.065  # ... face-on (the hands' backswing seen sideways)
    lateral_ratio: tuple[float, float] = (0.3, 0.45)  # backswing width / height: down the line, face-on
    lateral_percentiles: tuple[float, float] = (20.0, 80.0)  # % of the hands' range that measures them
    finish_window_s: tuple[float, float] = (0.25, 0.9)
    takeaway_speed: float = 0.2  # image heights / s: hands faster than this have left address
    min_drop: float = 0.12  # image heights the hands rise to the top and fall from it to impact
    start_s: float = 0.2  # the swing's starting height: median over this much of its first frames
    peak_window_s: float = 0.2  # address: the peak speed is taken within this of the hands' impact
    finish_tolerance: float = 0.04  # finish: first frame this fraction of the peak above the slowest
    rise_confirm: float = 0.04  # image heights the hands rise after impact before it is decided
    impact_angle_s: float = 0.1  # impact: shaft back at its address angle within this of the hands' low
    address_angle_s: float = 0.1  # ... the address angle: the median over this much up to address
    angle_median_frames: int = 3  # frames of the running median against single-frame shaft flips
    nominal_swing_s: float = setting(
        2.0, "Nominal address-to-finish duration, s (mu before the next key posture is seen)", lo=0.2, hi=20.0
    )
    mu_clamp: float = 0.98  # ... and that mu stays below this share of the way to the next key's

    def __post_init__(self) -> None:
        kt = self.key_times
        if len(kt) != 4 or not all(0.0 <= a < b <= 1.0 for a, b in zip(kt[:-1], kt[1:], strict=True)):
            raise ClubError(f"key_times must be 4 increasing values in [0, 1], got {kt}")
        lo, hi = self.finish_window_s
        if not 0 < lo < hi:
            raise ClubError(f"finish_window_s must be 0 < lo < hi, got {self.finish_window_s}")
        for name in (
            "smooth_s",
            "impact_window_s",
            "top_window_s",
            "takeaway_speed",
            "nominal_swing_s",
            "impact_angle_s",
            "peak_window_s",
            "address_angle_s",
            "start_s",
        ):
            if not getattr(self, name) > 0:
                raise ClubError(f"PhaseConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.mu_clamp < 1.0:
            raise ClubError(f"mu_clamp must be in (0, 1), got {self.mu_clamp}")
        if self.top_fit_rounds < 1 or self.angle_median_frames < 1:
            raise ClubError("top_fit_rounds and angle_median_frames must be >= 1")
        if not 0.0 <= self.top_fit_s <= 1.0:
            raise ClubError(f"top_fit_s must be in [0, 1] s, got {self.top_fit_s}")
        if not 0.0 < self.top_band <= 1.0 or not self.top_tie >= 0.0:
            raise ClubError(f"top_band must be in (0, 1] and top_tie >= 0, got {self.top_band}, "
                            f"{self.top_tie}")
        if not 0.0 <= self.top_plateau < 1.0:
            raise ClubError(f"top_plateau must be in [0, 1), got {self.top_plateau}")
        if not 0.0 <= self.finish_tolerance < 1.0:
            raise ClubError(f"finish_tolerance must be in [0, 1), got {self.finish_tolerance}")
        if not all(
            0 < x < 1
            for x in (self.still_fraction, self.still_fraction_lateral, self.rise_confirm, self.min_drop)
        ):
            raise ClubError("still_fraction(_lateral), rise_confirm and min_drop must be in (0, 1)")
        lr = self.lateral_ratio
        if len(lr) != 2 or not 0 <= lr[0] < lr[1]:
            raise ClubError(f"lateral_ratio must be 0 <= lo < hi, got {lr}")
        lp = self.lateral_percentiles
        if len(lp) != 2 or not 0 <= lp[0] < lp[1] <= 100:
            raise ClubError(f"lateral_percentiles must be 0 <= lo < hi <= 100, got {lp}")


@dataclass(frozen=True)
class PhaseDetection:
    """A key posture: ``phase`` name, ``index`` / ``stamp_ns`` of the frame at the posture, and
    ``detected_index`` / ``detected_stamp_ns`` of the frame whose processing decided it."""

    phase: str
    index: int
    stamp_ns: int
    detected_index: int
    detected_stamp_ns: int


def fill_gaps(x: FloatArray) -> FloatArray:
    """Linear interpolation over the NaN rows of (N, D) float64; edges held; all-NaN stays NaN."""
    out = np.array(x, dtype=np.float64)
    ok = np.all(np.isfinite(out), axis=1)
    if not ok.any():
        return out
    idx = np.arange(len(out))
    for d in range(out.shape[1]):
        out[:, d] = np.interp(idx, idx[ok], out[ok, d])
    return out


class PhaseDetector:
    """Streaming key-posture detector over final club estimates (see the module docstring).

    ``fps``: frame rate (Hz); ``image_height``: px (speeds are normalised by it).
    """

    def __init__(self, fps: float, image_height: int, config: PhaseConfig | None = None):
        if not (math.isfinite(fps) and fps > 0):
            raise ClubError(f"fps must be positive, got {fps}")
        if image_height < 1:
            raise ClubError(f"image_height must be >= 1, got {image_height}")
        self.config = config or PhaseConfig()
        self.fps = float(fps)
        self.height = int(image_height)
        self._idx: list[int] = []
        self._stamp: list[int] = []
        self._hands: list[FloatArray] = []
        self._angle: list[float] = []
        self._start = 0  # history position where the current swing's search starts
        self.keys: dict[str, PhaseDetection] = {}  # current swing
        self.history: list[PhaseDetection] = []  # every event so far
        self._takeaway: int | None = None  # provisional address (history position), for mu only
        self._impact_hands = 0  # the hands' impact (position in the swing), where the finish window starts

    def _sec(self, t: float) -> int:
        return max(1, int(round(t * self.fps)))

    def update(
        self, index: int, stamp_ns: int, hands: FloatArray, angle: float = float("nan")
    ) -> list[PhaseDetection]:
        """Add the final hands estimate ((2,) px, NaN if unknown) and shaft angle (rad, unwrapped, NaN if
        unknown) of frame ``index``; returns new events."""
        self._idx.append(int(index))
        self._stamp.append(int(stamp_ns))
        self._hands.append(np.asarray(hands, dtype=np.float64).reshape(2))
        self._angle.append(float(angle))
        return self._decide(final=False)

    def finish_stream(self) -> list[PhaseDetection]:
        """End of stream: decide what can still be decided (finish with a shorter window)."""
        return self._decide(final=True)

    def _series(self) -> tuple[FloatArray, FloatArray]:
        h = fill_gaps(np.array(self._hands[self._start :]))
        if self.config.median_s > 0 and len(h) >= 3:
            # a tracked point has outliers (a frame where the shaft was mistaken): running median first
            k = max(3, int(round(self.config.median_s * self.fps)) | 1)
            h = median_filter(h, size=(k, 1), mode="nearest")
        win = max(1, int(round(self.config.smooth_s * self.fps)))
        hs = moving_average(h, win)
        if len(hs) < 2:
            return hs, np.zeros(len(hs))
        v = np.linalg.norm(np.gradient(hs, axis=0), axis=1) * self.fps / self.height
        return hs, moving_average(v, win)

    def _event(self, phase: str, pos: int) -> PhaseDetection:
        p = self._start + pos
        ev = PhaseDetection(phase, self._idx[p], self._stamp[p], self._idx[-1], self._stamp[-1])
        self.keys[phase] = ev
        self.history.append(ev)
        return ev

    def _decide(self, final: bool) -> list[PhaseDetection]:
        cfg = self.config
        n = len(self._idx) - self._start
        if n < 4:
            return []
        hs, v = self._series()
        if not np.all(np.isfinite(hs)):
            return []
        out: list[PhaseDetection] = []
        if "impact" not in self.keys:
            if self._takeaway is None:
                moving = np.nonzero(v > cfg.takeaway_speed)[0]
                if moving.size:
                    self._takeaway = max(0, int(moving[0]) - 1)
            ev = self._top_impact(hs, v, final)
            if ev is None:
                return out
            top, impact = ev
            # address: takeaway onset, the last still frame before the backswing's fastest hands
            lo = max(0, impact - self._sec(cfg.top_window_s))
            thr = still_fraction(hs[lo : top + 1], cfg) * self._peak(v, impact, cfg.peak_window_s)
            # (after the start window: the tracker's first frames may jump while it locks on)
            b0 = max(lo, min(self._sec(cfg.start_s), top - 1))
            i_back = b0 + int(np.argmax(v[b0:top])) if top > b0 else top
            still = np.nonzero(v[:i_back] < thr)[0]
            address = int(still[-1]) if still.size else 0
            # the finish window stays anchored on the hands' impact (the rule the truth uses)
            self._impact_hands = impact
            impact = self._impact_on_angle(address, top, impact)
            out += [self._event("address", address), self._event("top", top), self._event("impact", impact)]
        if "impact" in self.keys and "finish" not in self.keys:
            impact = self._impact_hands
            lo_s, hi_s = cfg.finish_window_s
            lo = impact + self._sec(lo_s)
            hi = impact + self._sec(hi_s) + 1
            if n >= hi or (final and n > lo):
                hi = min(hi, n)
                # the first frame near the slowest (the truth's rule): a tail at rest has no unique
                # minimum, and tracking jitter picks any frame of it
                slow = v[lo:hi]
                tol = cfg.finish_tolerance * self._peak(v, impact, cfg.impact_window_s)
                finish = lo + int(np.nonzero(slow <= slow.min() + tol)[0][0])
                out.append(self._event("finish", finish))
                # re-arm for the next swing after this one's finish
                self._start += finish + 1
                self.keys = {}
                self._takeaway = None
        return out

    def _peak(self, v: FloatArray, impact: int, window_s: float) -> float:
        """The swing's peak hands speed, taken within ``window_s`` of the hands' impact (the truth has it
        within 0.1 s of the true impact): a tracking jump elsewhere (the tracker's first frames, the top)
        would inflate a global maximum and with it the address and finish thresholds (60 fps address
        8-44 frames late). For the address the window is wider (``peak_window_s``): where the track slips
        in the downswing the hands' low point, and a narrow window with it, can miss the fast frames."""
        w = self._sec(window_s)
        return float(v[max(0, impact - w) : impact + w + 1].max())

    def _top_impact(self, hs: FloatArray, v: FloatArray, final: bool) -> tuple[int, int] | None:
        """(top, impact) positions once the downswing is over, else None.

        The image speed peak is not a reliable impact cue (down the line the hands move partly along
        the line of sight, and the follow-through can be faster in the image), so the image height
        decides: impact is the lowest hands after the highest point, confirmed once the hands have
        fallen by ``min_drop`` image heights from the top and risen again by ``rise_confirm``."""
        cfg = self.config
        height = -hs[:, 1]
        n = len(height)
        # the top: highest hands so far that are clearly above where the swing started
        top = int(np.argmax(height))
        # where the swing started: the median over its first frames (the club tracker's first frames
        # can be off while it locks on; a lone first frame would set the bar)
        start = float(np.median(height[: self._sec(cfg.start_s)]))
        if height[top] - start < cfg.min_drop * self.height or top >= n - 2:
            return None
        low = top + int(np.argmin(height[top:]))
        if height[top] - height[low] < cfg.min_drop * self.height:
            return None
        rise = float(height[low:].max() - height[low])
        if rise < cfg.rise_confirm * self.height and not (final and low > top):
            return None
        w = self._sec(cfg.impact_window_s)
        # refine on the speed: impact is at the lowest hands within the window around the downswing's
        # fastest frame when that frame is near the low point (face-on), else the low point itself
        lo, hi = max(top, low - w), min(n, low + w + 1)
        impact = lo + int(np.argmin(height[lo:hi]))
        lo_t = max(0, impact - self._sec(cfg.top_window_s))
        top = lo_t + int(np.argmax(height[lo_t:impact]))
        # the hands dwell at the top: the middle of the plateau within ``top_plateau`` of the highest
        # point is less at the mercy of a few px of tracking noise than the highest frame itself
        lo, hi = _band(height, top, lo_t, impact - 1, height[top] - cfg.top_plateau * self.height)
        top = int(round(0.5 * (lo + hi)))
        if cfg.top_fit_s > 0:
            w = self._sec(cfg.top_fit_s)
            for _ in range(cfg.top_fit_rounds):  # recentred: a window off to one side fits the fast rise
                lo, hi = max(lo_t, top - w), min(impact - 1, top + w)
                if cfg.top_two_sided:
                    floor = height[top] - cfg.top_band * (height[top] - height[impact])
                    lo, hi = _band(height, top, lo, hi, floor)
                    top = robust_peak(height, lo, hi, top, tie=cfg.top_tie)
                else:
                    top = robust_vertex(height, lo, hi, top)
        return top, impact

    def _impact_on_angle(self, address: int, top: int, impact: int) -> int:
        """Impact refined on the shaft angle: the frame nearest the shaft's return to its address angle
        (crossing interpolated) within ``impact_angle_s`` of the hands' impact; unchanged without one.
        On the true club this is within 1 frame of the true impact in 16 of 16 rendered cases."""
        a = np.array(self._angle[self._start :], dtype=np.float64)
        n = len(a)
        k = self._sec(self.config.address_angle_s)
        ref = a[max(0, address - k) : address + 1]
        if not np.all(np.isfinite(a[top:])) or not np.isfinite(ref).any():
            return impact
        a = median_filter(a, size=self.config.angle_median_frames, mode="nearest")  # single-frame flips
        s = a - float(np.nanmedian(ref))
        w = self._sec(self.config.impact_angle_s)
        lo, hi = max(top, impact - w), min(n - 1, impact + w)
        i = np.arange(lo, hi)
        cross = i[np.sign(s[i]) != np.sign(s[i + 1])]
        if cross.size == 0:
            return impact
        t = cross + s[cross] / (s[cross] - s[cross + 1])
        best = float(t[np.argmin(np.abs(t - impact))])
        return int(min(n - 1, max(top + 1, round(best))))

    def mu_for(self, index: int) -> float:
        """Initial normalised time of frame ``index`` (already pushed) from what is known now."""
        kt = self.config.key_times
        if int(index) not in self._idx:
            return float("nan")
        p = len(self._idx) - 1 - self._idx[::-1].index(int(index))  # absolute history position
        if p < self._start:  # a completed swing: all four keys known
            swing = [ev for ev in self.history if ev.index <= self._idx[self._start - 1]][-4:]
            pts = [(self._abs(ev.index), kt[PHASES.index(ev.phase)]) for ev in swing]
        else:
            pts = [(self._abs(self.keys[ph].index), kt[i]) for i, ph in enumerate(PHASES) if ph in self.keys]
        if len(pts) >= 2 and p <= pts[-1][0]:
            kf = np.array([q[0] for q in pts], dtype=np.float64)
            km = np.array([q[1] for q in pts], dtype=np.float64)
            return float(mu_from_keys(np.array([float(p)]), kf, km)[0])
        if len(pts) == 4:
            return float(kt[3])
        # Advance from the last known key (or the takeaway onset) at the nominal rate, clamped below
        # the next key's model time.
        rate = 1.0 / (self.config.nominal_swing_s * self.fps)
        if pts:
            base_pos, base_mu = pts[-1]
            nxt = kt[len(pts)]
        elif self._takeaway is not None and not self.history:
            base_pos, base_mu, nxt = self._start + self._takeaway, kt[0], kt[1]
        else:  # before a takeaway: address; after a swing: its finish until the next one is found
            return float(kt[3] if self.history else kt[0])
        mu = base_mu + max(0, p - base_pos) * rate
        return float(min(mu, base_mu + self.config.mu_clamp * (nxt - base_mu)))

    def _abs(self, index: int) -> int:
        """Absolute history position of frame ``index`` (its latest occurrence)."""
        return len(self._idx) - 1 - self._idx[::-1].index(int(index))


def _band(height: FloatArray, top: int, lo: int, hi: int, floor: float) -> tuple[int, int]:
    """The run of frames around ``top`` within ``[lo, hi]`` whose ``height`` (px) is >= ``floor``:
    the part of the reversal a two-sided quadratic describes (further down, the downswing's
    acceleration bends the fall more than a quadratic would)."""
    a, b = top, top
    while a > lo and height[a - 1] >= floor:
        a -= 1
    while b < hi and height[b + 1] >= floor:
        b += 1
    return a, b


def still_fraction(backswing: FloatArray, config: PhaseConfig) -> float:
    """Address threshold as a fraction of the peak speed, from how much of the backswing the image
    sees sideways: the hands' horizontal over vertical spread ((N, 2) px hands, over the
    ``lateral_percentiles`` range; the tracker's runs of errors at the top widen a full range),
    0.46-1.7 face-on and 0.10-0.35 down the line on the benchmark's tracked swings, mapped linearly
    over ``lateral_ratio`` onto ``still_fraction`` .. ``still_fraction_lateral``. Face-on the takeaway
    and the downswing both move in the image plane, and the truth's threshold (0.25 m/s) is 5.3-6.6 %
    of these golfers' peak; down the line the takeaway runs along the line of sight, and the image
    sees less of it than of the downswing."""
    lo, hi = np.percentile(backswing, list(config.lateral_percentiles), axis=0)
    ratio = float((hi[0] - lo[0]) / max(hi[1] - lo[1], 1.0))
    fractions = (config.still_fraction, config.still_fraction_lateral)
    return float(np.interp(ratio, config.lateral_ratio, fractions))


def robust_vertex(
    y: FloatArray, lo: int, hi: int, fallback: int, floor: float = 0.5, iterations: int = 8
) -> int:
    """Frame of the maximum of a quadratic fitted to ``y[lo:hi + 1]`` (px) by iteratively reweighted
    least squares (Tukey's biweight, c = 4.685 robust sigmas of at least ``floor`` px), clamped to
    ``[lo, hi]``; ``fallback`` with fewer than 5 frames or when the fit has no maximum. The club
    tracker's errors come in runs of a few frames (a shaft piece or an arm edge taken for the shaft
    at the top), which shift the plateau's middle; a short run is an outlier of the smooth reversal
    the fit follows."""
    if hi - lo + 1 < 5:
        return fallback
    x = np.arange(lo, hi + 1, dtype=np.float64) - fallback
    yy = y[lo : hi + 1]
    a = np.stack([x * x, x, np.ones_like(x)], axis=1)
    w = np.ones_like(yy)
    coef = np.zeros(3)
    for _ in range(iterations):
        sw = np.sqrt(w)
        coef = np.linalg.lstsq(a * sw[:, None], yy * sw, rcond=None)[0]
        r = yy - a @ coef
        s = max(floor, 1.4826 * float(np.median(np.abs(r))))
        u = r / (4.685 * s)
        w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        if np.count_nonzero(w) < 4:
            return fallback
    if coef[0] >= 0:
        return fallback
    return int(round(min(hi, max(lo, fallback - coef[1] / (2.0 * coef[0])))))


def robust_peak(
    y: FloatArray, lo: int, hi: int, fallback: int, floor: float = 0.5, iterations: int = 8,
    step: float = 0.1, tie: float = 1.0,
) -> int:
    """Frame of the maximum of a two-sided quadratic fitted to ``y[lo:hi + 1]`` (px): ``c - a1 (x -
    x0)^2`` before the peak ``x0`` and ``c - a2 (x - x0)^2`` after it (a1, a2 > 0), fitted by iteratively
    reweighted least squares (Tukey's biweight as :func:`robust_vertex`) with ``x0`` searched on a
    ``step``-frame grid keeping two frames either side; ``fallback`` with fewer than 6 frames or when
    no grid point gives a maximum. ``tie`` >= 0 penalises ``a1 != a2`` (a ridge with that weight
    relative to the data, in units of the window's mean squared offset from ``x0``), so that a side
    with few or noisy frames borrows the other's curvature; 0 leaves the sides free. A swing rises to
    the top slowly and falls from it fast (three times as fast at tour tempo): one parabola over both
    sides puts its vertex on the slow side, early."""
    if hi - lo + 1 < 6:
        return fallback
    x = np.arange(lo, hi + 1, dtype=np.float64) - fallback
    yy = np.asarray(y[lo : hi + 1], dtype=np.float64)
    grid = np.arange(x[1], x[-2] + 1e-9, step)
    d = x[None, :] - grid[:, None]  # (G, n)
    a = np.stack([np.ones_like(d), -np.minimum(d, 0.0) ** 2, -np.maximum(d, 0.0) ** 2], axis=2)
    w = np.ones_like(yy)
    best = -1
    for _ in range(iterations):
        ata = np.einsum("gni,n,gnj->gij", a, w, a)
        if tie > 0:  # tie * (weight) * (mean d^2)^2 * (a1 - a2)^2: a ridge toward one parabola
            d2 = np.einsum("gn,n->g", d * d, w) / max(float(w.sum()), 1e-9)
            pen = tie * float(w.sum()) * d2 * d2
            ata[:, 1, 1] += pen
            ata[:, 2, 2] += pen
            ata[:, 1, 2] -= pen
            ata[:, 2, 1] -= pen
        atb = np.einsum("gni,n,n->gi", a, w, yy)
        ok = np.abs(np.linalg.det(ata)) > 1e-9
        coef = np.zeros((len(grid), 3))
        coef[ok] = np.linalg.solve(ata[ok], atb[ok][..., None])[..., 0]
        r = yy[None, :] - np.einsum("gni,gi->gn", a, coef)
        sse = np.where(ok & (coef[:, 1] > 0) & (coef[:, 2] > 0), (w * r * r).sum(axis=1), np.inf)
        best = int(np.argmin(sse))
        if not np.isfinite(sse[best]):
            return fallback
        rb = r[best]
        s = max(floor, 1.4826 * float(np.median(np.abs(rb))))
        u = rb / (4.685 * s)
        w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        if np.count_nonzero(w) < 5:
            return fallback
    return int(round(min(hi, max(lo, fallback + grid[best]))))


def mu_from_keys(frames: FloatArray, key_frames: FloatArray, key_mu: FloatArray) -> FloatArray:
    """Normalised time at ``frames`` (any float frame numbers) by monotone cubic (PCHIP) interpolation
    through ``(key_frames, key_mu)`` (increasing); clamped to the first/last key outside."""
    kf = np.asarray(key_frames, dtype=np.float64)
    km = np.asarray(key_mu, dtype=np.float64)
    f = np.asarray(frames, dtype=np.float64)
    if kf.ndim != 1 or kf.shape != km.shape or len(kf) < 1:
        raise ClubError("key_frames and key_mu must be 1-D of equal length >= 1")
    if len(kf) == 1:
        return np.full(f.shape, km[0])
    if np.any(np.diff(kf) <= 0):
        raise ClubError(f"key frames must be strictly increasing, got {kf}")
    if len(kf) == 2:
        return np.asarray(np.interp(f, kf, km))
    out = PchipInterpolator(kf, km, extrapolate=False)(np.clip(f, kf[0], kf[-1]))
    return np.asarray(out)
