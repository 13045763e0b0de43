"""Putting strokes: the stroke cue of the club track and the putt's key postures in the image.

Stroke cue (:class:`StrokeCue`): how high the hands rise above their address height, in shaft lengths
(the image length of the shaft at address, so the cue is free of image size and distance, and a
vertical rise reads the same from every azimuth): a full swing lifts the hands by half a shaft length
or more within its backswing, a putt by a few percent. ``rise >= swing_rise`` decides 'swing' as soon as
it happens; a putt is decided when the putt's key postures are found with the hands still low.
A stroke needs a backstroke and a forward stroke of at least ``min_travel`` image heights (half of it
back) and, while streaming, ``confirm_s`` of rest after its finish (speeds under ``rest_fraction`` of
the peak) and a forward stroke of ``stream_travel`` image heights (a smaller one waits for the end of
the stream).

Putt key postures (:func:`putt_keys`), the image version of :mod:`golf_tracking.core.mocap.keyposes`'s
putt rules: on s(t), the displacement of a point of the shaft (``head_weight``: halfway from the grip
to the head; the hands alone barely move in the image down the line, the head lags them face-on) along
the principal direction of its image path (face-on horizontal, down the line mostly vertical: the
putter moves along the line of sight and perspective shows it), after a running median (0.15 s) and
~50 ms smoothing: the forward stroke = the largest rise of s within a second (which fixes the sign),
top = lowest s before it, address = the last frame before the backstroke's fastest whose speed is under
``still_fraction`` of that peak, impact = where s comes back to its address value, finish = the first
frame after the forward stroke's fastest whose speed is under ``finish_fraction`` of its peak.

:class:`PuttDetector` streams them with the interface of :class:`golf_tracking.core.club.phases.
PhaseDetector` (``update``, ``finish_stream``, ``mu_for``, ``keys``, ``history``): the four postures
are emitted together once the club has rested ``confirm_s`` after the finish.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubError
from golf_tracking.core.club.phases import (
    DEFAULT_KEY_TIMES,
    PHASES,
    PhaseConfig,
    PhaseDetection,
    PhaseDetector,
    fill_gaps,
    mu_from_keys,
)
from golf_tracking.core.mocap.keyposes import moving_average

__all__ = ["STROKE_CHOICES", "PuttConfig", "PuttDetector", "StrokeCue", "StrokePhases", "putt_keys"]

#: Values of a stroke setting: 'auto' (from the images), or the stroke given.
STROKE_CHOICES: tuple[str, ...] = ("auto", "swing", "putt")


@dataclass(frozen=True)
class PuttConfig:
    """Putt rules (module docstring). Times in s; fractions of the stroke's peak speed."""

    median_s: float = 0.15
    smooth_s: float = 0.05
    speed_s: float = 0.1
    still_fraction: float = 0.05
    finish_fraction: float = 0.1
    min_travel: float = 0.01  # travel (image heights) below which nothing is a stroke
    head_weight: float = 0.5  # the point followed: grip + head_weight x (head - grip)
    confirm_s: float = 0.3
    rest_fraction: float = 0.25  # speeds after the finish stay under this fraction of the peak
    stream_travel: float = 0.04  # forward travel (image heights) a putt decided before the end needs
    swing_rise: float = 0.3  # hands' rise, shaft lengths, that makes a full swing
    key_times: tuple[float, float, float, float] = DEFAULT_KEY_TIMES

    def __post_init__(self) -> None:
        for name in ("median_s", "smooth_s", "speed_s", "confirm_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ClubError(f"{name} must be finite and >= 0, got {v}")
        for name in ("still_fraction", "finish_fraction", "min_travel", "swing_rise", "rest_fraction",
                 "head_weight", "stream_travel"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ClubError(f"{name} must be finite and > 0, got {v}")


def putt_keys(points: FloatArray, fps: float, image_height: int, config: PuttConfig | None = None,
              final: bool = True) -> tuple[int, int, int, int] | None:
    """(address, top, impact, finish) frame positions of a putt from a tracked point's image path.

    points: (F, 2) px (NaN = lost; gaps interpolated); fps: Hz; image_height: px. ``final``: the end of
    the stream (else the club must have rested ``confirm_s`` after the finish). None when no stroke is
    found (too short, the point travels less than ``min_travel`` image heights, no rest after it).
    """
    cfg = config or PuttConfig()
    p = fill_gaps(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    f = len(p)

    def sec(t: float) -> int:
        return max(1, int(round(t * fps)))

    if f < 8 or not np.all(np.isfinite(p)):
        return None
    k = max(3, sec(cfg.median_s) | 1)
    p = moving_average(median_filter(p, size=(k, 1), mode="nearest"), sec(cfg.smooth_s))
    d = p - p.mean(axis=0)
    s = d @ np.linalg.svd(d, full_matrices=False)[2][0]
    travel = cfg.min_travel * image_height
    if np.ptp(s) < travel:
        return None
    # the forward stroke: the largest rise of s within a second (either sign of the axis)
    w = min(sec(1.0), f - 1)
    ahead = np.array([s[i: i + w + 1].max() - s[i] for i in range(f)])
    behind = np.array([s[i] - s[i: i + w + 1].min() for i in range(f)])
    if behind.max() > ahead.max():
        s, ahead = -s, behind
    start = int(np.argmax(ahead))
    peak = start + int(np.argmax(s[start: start + w + 1]))
    lo = max(0, start - sec(0.5))
    top = lo + int(np.argmin(s[lo: peak + 1]))
    rise = s[peak] - s[top]
    lo = max(0, top - sec(1.5))
    level = float(np.max(s[lo: top + 1]))
    if level - s[top] < 0.5 * travel or rise < travel or top < 2 or peak <= top:
        return None  # no backstroke, or no forward stroke: jitter, not a putt
    vs = moving_average(np.gradient(s) * fps, sec(cfg.speed_s))
    # address: the last frame before the backstroke's fastest where its speed is under still_fraction
    i_back = lo + int(np.argmin(vs[lo: top]))
    still = np.nonzero(vs[lo: i_back] >= cfg.still_fraction * vs[i_back])[0]
    address = lo + int(still[-1]) if still.size else lo
    ref = s[address]
    cross = np.nonzero(s[top: peak + 1] >= ref)[0]
    if not cross.size:
        return None
    impact = top + int(cross[0])
    if impact > top and abs(s[impact - 1] - ref) < abs(s[impact] - ref):
        impact -= 1
    impact = max(impact, top + 1)
    # finish: the first frame after the forward stroke's fastest under finish_fraction of its speed
    i_fwd = top + int(np.argmax(vs[top: peak + 1]))
    slow = np.nonzero(vs[i_fwd:] < cfg.finish_fraction * vs[i_fwd])[0]
    finish = i_fwd + int(slow[0]) if slow.size else peak
    finish = max(finish, impact + 1)
    if not final:
        after = s[peak:]
        if len(after) <= sec(cfg.confirm_s) or after.min() < s[peak] - cfg.rest_fraction * rise:
            return None  # not at rest yet, or moving back (a full swing's takeaway looks like this)
        if rise < cfg.stream_travel * image_height:
            return None  # while streaming a small wiggle is not taken for the stroke: wait for the end
    return address, top, impact, finish


class StrokeCue:
    """The hands' rise above address in shaft lengths, as the track comes (module docstring).

    ``update(hands (2,), head (2,))`` px (NaN = unknown); ``rise``: the largest so far of the running
    median over ``median_frames`` valid frames (a few mistaken frames do not make a swing, whose hands
    stay high for about a second; NaN before a reference); ``address_frames``: valid frames that make the
    address reference (their median).
    """

    def __init__(self, address_frames: int = 5, median_frames: int = 9) -> None:
        if address_frames < 1 or median_frames < 1:
            raise ClubError(f"address_frames and median_frames must be >= 1, got {address_frames}, "
                            f"{median_frames}")
        self.address_frames, self.median_frames = int(address_frames), int(median_frames)
        self._ref: list[tuple[float, float]] = []  # (hands v, shaft length px)
        self._recent: list[float] = []
        self.rise = float("nan")

    def update(self, hands: FloatArray, head: FloatArray) -> float:
        h, c = np.asarray(hands, dtype=np.float64), np.asarray(head, dtype=np.float64)
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(c))):
            return self.rise
        if len(self._ref) < self.address_frames:
            self._ref.append((float(h[1]), float(np.hypot(*(c - h)))))
            if len(self._ref) < self.address_frames:
                return self.rise
            self.rise = 0.0
        ref = np.median(np.array(self._ref), axis=0)
        self._recent = [*self._recent[-(self.median_frames - 1):], float(h[1])] if self.median_frames > 1 \
            else [float(h[1])]
        r = (ref[0] - float(np.median(self._recent))) / max(float(ref[1]), 1.0)
        self.rise = max(self.rise, r)
        return self.rise


class PuttDetector:
    """Streaming putt key postures (module docstring); ``fps`` Hz, ``image_height`` px."""

    def __init__(self, fps: float, image_height: int, config: PuttConfig | None = None) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise ClubError(f"fps must be positive, got {fps}")
        if image_height < 1:
            raise ClubError(f"image_height must be >= 1, got {image_height}")
        self.config = config or PuttConfig()
        self.fps, self.height = float(fps), int(image_height)
        self._idx: list[int] = []
        self._stamp: list[int] = []
        self._points: list[FloatArray] = []
        self.keys: dict[str, PhaseDetection] = {}
        self.history: list[PhaseDetection] = []

    def update(self, index: int, stamp_ns: int, hands: FloatArray, angle: float = float("nan"),
               head: FloatArray | None = None) -> list[PhaseDetection]:
        """Add frame ``index``'s final hands and club head ((2,) px, NaN if unknown; the point
        ``head_weight`` of the way from the grip to the head is followed, the hands without a head);
        returns the new events (all four at once)."""
        del angle
        h = np.asarray(hands, dtype=np.float64).reshape(2)
        pt = h if head is None else h + self.config.head_weight * (np.asarray(head, dtype=np.float64) - h)
        self._idx.append(int(index))
        self._stamp.append(int(stamp_ns))
        self._points.append(pt)
        return self._decide(final=False)

    def finish_stream(self) -> list[PhaseDetection]:
        """End of stream: a finish at the very end is accepted."""
        return self._decide(final=True)

    def _decide(self, final: bool) -> list[PhaseDetection]:
        if self.keys:
            return []
        keys = putt_keys(np.array(self._points), self.fps, self.height, self.config, final=final)
        if keys is None:
            return []
        out = []
        for phase, pos in zip(PHASES, keys):
            ev = PhaseDetection(phase, self._idx[pos], self._stamp[pos], self._idx[-1], self._stamp[-1])
            self.keys[phase] = ev
            self.history.append(ev)
            out.append(ev)
        return out

    def mu_for(self, index: int) -> float:
        """Initial normalised time of frame ``index``: the spline through the keys once known, else 0."""
        if int(index) not in self._idx or not self.keys:
            return float(self.config.key_times[0])
        p = self._idx.index(int(index))
        kf = np.array([self._idx.index(self.keys[ph].index) for ph in PHASES], dtype=np.float64)
        km = np.array(self.config.key_times, dtype=np.float64)
        return float(mu_from_keys(np.array([float(p)]), kf, km)[0])


class StrokePhases:
    """Key postures by stroke: a full swing's rules (:class:`PhaseDetector`), a putt's
    (:class:`PuttDetector`), or (``stroke='auto'``) both, the events of the putt rules kept while the
    hands stay under ``swing_rise`` shaft lengths above address (:class:`StrokeCue`), those of the
    swing rules once they rise higher. ``fps`` Hz, ``image_height`` px.
    """

    def __init__(self, fps: float, image_height: int, phase_config: PhaseConfig | None = None,
                 stroke: str = "auto", putt_config: PuttConfig | None = None) -> None:
        if stroke not in ("auto", "swing", "putt"):
            raise ClubError(f"stroke must be auto, swing or putt, got {stroke!r}")
        pc = phase_config or PhaseConfig()
        self.stroke_param = stroke
        self.putt_config = putt_config or PuttConfig(key_times=pc.key_times)
        self.swing = PhaseDetector(fps, image_height, pc)
        self.putt = PuttDetector(fps, image_height, self.putt_config)
        self.cue = StrokeCue()

    @property
    def stroke(self) -> str:
        """The stroke whose events are published now: 'swing' or 'putt'."""
        if self.stroke_param != "auto":
            return self.stroke_param
        rise = self.cue.rise
        return "swing" if np.isfinite(rise) and rise >= self.putt_config.swing_rise else "putt"

    def update(self, index: int, stamp_ns: int, hands: FloatArray, head: FloatArray,
               angle: float = float("nan")) -> list[PhaseDetection]:
        """Frame ``index``'s final hands and club head ((2,) px, NaN if unknown) and shaft angle (rad);
        returns the new events of the stroke's rules."""
        self.cue.update(hands, head)
        swing = self.swing.update(index, stamp_ns, hands, angle)
        putt = self.putt.update(index, stamp_ns, hands, angle, head)
        return putt if self.stroke == "putt" else swing

    def finish_stream(self) -> list[PhaseDetection]:
        """End of stream: what the stroke's rules can still decide."""
        swing, putt = self.swing.finish_stream(), self.putt.finish_stream()
        return putt if self.stroke == "putt" else swing

    def mu_for(self, index: int) -> float:
        """Initial normalised time of frame ``index``: the putt rules' once they found the putt, else the
        swing rules' (whose takeaway advance also starts a putt's backstroke)."""
        return (self.putt if self.stroke == "putt" and self.putt.keys else self.swing).mu_for(index)
