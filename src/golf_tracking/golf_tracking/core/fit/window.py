"""Sliding-window state layout, per-frame observations and the fitted-frame history.

State of a window of ``f`` frames (``n = m + f + 6 f [+ 1] [+ 1]`` float64)::

    x = [alpha_0..alpha_{m-1},  mu_1..mu_f,  G_1..G_f,  (log_scale),  (log_focal)]

* ``alpha`` (m,) PCA weights of the motion model, shared by the window;
* ``mu_t`` normalised swing time of frame t in [0, 1];
* ``G_t`` (6,) pose of the motion model's world (``golfer``) frame in ``camera_optical`` for frame t (the
  model carries the pelvis motion itself): translation (m) then a rotation vector
  ``w`` (rad) *relative to the window's reference rotation*: ``R_t = exp([w]x) @ R_ref``. Keeping the
  rotation local keeps it small, so priors on it are linear and there is no wrap-around at pi;
* optional global ``log_scale`` (body size relative to the model's nominal size) and ``log_focal`` (focal
  length relative to the CameraInfo guess), refined over the first windows and then frozen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.errors import FitError

__all__ = ["Correspondences", "FrameEstimate", "FrameObservation", "History", "StateLayout", "cross"]


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross products of 3-vectors (..., 3): np.cross's formula without its per-call overhead (it is
    called on tiny arrays in the fit's inner loops)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


@dataclass(frozen=True)
class StateLayout:
    """Index bookkeeping of the window state ``x`` (see the module docstring)."""

    n_alpha: int
    n_frames: int
    refine_scale: bool = False
    refine_focal: bool = False

    def __post_init__(self) -> None:
        if self.n_alpha < 0 or self.n_frames < 1:
            raise FitError(
                f"StateLayout needs n_alpha >= 0 and n_frames >= 1, got {self.n_alpha}, {self.n_frames}"
            )

    @property
    def n(self) -> int:
        return self.n_alpha + 7 * self.n_frames + int(self.refine_scale) + int(self.refine_focal)

    @property
    def alpha(self) -> slice:
        return slice(0, self.n_alpha)

    @property
    def mu(self) -> slice:
        return slice(self.n_alpha, self.n_alpha + self.n_frames)

    def g(self, t: int) -> slice:
        """Slice of G_t (6,) in x."""
        s = self.n_alpha + self.n_frames + 6 * t
        return slice(s, s + 6)

    @property
    def scale_index(self) -> int | None:
        return self.n_alpha + 7 * self.n_frames if self.refine_scale else None

    @property
    def focal_index(self) -> int | None:
        if not self.refine_focal:
            return None
        return self.n_alpha + 7 * self.n_frames + int(self.refine_scale)

    def frame_columns(self, t: int) -> NDArray[np.intp]:
        """Columns frame t's data residuals depend on: alpha, mu_t, G_t and the globals."""
        cols = list(range(self.n_alpha)) + [self.mu.start + t] + list(range(self.g(t).start, self.g(t).stop))
        cols += [i for i in (self.scale_index, self.focal_index) if i is not None]
        return np.array(cols, dtype=np.intp)

    def pack(
        self, alpha: FloatArray, mu: FloatArray, g: FloatArray, log_scale: float = 0.0, log_focal: float = 0.0
    ) -> FloatArray:
        """x (n,) from alpha (m,), mu (f,), G (f, 6) and the globals (ignored when not refined)."""
        parts = [
            np.asarray(alpha, float).reshape(self.n_alpha),
            np.asarray(mu, float).reshape(self.n_frames),
            np.asarray(g, float).reshape(6 * self.n_frames),
        ]
        if self.refine_scale:
            parts.append(np.array([log_scale], float))
        if self.refine_focal:
            parts.append(np.array([log_focal], float))
        return np.concatenate(parts)

    def unpack(
        self, x: FloatArray, log_scale: float = 0.0, log_focal: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Batched x (B, n) -> alpha (B, m), mu (B, f), G (B, f, 6), log_scale (B,), log_focal (B,).

        Globals not in the state take the fixed values given."""
        x = np.asarray(x, dtype=np.float64)
        b = x.shape[0]
        alpha = x[:, self.alpha]
        mu = x[:, self.mu]
        g = x[:, self.n_alpha + self.n_frames : self.n_alpha + 7 * self.n_frames].reshape(b, self.n_frames, 6)
        si, fi = self.scale_index, self.focal_index
        ls = x[:, si] if si is not None else np.full(b, log_scale)
        lf = x[:, fi] if fi is not None else np.full(b, log_focal)
        return alpha, mu, g, ls, lf


@dataclass(frozen=True, eq=False)
class Correspondences:
    """Model surface points of frame t-1 matched into frame t.

    part: (C,) int64 ellipsoid index; local: (C, 3) point in that ellipsoid's unit-sphere frame (the point
    is ``c + R diag(r) local``, so it moves with the part); target: (C, 2) matched pixel in frame t, px;
    weight: (C,) in [0, 1] (matching score).
    """

    part: NDArray[np.int64]
    local: FloatArray
    target: FloatArray
    weight: FloatArray

    @staticmethod
    def empty() -> Correspondences:
        return Correspondences(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0))

    def __len__(self) -> int:
        return int(self.part.shape[0])


@dataclass(frozen=True, eq=False)
class FrameObservation:
    """Everything observed in one image, as arrays (camera_optical frame, px).

    stamp_ns: image stamp, ns.
    joint_uv: (Q, 2) px observed 2-D points, NaN = not observed; joint_conf: (Q,) confidence in [0, 1];
        their names follow the objective's observation table (``ObservationTable``).
    sil_px: (S, 2) px foreground sample pixels (S may be 0: no mask).
    outside: (H/s, W/s) float32 distance (px at full resolution) to the nearest foreground pixel (0
        inside), sampled every ``outside_step`` px, or None (no mask).
    corr: correspondences from the previous frame (may be empty).
    mu_init: club tracker's initial normalised time, NaN if none.
    """

    stamp_ns: int
    joint_uv: FloatArray
    joint_conf: FloatArray
    sil_px: FloatArray
    outside: NDArray[np.float32] | None = None
    outside_step: int = 1
    corr: Correspondences = field(default_factory=Correspondences.empty)
    mu_init: float = float("nan")

    def __post_init__(self) -> None:
        uv = np.asarray(self.joint_uv, dtype=np.float64).reshape(-1, 2)
        conf = np.asarray(self.joint_conf, dtype=np.float64).reshape(-1)
        if conf.shape[0] != uv.shape[0]:
            raise FitError(f"joint_conf has {conf.shape[0]} entries for {uv.shape[0]} joint_uv rows")
        conf = np.where(np.isfinite(uv).all(axis=1) & np.isfinite(conf), np.clip(conf, 0.0, 1.0), 0.0)
        object.__setattr__(self, "joint_uv", np.where(np.isfinite(uv), uv, 0.0))
        object.__setattr__(self, "joint_conf", conf)
        object.__setattr__(self, "sil_px", np.asarray(self.sil_px, dtype=np.float64).reshape(-1, 2))


@dataclass(frozen=True, eq=False)
class FrameEstimate:
    """The fit of one frame: alpha (m,), mu, G as ``root_position`` (3,) m and ``root_rotation`` (3, 3)
    (the model world frame's pose in camera_optical), and the globals (log scale, log focal factor)."""

    stamp_ns: int
    alpha: FloatArray
    mu: float
    root_position: FloatArray
    root_rotation: FloatArray
    log_scale: float
    log_focal: float


class History:
    """The last few fitted frames (newest last): warm starts, priors and the reference rotation."""

    def __init__(self, keep: int) -> None:
        if keep < 2:
            raise FitError(f"History must keep at least 2 frames, got {keep}")
        self.keep = keep
        self.frames: list[FrameEstimate] = []

    def __len__(self) -> int:
        return len(self.frames)

    def push(self, est: FrameEstimate) -> None:
        self.frames.append(est)
        del self.frames[: -self.keep]

    def replace_tail(self, ests: list[FrameEstimate]) -> None:
        """Overwrite the newest ``len(ests)`` frames with refined estimates (same stamps, in order)."""
        n = len(ests)
        if n > len(self.frames):
            raise FitError("History.replace_tail: more estimates than frames held")
        for i, e in enumerate(ests):
            if self.frames[len(self.frames) - n + i].stamp_ns != e.stamp_ns:
                raise FitError("History.replace_tail: stamps do not match")
        self.frames[len(self.frames) - n :] = ests

    def clear(self) -> None:
        self.frames.clear()
