"""Streaming club-shaft tracker in monocular video, after Lepetit, Shahrokhni & Fua (CVPR 2003).

:class:`ClubTracker` composes the stages of the package, one module each:

1. per-frame shaft hypotheses (:mod:`~golf_tracking.core.club.candidates`);
2. a fixed-lag smoother: to finalise frame ``t`` it looks ``lookahead`` frames ahead and picks, by
   dynamic programming over frames ``t .. t + lookahead`` (:mod:`~golf_tracking.core.club.dp`), the
   hypotheses (or misses) most consistent with a constant-angular-velocity shaft whose hands point
   moves smoothly; the track starts by itself (:mod:`~golf_tracking.core.club.start`) and frames
   without a detection on the path are bridged (:mod:`~golf_tracking.core.club.bridge`);
3. the output hands of a detection: refined along the shaft in the image, onto the silhouette's crown
   at the top, up a hanging club at the finish (:mod:`~golf_tracking.core.club.refine`), and moved to a
   robust fit over time when they are an outlier of it (:mod:`~golf_tracking.core.club.hands`).

Conventions: pixels ``(u, v)``, u right, v down; the shaft *direction angle* is
``atan2(v_head - v_hands, u_head - u_hands)`` in radians, unwrapped over time (so a full swing spans
several radians continuously); segments are ``(4,) float64 [u1, v1, u2, v2]`` px; stamps in ns.

Latency contract: a frame's estimate is final (and returned by :meth:`ClubTracker.push`) once
``lookahead`` newer frames have been pushed, or on :meth:`ClubTracker.flush`. Every pushed frame is
returned exactly once, in order.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.bridge import bridge
from golf_tracking.core.club.candidates import (
    Candidates,
    detect_shaft_candidates,
    image_scale,
    line_segment_detector,
)
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.dp import DPNode, TrackState, best_path
from golf_tracking.core.club.hands import OutputHands
from golf_tracking.core.club.refine import crown_hands
from golf_tracking.core.club.silhouette import TrackFrame, body_distance
from golf_tracking.core.club.start import start_track

__all__ = ["ClubEstimate", "ClubTracker", "track_frames"]


@dataclass(frozen=True, eq=False)
class ClubEstimate:
    """Final club estimate of one frame. ``hands`` / ``head`` (2,) float64 px (NaN when unknown),
    ``angle`` rad (shaft direction, unwrapped; NaN when unknown), ``confidence`` in [0, 1],
    ``detected``: True when a shaft hypothesis of this frame was used (False when bridged/lost)."""

    index: int
    stamp_ns: int
    hands: FloatArray
    head: FloatArray
    angle: float
    confidence: float
    detected: bool

    @property
    def valid(self) -> bool:
        """Whether the frame has an estimate (not lost)."""
        return bool(np.isfinite(self.angle))


def _lost(frame: TrackFrame) -> ClubEstimate:
    nan2 = np.full(2, np.nan)
    return ClubEstimate(frame.index, frame.stamp_ns, nan2, nan2.copy(), float("nan"), 0.0, False)


class ClubTracker:
    """Streaming club tracker (see the module docstring). ``push`` one frame at a time."""

    def __init__(self, config: ClubConfig | None = None):
        self.config = config or ClubConfig()
        self._lsd = line_segment_detector(self.config.evidence.lsd_scale)
        self._pending: deque[TrackFrame] = deque()
        self._state: TrackState | None = None
        self._last_det: DPNode | None = None  # the last detection on the final path
        self._gap = 0
        self._scale = 1.0
        self._ref_len = 0.0  # longest recent visible shaft, px (foreshortening reference)
        self.frames_detected = 0
        self.frames_total = 0
        self._hands = OutputHands(self.config)
        # the last emitted hands (detected or bridged), for a bridge with no detection ahead
        self._out_hist: deque[tuple[int, FloatArray]] = deque(maxlen=self.config.refine.output_window)

    def push(
        self,
        index: int,
        stamp_ns: int,
        frame: NDArray[np.uint8] | None,
        mask: NDArray[np.uint8] | None,
        background: NDArray[np.uint8] | None = None,
    ) -> list[ClubEstimate]:
        """Add a frame ((H, W, 3) BGR or (H, W) grey uint8; None = unusable frame: no hypotheses) with
        its foreground mask and the background plate (either may be None). Returns the estimates that
        became final, in frame order (one per call once the look-ahead is full)."""
        if frame is not None:
            self._scale = image_scale(frame.shape[0])
            cands = detect_shaft_candidates(frame, mask, self.config, self._lsd, background)
        else:
            cands = Candidates.empty()
        dist = None
        if mask is not None and frame is not None and np.any(mask):
            dist = body_distance(mask, self.config)
        return self.push_candidates(index, stamp_ns, cands, mask, dist, frame)

    def push_candidates(
        self,
        index: int,
        stamp_ns: int,
        cands: Candidates,
        mask: NDArray[np.uint8] | None = None,
        body_dist: NDArray[np.float32] | None = None,
        image: NDArray[np.uint8] | None = None,
    ) -> list[ClubEstimate]:
        """Like :meth:`push` with precomputed hypotheses (tests, offline analysis); ``image`` (the
        frame) enables the final hands refinement along the shaft."""
        self._pending.append(TrackFrame(index, stamp_ns, cands, mask, body_dist, image))
        out: list[ClubEstimate] = []
        while len(self._pending) > self.config.lookahead:
            out.append(self._finalise_next())
        return out

    def flush(self) -> list[ClubEstimate]:
        """Finalise every pending frame (end of stream)."""
        out: list[ClubEstimate] = []
        while self._pending:
            out.append(self._finalise_next())
        return out

    @property
    def pending(self) -> int:
        """Frames pushed but not yet final."""
        return len(self._pending)

    @property
    def detection_rate(self) -> float:
        """Fraction of finalised frames whose estimate came from a detection in that frame."""
        return self.frames_detected / self.frames_total if self.frames_total else 0.0

    def _finalise_next(self) -> ClubEstimate:
        frame = self._pending[0]
        if self._state is None:
            started = start_track(list(self._pending), self.config, self._scale)
            if started is not None:
                self._state, self._ref_len = started
                self._last_det = None
                self._gap = 0
        path: list[DPNode] = []
        if self._state is not None:
            window = list(self._pending)[: self.config.lookahead + 1]
            path = best_path(self._state, self._gap, window, self.config, self._scale, self._ref_len)
        self._pending.popleft()
        self.frames_total += 1
        if self._state is None:
            return _lost(frame)
        if path and path[0].cand >= 0:
            assert path[0].head is not None
            det = dataclasses.replace(path[0], hands=path[0].hands.copy(), head=path[0].head.copy())
            self._update_state(det)
            return self._emitted(self._emit_det(frame, det, path[1:]))
        self._gap += 1
        if self._gap > self.config.max_gap:
            self._state = None
            self._last_det = None
            self._gap = 0
            self._out_hist.clear()
            return _lost(frame)
        last = self._last_det
        if last is None or last.head is None:
            return _lost(frame)
        hands, head, angle, conf = bridge(
            frame,
            path[1:],
            self._state,
            (last.index, last.hands, last.head, last.angle),
            self._out_hist,
            self.config,
            self._scale,
        )
        return self._emitted(ClubEstimate(frame.index, frame.stamp_ns, hands, head, angle, conf, False))

    def _emitted(self, est: ClubEstimate) -> ClubEstimate:
        if np.all(np.isfinite(est.hands)):
            self._out_hist.append((est.index, est.hands.copy()))
        return est

    def _emit_det(self, frame: TrackFrame, det: DPNode, ahead: list[DPNode]) -> ClubEstimate:
        assert det.head is not None
        r = self.config.refine
        self.frames_detected += 1
        score = float(frame.cands.scores[det.cand]) if det.cand < len(frame.cands) else 0.0
        length = max(float(np.hypot(*(det.head - det.hands))), 1.0)
        conf = float(
            min(
                1.0,
                r.detection_base + r.detection_gain * score / (self.config.evidence.pair_score_gain * length),
            )
        )
        # the refined hands go to the output only: the motion model keeps following the hypotheses'
        # own ends, which are consistent from frame to frame
        hands = self._hands.refined_at(frame, det, self._state, self._scale)
        ahead_frames = list(zip(ahead, list(self._pending), strict=False))
        hands = self._hands.smoothed(frame.index, hands, det.head, ahead_frames, self._state, self._scale)
        hands = crown_hands(frame, hands, self.config, self._scale)
        return ClubEstimate(frame.index, frame.stamp_ns, hands, det.head.copy(), det.angle, conf, True)

    def _update_state(self, det: DPNode) -> None:
        assert det.head is not None
        g = self.config.gates
        st = self._state
        length = float(np.hypot(*(det.head - det.hands)))
        if st is None or self._last_det is None or det.fresh:
            omega, hv, length_s = 0.0, np.zeros(2), length
        else:
            dt = max(det.index - st.index, 1)
            omega = g.new_gain * (det.angle - st.angle) / dt + g.old_gain * st.omega
            hv = g.new_gain * (det.hands - st.hands) / dt + g.old_gain * st.hands_vel
            length_s = g.length_keep * st.length + g.length_gain * length
        self._state = TrackState(det.index, det.angle, omega, det.hands, hv, length_s, det.fresh)
        self._ref_len = max(g.ref_decay * self._ref_len, length_s)
        self._last_det = det
        self._gap = 0


def track_frames(
    frames: Sequence[NDArray[np.uint8]],
    masks: Sequence[NDArray[np.uint8] | None] | None = None,
    config: ClubConfig | None = None,
    stamps_ns: Sequence[int] | None = None,
    background: NDArray[np.uint8] | None = None,
) -> list[ClubEstimate]:
    """Run a :class:`ClubTracker` over a whole sequence of grey or BGR frames (offline convenience);
    ``masks`` per frame, ``stamps_ns`` per frame (default: the frame index), one ``background`` plate."""
    tr = ClubTracker(config)
    out: list[ClubEstimate] = []
    for i, f in enumerate(frames):
        m = masks[i] if masks is not None else None
        out += tr.push(i, stamps_ns[i] if stamps_ns else i, f, m, background)
    out += tr.flush()
    return out
