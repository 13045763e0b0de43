"""Key postures of a swing (address, top of backswing, impact, finish) found from hand kinematics.

Full swing (hands travel > 0.25 m vertically), on the hand midpoint h(t) (height) and its speed v(t),
both smoothed over ~50 ms:

* impact: lowest hands within 0.1 s of the peak hand speed (club head lowest near its peak speed
  when a club is measured);
* top: highest hands in the 1.5 s before impact;
* address: takeaway onset, the last frame before the backswing's fastest hands where
  v < max(0.25 m/s, 5 % of peak);
* finish: slowest hands 0.25..0.9 s after impact (the follow-through comes to rest; the first
  frame within 1 % of the peak speed of that minimum).

Putt (hands move mostly horizontally): on s(t), the hands' displacement along the stance axis (toward
the target), the forward stroke is the largest rise of s; top = lowest s before it, address = the last
local maximum of s before the top (backstroke onset), impact = where s comes back to its address value,
finish = first frame after impact where the forward
speed falls below 10 % of its peak.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, MotionClip

__all__ = [
    "KEY_POSTURES",
    "KeyPostures",
    "find_key_postures",
    "find_key_postures_from_points",
    "hands_midpoint",
    "moving_average",
    "stance_axis",
]

KEY_POSTURES: tuple[str, ...] = ("address", "top", "impact", "finish")


@dataclass(frozen=True)
class KeyPostures:
    """Frame indices of the four key postures (strictly increasing)."""

    address: int
    top: int
    impact: int
    finish: int

    def __post_init__(self) -> None:
        if not (0 <= self.address < self.top < self.impact < self.finish):
            raise MocapError(f"key postures must be increasing frame indices, got {self}")

    def as_array(self) -> NDArray[np.int64]:
        """(4,) int64 frames in KEY_POSTURES order."""
        return np.array([self.address, self.top, self.impact, self.finish], dtype=np.int64)


def moving_average(x: FloatArray, width: int) -> FloatArray:
    """Centred moving average of (N, ...) along axis 0, edges padded by repetition; ``width`` is
    rounded up to odd. Series shorter than 2 samples are returned as they are."""
    if width <= 1 or len(x) < 2:
        return x
    w = width | 1
    pad = [(w // 2, w // 2)] + [(0, 0)] * (x.ndim - 1)
    xp = np.pad(x, pad, mode="edge")
    c = np.cumsum(xp, axis=0)
    c = np.concatenate([np.zeros_like(c[:1]), c], axis=0)
    return np.asarray((c[w:] - c[:-w]) / w)


def find_key_postures_from_points(
    hands: FloatArray,
    frame_rate: float,
    stance_axis: FloatArray | None = None,
    club_head: FloatArray | None = None,
    kind: str = "auto",
) -> KeyPostures:
    """Key postures from the hands' trajectory.

    hands: (F, 3) metres, hand midpoint, any z-up frame.
    frame_rate: Hz.
    stance_axis: (3,) horizontal direction toward the target (needed for putts; default: the main
        horizontal direction of the hands' motion).
    club_head: optional (F, 3) metres (NaN where missing), refines impact.
    kind: "full_swing", "putt" or "auto".
    Raises ValueError when the motion does not contain a swing.
    """
    h = np.asarray(hands, dtype=np.float64)
    f = h.shape[0]
    if h.ndim != 2 or h.shape[1] != 3 or f < 8:
        raise MocapError(f"hands must be (F>=8, 3), got {h.shape}")
    if not np.all(np.isfinite(h)):
        raise MocapError("hands trajectory has NaN/inf samples; fill gaps first")
    win = max(1, int(round(0.05 * frame_rate)))
    hs = moving_average(h, win)
    v = moving_average(np.linalg.norm(np.gradient(hs, axis=0), axis=1) * frame_rate, win)
    if kind == "auto":
        kind = "full_swing" if np.ptp(hs[:, 2]) > 0.25 else "putt"
    s = int(round(frame_rate))

    def sec(t: float) -> int:
        return max(1, int(round(t * frame_rate)))

    if kind == "full_swing":
        height = hs[:, 2]
        i_v = int(np.argmax(v))
        lo, hi = max(0, i_v - sec(0.1)), min(f, i_v + sec(0.1) + 1)
        impact = lo + int(np.argmin(height[lo:hi]))
        if club_head is not None:
            ch = np.asarray(club_head, dtype=np.float64)
            ok = np.all(np.isfinite(ch), axis=1)
            if ok[lo:hi].any():
                z = np.where(ok, ch[:, 2], np.inf)
                impact = lo + int(np.argmin(z[lo:hi]))
        lo = max(0, impact - sec(1.5))
        if impact - lo < 2:
            raise MocapError("no backswing before the fastest hand motion")
        top = lo + int(np.argmax(height[lo:impact]))
        thr = max(0.25, 0.05 * float(v.max()))
        # the hands also slow down at the top: search before the backswing's fastest frame
        i_back = lo + int(np.argmax(v[lo:top]))
        still = np.nonzero(v[:i_back] < thr)[0]
        address = int(still[-1]) if still.size else 0
        lo, hi = min(f - 1, impact + sec(0.25)), min(f, impact + sec(0.9) + 1)
        if hi - lo < 1:
            raise MocapError("motion ends too soon after impact to find the finish")
        # first frame within 1 % of peak speed of the slowest (a still tail has no unique minimum)
        win_v = v[lo:hi]
        finish = lo + int(np.nonzero(win_v <= win_v.min() + 0.01 * float(v.max()))[0][0])
    elif kind == "putt":
        if stance_axis is None:
            d = hs[:, :2] - hs[:, :2].mean(axis=0)
            axis2 = np.linalg.svd(d, full_matrices=False)[2][0]
            axis = np.array([axis2[0], axis2[1], 0.0])
        else:
            axis = np.asarray(stance_axis, dtype=np.float64).copy()
            axis[2] = 0.0
        axis /= max(float(np.linalg.norm(axis)), 1e-12)
        sp = hs @ axis
        if stance_axis is None:
            # orient so that the largest one-second rise is positive (the forward stroke)
            rise = sp[min(s, f - 1):] - sp[: f - min(s, f - 1)]
            if rise.size and -rise.min() > rise.max():
                sp = -sp
        vel = np.gradient(sp) * frame_rate
        vs = moving_average(vel, sec(0.1))
        i_fwd = int(np.argmax(vs))
        lo = max(0, i_fwd - sec(1.5))
        top = lo + int(np.argmin(sp[lo: i_fwd + 1]))
        # backstroke onset: last frame before the top where s stops rising backward in time
        back = np.nonzero(vs[:top] >= 0.0)[0]
        address = int(back[-1]) if back.size else 0
        if address >= top:
            address = max(0, top - 1)
        ref = sp[address]
        cross = np.nonzero(sp[top:] >= ref)[0]
        impact = top + (int(cross[0]) if cross.size else int(np.argmax(vel[top:])))
        impact = max(impact, top + 1)
        slow = np.nonzero(vs[impact + 1:] < 0.1 * vs[i_fwd])[0]
        if not slow.size:
            raise MocapError("motion ends before the putting stroke comes to rest")
        finish = impact + 1 + int(slow[0])
    else:
        raise MocapError(f"kind must be 'full_swing', 'putt' or 'auto', got {kind!r}")
    return KeyPostures(address, top, impact, finish)


def hands_midpoint(positions: FloatArray) -> FloatArray:
    """(..., 3) midpoint of the two hand points from joint positions (..., J, 3)."""
    return np.asarray(0.5 * (positions[..., JOINT_INDEX["left_hand"], :]
                             + positions[..., JOINT_INDEX["right_hand"], :]))


def stance_axis(positions: FloatArray, handedness: str = "right") -> FloatArray:
    """(3,) horizontal unit vector toward the target at one frame's joints (J, 3): trail -> lead ankle."""
    lead, trail = ("left_ankle", "right_ankle") if handedness == "right" else ("right_ankle", "left_ankle")
    d = positions[JOINT_INDEX[lead]] - positions[JOINT_INDEX[trail]]
    d = np.array([d[0], d[1], 0.0])
    n = float(np.linalg.norm(d))
    if n < 1e-6:
        raise MocapError("ankles coincide horizontally: cannot tell the stance direction")
    return np.asarray(d / n)


def find_key_postures(clip: MotionClip, kind: str = "auto") -> KeyPostures:
    """Key postures of a clip (frame indices into the clip); uses the measured club when present."""
    pos = clip.positions()
    hands = hands_midpoint(pos)
    axis = stance_axis(pos[0], clip.handedness)
    head = None if clip.club is None else clip.club[:, 1]
    return find_key_postures_from_points(hands, clip.frame_rate, axis, head, kind)
