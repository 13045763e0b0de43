"""Named joints tracked by one vectorised WSL tracker, with the hidden-joint rule.

Points ``uv`` (N, 2) float64 image px in the tracker's name order, NaN when lost or not initialised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.joints.wsl import WSLTracker
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["JointObservations", "MultiJointTracker"]


@dataclass(frozen=True)
class JointObservations:
    """Per-frame output of :class:`MultiJointTracker`, in its name order: ``uv`` (N, 2) px (NaN when
    lost or not initialised), ``confidence`` (N,) in [0, 1], ``lost`` (N,) bool, ``occluded`` (N,)
    bool (a position is reported but it is not evidence of this joint: confidence 0)."""

    names: tuple[str, ...]
    uv: FloatArray
    confidence: FloatArray
    lost: BoolArray
    occluded: BoolArray


class MultiJointTracker:
    """Named joints tracked by one vectorised :class:`WSLTracker` (one patch per joint).

    A joint can be declared *hidden* at initialisation (its patch shows another, nearer joint, e.g.
    the far knee behind the near one down the line; see
    :func:`golf_tracking.core.joints.address_init.hidden_at_address`). Its patch is tracked like any other,
    but while it stays within :attr:`shared_radius_px` of another joint's patch the two share most of
    their pixels, so it is no independent evidence: the joint is reported ``occluded`` with
    confidence 0. Once its patch has moved away from every other one it holds its own structure and
    reports its confidence again.
    """

    def __init__(self, names: tuple[str, ...], config: WSLConfig | None = None) -> None:
        if not names or len(set(names)) != len(names):
            raise ValueError(f"joint names must be unique and non-empty, got {names!r}")
        self.names = tuple(names)
        self.config = config or WSLConfig()
        self.tracker = WSLTracker(len(self.names), self.config)
        self._hidden = np.zeros(len(self.names), bool)

    @property
    def initialized(self) -> bool:
        """True once any joint has been initialised."""
        return bool(self.tracker.active.any())

    @property
    def shared_radius_px(self) -> float:
        """Patch centres closer than this (px) share most of their pixels."""
        return self.config.shared_radius * self.config.patch_radius_px

    def initialize(self, image: npt.NDArray[np.generic], uv: npt.ArrayLike,
                   hidden: npt.ArrayLike | None = None) -> None:
        """Start tracks at ``uv`` (N, 2) px in name order; rows with NaN are left as they are.
        ``hidden`` (N,) bool: joints whose initial patch shows another joint (default none)."""
        pts = np.asarray(uv, dtype=np.float64)
        flags = np.zeros(len(self.names), bool) if hidden is None else np.asarray(hidden, dtype=bool)
        if flags.shape != (len(self.names),):
            raise ValueError(f"hidden must have shape ({len(self.names)},), got {flags.shape}")
        self.tracker.initialize(image, pts)
        given = np.all(np.isfinite(pts), axis=1)
        self._hidden[given] = flags[given]

    def occluded(self, uv: npt.ArrayLike) -> BoolArray:
        """(N,) bool: hidden joints whose position ``uv`` (N, 2) px is within
        :attr:`shared_radius_px` of another joint's."""
        p = np.asarray(uv, dtype=np.float64)
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        out: BoolArray = self._hidden & np.any(np.nan_to_num(d, nan=np.inf) < self.shared_radius_px, axis=1)
        return out

    def step(self, image: npt.NDArray[np.generic]) -> JointObservations:
        """Track every initialised joint in ``image``."""
        est = self.tracker.track(image)
        occluded = self.occluded(est.center)
        return JointObservations(self.names, est.center, np.where(occluded, 0.0, est.confidence), est.lost,
                                 occluded)
