"""The output hands of detected frames over time: each detection's hands refined along its shaft
(:func:`~golf_tracking.core.club.refine.refined_hands`, cached per frame and hypothesis), then a robust
fit over time (:mod:`golf_tracking.core.club.smooth`): the refined hands of the last ``smooth_past``
detections, this frame and the look-ahead path's detections are fitted by a RANSAC quadratic in time;
a frame that is an outlier of it (the hands slipped along the shaft onto the trail hand, a limb or a
break in the edges) has its hands moved along its own shaft line to the fit. Inside the look-ahead: no
extra latency. Points ``(2,) float64`` px; frames are integer indices.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.dp import DPNode, TrackState
from golf_tracking.core.club.refine import colour_trim_applies, hands_point, refined_hands
from golf_tracking.core.club.silhouette import TrackFrame
from golf_tracking.core.club.smooth import correct_along_shaft, evaluate_quadratic, robust_quadratic

__all__ = ["OutputHands"]


class OutputHands:
    """Refined and robustly smoothed output hands of a stream of detections (see the module docstring)."""

    def __init__(self, config: ClubConfig):
        self.config = config
        # refined hands of recent detected frames (before the robust fit moved them), for that fit
        self._history: deque[tuple[int, FloatArray]] = deque(maxlen=max(config.refine.smooth_past, 1))
        # (frame index, hypothesis) -> [DP hands (2), refined hands (2)] px, reused across look-aheads
        self._refined: dict[tuple[int, int], FloatArray] = {}

    def refined_at(self, frame: TrackFrame, node: DPNode, state: TrackState | None, s: float) -> FloatArray:
        """Output hands point ((2,) px) of the path ``node`` of ``frame`` (a detection: its head is set)
        before the fit over time, with the track's current ``state`` (which decides the colour trim).
        Cached per (frame, hypothesis): a look-ahead frame's path node is usually the same hypothesis
        (its hands within ``reuse_px`` on the same line) when the frame itself is finalised, and the
        bar's end barely depends on where the walk starts."""
        assert node.head is not None
        cfg = self.config
        hands, head = node.hands, node.head
        if frame.image is None:
            return hands_point(hands, head, cfg.grip_extension)
        key = (frame.index, node.cand)
        hit = self._refined.get(key)
        if hit is not None and float(np.hypot(*(hit[:2] - hands))) <= cfg.refine.reuse_px * s:
            return hit[2:].copy()
        trim = state is not None and colour_trim_applies(state.omega, state.hands_vel, frame, hands, cfg, s)
        got = refined_hands(frame, node.cand, hands, head, node.measured, trim, cfg, s)
        self._refined[key] = np.concatenate([hands, got])
        return got

    def smoothed(
        self,
        index: int,
        hands: FloatArray,
        head: FloatArray,
        ahead: Sequence[tuple[DPNode, TrackFrame]],
        state: TrackState | None,
        s: float,
    ) -> FloatArray:
        """``hands`` of frame ``index`` (shaft ``hands -> head``) moved along their shaft line to the
        robust quadratic fit over the last ``smooth_past`` detected frames, this one and the look-ahead
        path's detections ``ahead`` (node, frame), when this frame is an outlier of it."""
        r = self.config.refine
        if r.smooth_past == 0:
            return hands
        for k in [k for k in self._refined if k[0] < index]:
            del self._refined[k]
        obs = [(i, h) for i, h in self._history if index - i <= r.smooth_past]
        self._history.append((index, hands.copy()))
        obs.append((index, hands))
        cur = len(obs) - 1
        tol = r.smooth_tol_px * s
        for node, fr in ahead:
            if node.cand >= 0 and node.head is not None:
                obs.append((fr.index, self.refined_at(fr, node, state, s)))
        t = np.array([float(i) for i, _ in obs])
        fit = robust_quadratic(t, np.array([h for _, h in obs]), tol, r.smooth_min_inliers)
        if fit is None or fit[1][cur]:
            return hands
        return correct_along_shaft(hands, head, evaluate_quadratic(fit[0], t, float(index)))
