"""Club-shaft tracking in monocular video, after Lepetit, Shahrokhni & Fua (CVPR 2003).

Two stages, as in the paper:

1. **Per-frame shaft hypotheses** (:func:`detect_shaft_candidates`): line segments from OpenCV's LSD on
   the grey image restricted to the (dilated) foreground, paired when they are close, nearly parallel
   and of opposite gradient polarity (the two edges of a thin bright or dark bar), then merged when
   collinear. Each hypothesis is a midline segment with a score (its supported length).
2. **A robust 2-D motion model over several frames** (:class:`ClubTracker`): a fixed-lag smoother. To
   finalise frame ``t`` it looks ``lookahead`` frames ahead and picks, by dynamic programming over
   frames ``t .. t + lookahead``, the sequence of hypotheses (or misses) most consistent with a
   constant-angular-velocity shaft whose hands point moves smoothly; hypotheses off that path are
   false alarms. Frames with no hypothesis on the path (the shaft is a motion blur near impact) are
   bridged by cubic Hermite interpolation of the shaft angle and hands point between the
   neighbouring detections. The track starts by itself on the first three frames whose hypotheses
   form a smooth triple (the static club at address, usually); no manual initialisation. Triples are
   ranked by their support plus the length of the thin bar the first hypothesis lies on (followed
   both ways): at address face-on LSD breaks the shaft into pieces over the legs, and a short strong
   static line (the plate's horizon through the shirt) would otherwise start the track. A path may
   also re-acquire the club on any hypothesis that leaves the body (fixed cost, no motion estimate);
   its first step after that is gated wide (``fresh_gate_deg``), since at 30 fps the downswing and
   follow-through turn the shaft by tens of degrees per frame, and a re-acquisition that could not
   follow them would never beat a track that has slipped onto a slow body edge. Two things keep such
   a slow edge from holding the track in the face-on downswing, where the shaft is a blur: hands
   placed from the prediction far up the line of a short hypothesis that lies wholly inside the body
   (a collar or chest edge; the hands are then the DP's own, standing guess) cost
   ``inside_placed_cost``, so the shaft's re-acquisition wins once it reappears; and after two or more
   misses a hypothesis weaker than ``resume_min_score_px`` cannot resume the track (the wide gates
   and an angle still spinning with the backswing's velocity otherwise land on a faint edge).
3. **Hands along the shaft** (:func:`follow_shaft`): the hypotheses' ends are where LSD's edges
   stopped, which is rarely where the shaft enters the hands (over a textured body the edges break
   up; the shaft passes behind a hand, an arm or the head). Each final estimate's line is re-aimed
   within a few degrees and followed in the image with a thin-bar profile toward the hands, across
   occlusions where the bar reappears with the shaft's colour; the hands go where the bar ends. This
   moves the output only: the motion model keeps following the hypotheses' own, frame-to-frame
   consistent ends. Where the shaft crosses a pale sky its image contrast fades; the foreground mask
   still has it as a thin bar, which continues the walk. A hands point off the foreground is past
   the hands (the club ends in them) and goes back onto their edge. While the club moves slowly and
   low in the silhouette (the takeaway) the bar's hands end goes back over a short off-colour tail
   (a finger or the gap between the fists continues the shaft's line past the hands), and a
   hypothesis' near end that lies beyond a stretch not of the bar's colour (the track started up
   the lead forearm) is moved in to where the bar ends.
4. **A robust fit of the hands over time** (:mod:`golf_tracking.core.club.smooth`): the refined hands
   of the last ``smooth_past`` detections, this frame and the look-ahead path's detections are fitted
   by a RANSAC quadratic in time; a frame that is an outlier of it (the hands slipped along the shaft
   onto the trail hand, a limb or a break in the edges) has its hands moved along its own shaft line
   to the fit. Inside the look-ahead: no extra latency.
5. **The top of the backswing** (face-on the shaft is behind and above the head, foreshortened, and
   LSD finds short pieces of it or none): hands placed from a prediction that overshoots off the body
   stop on the silhouette's edge on the hypothesis' line (high in the silhouette only), and output
   hands near the top of the silhouette go to its crown there (:meth:`ClubTracker._crown`): the fists
   are the highest part of the golfer at the top. Where no detection follows in the look-ahead, the
   bridge extrapolates the emitted hands (a quadratic over the last frames, while it stays on the
   silhouette), not the DP's own hands, which there are a shaft piece's end above the head.
6. **The finish** (the hands rest by the head, the club hangs from them behind the shoulders; face-on
   the visible shaft starts well below the hands): the DP's hands slide down the shaft with the
   hypotheses' near ends and its head, the tracked length further, past the club's, so the estimate
   is mostly off the bar; for a hanging club (``hang_min_deg``) the bar is then followed from the
   hypothesis' own far end (:meth:`ClubTracker._hanging`). Output hands of a hanging club high in the
   silhouette go up the line to where it leaves the foreground, when that is the silhouette's top
   (:meth:`ClubTracker._hang_end`): the shaft against the head, an arm or a pale sky is a faint bar
   the refinement loses, but the fists are the top of the golfer there.

Conventions: pixels ``(u, v)``, u right, v down; the shaft *direction angle* is
``atan2(v_head - v_hands, u_head - u_hands)`` in radians, unwrapped over time (so a full swing spans
several radians continuously); segments are ``(4,) float64 [u1, v1, u2, v2]`` px.

Latency contract: a frame's estimate is final (and returned by :meth:`ClubTracker.push`) once
``lookahead`` newer frames have been pushed, or on :meth:`ClubTracker.flush`. Every pushed frame is
returned exactly once, in order.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.smooth import correct_along_shaft, evaluate_quadratic, robust_quadratic


@dataclass(frozen=True)
class ClubConfig:
    """Parameters of the shaft detector and tracker. Pixel sizes are for a 480-px-high image and scale
    linearly with the image height."""

    roi_margin_px: float = 6.0  # dilation of the foreground mask for in-front-of-body evidence
    thin_kernel_px: float = 7.0  # top-hat width: bars thinner than this are shaft evidence
    blur_kernel_px: float = 13.0  # top-hat width against the plate (a blurred shaft is wider)
    evidence_gain: float = 3.0
    evidence_floor: int = 18  # evidence (after gain) below this is noise
    lsd_scale: float = 0.6  # LSD's internal image scale (speed vs. accuracy)
    min_height_px: int = 400  # smaller images are upsampled by an integer factor for detection
    min_segment_px: float = 10.0  # shortest LSD segment considered
    max_pair_angle_deg: float = 5.0  # two edges of one shaft are parallel within this
    max_pair_width_px: float = 9.0  # widest shaft (incl. mild blur) whose edges are paired
    min_pair_overlap: float = 0.4  # overlap along the shaft / shorter edge length
    single_min_px: float = 30.0  # an unpaired segment this long is a (weaker) hypothesis; 0 = off
    merge_angle_deg: float = 3.0
    merge_gap_px: float = 30.0  # largest gap along the line between merged pieces
    merge_offset_px: float = 3.0
    max_candidates: int = 12  # per frame, best-scored kept
    lookahead: int = 3  # frames; latency of the final estimate
    angle_sigma_deg: float = 4.0  # residual scale of the constant-velocity angle prediction
    angle_gate_deg: float = 25.0  # + 0.5 |predicted angular step|
    position_sigma_px: float = 8.0  # residual scale of the hands prediction (+ 0.5 |hands step|)
    position_gate_px: float = 40.0
    miss_cost: float = 9.0  # DP cost of declaring a frame a miss (vs. squared normalised residuals)
    max_gap: int = 20  # frames bridged before the track is declared lost
    grip_extension: float = 0.04  # hands = visible near end + this * shaft length (kept on the foreground)
    init_angle_deg: float = 4.0  # smooth-triple tolerance (second difference) for initialisation
    init_offset_px: float = 6.0
    init_bar_weight: float = 2.0  # init ranks smooth triples by score + this x bar length (px); 0 = off
    score_weight: float = 6.0  # DP reward of a fully supported shaft (vs. squared residuals)
    dp_beam: int = 4  # hypotheses per frame kept as predecessors in the DP
    birth_cost: float = 14.0  # DP cost of re-acquiring the club without the motion prediction
    fresh_gate_deg: float = 60.0  # angle gate of the first step after a re-acquisition (sigma: 1/4 of it)
    fresh_gate_px: float = 60.0  # hands gate of that step
    free_weight: float = 0.0  # DP cost of a hypothesis whose head end does not stick out of the body
    inside_placed_cost: float = 2.0  # DP cost: hands placed far up a hypothesis wholly in the body; 0 = off
    inside_placed_lead: float = 0.5  # ... "far": over this x the shaft length from the hypothesis' near end
    resume_min_score_px: float = 12.0  # after 2+ misses, weaker hypotheses do not resume the track; 0 = off
    end_weight: float = 1.0  # DP weight of "the hands end is the one touching the body"
    silhouette_top: float = 0.15  # hands on the silhouette's edge only this high in it (_transition); 0 = off
    crown_fraction: float = 0.10  # output hands this high in the silhouette go to its crown; 0 = off
    crown_radius_px: float = 25.0  # ... the highest body point within this of the estimated hands
    crown_drop_px: float = 4.0  # ... this far below it (the grip is inside the fists, below their top)
    end_margin_px: float = 15.0  # body-distance difference that decides which end is the hands
    attach_px: float = 24.0  # the hands point lies within this of the body (not a line elsewhere)
    body_open_px: float = 9.0  # opening that removes the shaft (not the arms) from the mask
    extend_px: float = 120.0  # hypotheses are followed along their line this far beyond their ends; 0 = off
    extend_gap_px: float = 3.0  # gaps in the thin-bar profile bridged while following it
    extend_jump_px: float = 30.0  # longest occlusion (a hand, an arm) bridged toward the hands
    extend_min_run_px: float = 8.0  # ... when the bar beyond it runs at least this long
    extend_colour_tol: float = 40.0  # ... and has the colour of the shaft within this (grey levels)
    extend_colour_trim_px: float = 16.0  # the hands end goes back over an off-colour tail this long; 0 = off
    colour_trim_top: float = 0.3  # ... not for hands this high in the silhouette (the top, the finish)
    colour_trim_max_deg: float = 15.0  # ... nor while the shaft turns faster than this per frame (blur)
    colour_trim_min_deg: float = 1.0  # ... only once the club moves: it turns this much per frame
    colour_trim_min_px: float = 2.0  # ... or its hands move this far per frame
    extend_fraction: float = 0.35  # the bar goes on while its contrast is above this x its detected median
    extend_min_contrast: float = 8.0  # grey levels: weaker hypotheses are not followed
    ridge_half_px: float = 4.0  # centre-to-side distance of the thin-bar profile
    extend_angle_deg: float = 4.5  # a hypothesis is re-aimed within +- this before it is followed
    trim_px: float = 8.0  # the hands refinement moves the hands at most this far toward the head
    smooth_past: int = 4  # past frames in the robust hands fit along the shaft (with the look-ahead); 0 = off
    smooth_tol_px: float = 8.0  # inlier distance of the robust hands fit
    smooth_min_inliers: int = 4  # frames that must agree before a hands point is moved to the fit
    hang_min_deg: float = 30.0  # the finish: the club hangs from the hands (shaft this far below level)
    hang_top_px: float = 10.0  # ... and the hands end is the silhouette's top within this; 0 = off
    hang_start: float = 0.3  # ... the output hands go up the line from this high in the silhouette
    hang_walk_px: float = 80.0  # ... to where it leaves the foreground within this; 0 = off
    hang_gap_px: float = 40.0  # ... across foreground gaps this long (the shaft over a pale sky)

    def __post_init__(self) -> None:
        positive = (
            "roi_margin_px",
            "min_segment_px",
            "max_pair_angle_deg",
            "max_pair_width_px",
            "merge_angle_deg",
            "merge_offset_px",
            "angle_sigma_deg",
            "angle_gate_deg",
            "position_sigma_px",
            "position_gate_px",
            "miss_cost",
            "init_angle_deg",
            "init_offset_px",
            "fresh_gate_deg",
            "fresh_gate_px",
            "colour_trim_max_deg",
            "colour_trim_min_deg",
            "colour_trim_min_px",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"ClubConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.min_pair_overlap <= 1.0:
            raise ValueError(f"min_pair_overlap must be in [0, 1], got {self.min_pair_overlap}")
        if self.single_min_px < 0 or self.grip_extension < 0 or self.init_bar_weight < 0:
            raise ValueError("single_min_px, grip_extension and init_bar_weight must be >= 0")
        if not 0.1 <= self.lsd_scale <= 1.0 or self.thin_kernel_px < 3 or self.evidence_gain <= 0:
            raise ValueError("lsd_scale in [0.1, 1], thin_kernel_px >= 3 and evidence_gain > 0 required")
        if not 0 <= self.evidence_floor < 255:
            raise ValueError(f"evidence_floor must be in [0, 255), got {self.evidence_floor}")
        if not 0.0 < self.extend_fraction <= 1.0:
            raise ValueError(f"extend_fraction must be in (0, 1], got {self.extend_fraction}")
        for name in ("extend_px", "extend_gap_px", "extend_jump_px", "extend_min_run_px", "trim_px",
                     "extend_angle_deg", "extend_min_contrast", "extend_colour_tol", "ridge_half_px",
                     "extend_colour_trim_px"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"ClubConfig.{name} must be >= 0, got {getattr(self, name)}")
        if not (0.0 <= self.silhouette_top <= 1.0 and 0.0 <= self.crown_fraction <= 1.0):
            raise ValueError("silhouette_top and crown_fraction must be in [0, 1]")
        if not 0.0 <= self.colour_trim_top <= 1.0:
            raise ValueError(f"colour_trim_top must be in [0, 1], got {self.colour_trim_top}")
        if self.crown_radius_px <= 0 or self.crown_drop_px < 0:
            raise ValueError("crown_radius_px > 0 and crown_drop_px >= 0 are required")
        if self.inside_placed_cost < 0 or self.inside_placed_lead < 0 or self.resume_min_score_px < 0:
            raise ValueError("inside_placed_cost, inside_placed_lead and resume_min_score_px must be >= 0")
        if not 0.0 < self.hang_min_deg <= 90.0 or not 0.0 <= self.hang_start <= 1.0:
            raise ValueError("hang_min_deg in (0, 90] and hang_start in [0, 1] are required")
        if self.hang_top_px < 0 or self.hang_walk_px < 0 or self.hang_gap_px < 0:
            raise ValueError("hang_top_px, hang_walk_px and hang_gap_px must be >= 0")
        if self.smooth_past < 0 or self.smooth_tol_px <= 0 or self.smooth_min_inliers < 3:
            raise ValueError("smooth_past >= 0, smooth_tol_px > 0 and smooth_min_inliers >= 3 are required")
        if self.max_candidates < 1 or self.lookahead < 0 or self.max_gap < 1:
            raise ValueError("max_candidates >= 1, lookahead >= 0 and max_gap >= 1 are required")


@dataclass(frozen=True, eq=False)
class Candidates:
    """Shaft hypotheses of one frame: ``segments`` (K, 4) float64 px ``[u1, v1, u2, v2]``, ``scores``
    (K,) float64 (supported length, px)."""

    segments: FloatArray
    scores: FloatArray

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    @staticmethod
    def empty() -> Candidates:
        return Candidates(np.zeros((0, 4)), np.zeros(0))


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
        return bool(np.isfinite(self.angle))


def _scale(height: int) -> float:
    return height / 480.0


def _lsd(scale: float = 0.6) -> cv2.LineSegmentDetector:
    return cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD, scale)


def _kernel(cfg: ClubConfig, s: float) -> NDArray[np.uint8]:
    k = max(3, int(round(cfg.thin_kernel_px * s)) | 1)
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)), dtype=np.uint8)


def shaft_evidence(
    frame: NDArray[np.uint8],
    mask: NDArray[np.uint8] | None,
    background: NDArray[np.uint8] | None = None,
    config: ClubConfig | None = None,
) -> NDArray[np.uint8]:
    """Thin-structure evidence image, (H, W) uint8: bright where a thin bar (the shaft) is.

    ``frame`` (H, W, 3) BGR or (H, W) grey uint8. Two sources, maximum of both:

    * against the background plate (when given), the morphological top-hat of the per-pixel maximum
      channel difference: a thin bar that differs from the plate, whatever the background's texture
      (the shaft against sky, grass, trees), with the golfer's body (a blob) removed;
    * inside the dilated foreground ``mask`` (or everywhere when there is neither mask nor plate), the
      top-hat plus black-hat of the grey image: a thin bright or dark bar in front of the body.
    """
    cfg = config or ClubConfig()
    if frame.dtype != np.uint8 or frame.ndim not in (2, 3):
        raise ValueError(f"frame must be (H, W) or (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
    h, w = frame.shape[:2]
    s = _scale(h)
    kern = _kernel(cfg, s)
    gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    thin = cv2.add(
        cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, kern), cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, kern)
    )
    if mask is not None:
        if mask.shape != (h, w):
            raise ValueError(f"mask shape {mask.shape} does not match the image {(h, w)}")
        r = max(1, int(round(cfg.roi_margin_px * s)))
        roi = cv2.dilate(
            (mask > 0).astype(np.uint8) * 255,
            cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)),
        )
        thin = cv2.bitwise_and(thin, roi)
    elif background is not None:
        thin = np.zeros_like(thin)
    ev = thin
    if background is not None:
        if background.shape[:2] != (h, w):
            raise ValueError(f"background shape {background.shape[:2]} does not match the image {(h, w)}")
        b = (
            background
            if background.ndim == frame.ndim
            else (
                cv2.cvtColor(background, cv2.COLOR_BGR2GRAY)
                if background.ndim == 3
                else cv2.cvtColor(background, cv2.COLOR_GRAY2BGR)
            )
        )
        # compensate global illumination drift first: an uncompensated gain change leaves every
        # brightness step of the plate (the horizon!) as a long thin ridge in the top-hat
        fs = frame[::8, ::8].reshape(-1, frame.shape[2] if frame.ndim == 3 else 1).astype(np.float32)
        bs = b[::8, ::8].reshape(fs.shape).astype(np.float32)
        gain = np.median(fs / np.maximum(bs, 16.0), axis=0)
        if np.any(np.abs(gain - 1.0) > 2e-3):
            lut = np.clip(np.arange(256, dtype=np.float32)[:, None] * gain[None, :] + 0.5, 0, 255).astype(
                np.uint8
            )
            b = cv2.LUT(b, lut.reshape(1, 256, -1)) if b.ndim == 3 else cv2.LUT(b, lut[:, 0])
        diff = cv2.absdiff(frame, b)
        if diff.ndim == 3:
            diff = cv2.max(cv2.max(diff[:, :, 0], diff[:, :, 1]), diff[:, :, 2])
        # wider top-hat against the plate: a motion-blurred shaft is a fan several px wide
        kd = max(3, int(round(cfg.blur_kernel_px * s)) | 1)
        ev = cv2.max(
            ev, cv2.morphologyEx(diff, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_RECT, (kd, kd)))
        )
    ev = cv2.convertScaleAbs(ev, alpha=cfg.evidence_gain)
    _, ev = cv2.threshold(ev, cfg.evidence_floor, 0, cv2.THRESH_TOZERO)
    return np.asarray(ev, dtype=np.uint8)


def detect_shaft_candidates(
    frame: NDArray[np.uint8],
    mask: NDArray[np.uint8] | None,
    config: ClubConfig | None = None,
    lsd: cv2.LineSegmentDetector | None = None,
    background: NDArray[np.uint8] | None = None,
) -> Candidates:
    """Shaft hypotheses in one frame: LSD segments of :func:`shaft_evidence` paired into bars.

    ``frame`` (H, W, 3) BGR or (H, W) grey uint8; ``mask`` (H, W) uint8 foreground (nonzero =
    foreground) or None; ``background`` the plate (same size) or None. Returns :class:`Candidates`
    sorted by decreasing score.
    """
    cfg = config or ClubConfig()
    up = 1
    if frame.shape[0] < cfg.min_height_px:
        # small images are upsampled first: a 1-px shaft gives LSD no pair of edges to find
        up = int(math.ceil(cfg.min_height_px / frame.shape[0]))
        size = (frame.shape[1] * up, frame.shape[0] * up)
        frame = np.asarray(cv2.resize(frame, size, interpolation=cv2.INTER_LINEAR), dtype=np.uint8)
        if mask is not None:
            mask = np.asarray(cv2.resize(mask, size, interpolation=cv2.INTER_NEAREST), dtype=np.uint8)
        if background is not None:
            background = np.asarray(
                cv2.resize(background, size, interpolation=cv2.INTER_LINEAR), dtype=np.uint8
            )
    ev = shaft_evidence(frame, mask, background, cfg)
    h = ev.shape[0]
    s = _scale(h)
    det = lsd if lsd is not None else _lsd(cfg.lsd_scale)
    lines = det.detect(ev)[0]
    if lines is None or len(lines) == 0:
        return Candidates.empty()
    seg = lines.reshape(-1, 4).astype(np.float64)
    d = seg[:, 2:] - seg[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length >= cfg.min_segment_px * s
    seg, d, length = seg[keep], d[keep], length[keep]
    if len(seg) == 0:
        return Candidates.empty()
    cands = _pair_segments(seg, d, length, cfg, s)
    if up > 1:  # back to the input's pixels (centre-of-pixel origin)
        cands = Candidates((cands.segments + 0.5) / up - 0.5, cands.scores / up)
    return cands


def _pair_segments(
    seg: FloatArray, d: FloatArray, length: FloatArray, cfg: ClubConfig, s: float
) -> Candidates:
    n = len(seg)
    dirs = d / length[:, None]
    mids = (seg[:, :2] + seg[:, 2:]) * 0.5
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    cos_ij = dirs @ dirs.T  # LSD orients segments by gradient: the two edges of a bar are antiparallel
    parallel = cos_ij < -math.cos(math.radians(cfg.max_pair_angle_deg))
    rel = mids[None, :, :] - mids[:, None, :]  # rel[i, j] = mid_j - mid_i
    perp = np.abs(np.einsum("ijk,ik->ij", rel, normals))
    close = (perp <= cfg.max_pair_width_px * s) & (perp >= 0.3)
    # overlap of j's projection onto i's axis with i's extent
    t_j1 = np.einsum("ijk,ik->ij", seg[None, :, :2] - seg[:, None, :2], dirs)
    t_j2 = np.einsum("ijk,ik->ij", seg[None, :, 2:] - seg[:, None, :2], dirs)
    lo = np.maximum(np.minimum(t_j1, t_j2), 0.0)
    hi = np.minimum(np.maximum(t_j1, t_j2), length[:, None])
    overlap = hi - lo
    shorter = np.minimum(length[:, None], length[None, :])
    ok = parallel & close & (overlap >= cfg.min_pair_overlap * shorter)
    ok = np.triu(ok, 1)
    ii, jj = np.nonzero(ok)
    out_seg: list[FloatArray] = []
    out_score: list[float] = []
    paired = np.zeros(n, dtype=bool)
    for i, j in zip(ii.tolist(), jj.tolist(), strict=True):
        # midline: direction of i, through the mean of the two midpoints; extent = union of both edges
        u = dirs[i]
        c = (mids[i] + mids[j]) * 0.5
        ts = np.array(
            [(seg[i, :2] - c) @ u, (seg[i, 2:] - c) @ u, (seg[j, :2] - c) @ u, (seg[j, 2:] - c) @ u]
        )
        out_seg.append(np.concatenate([c + ts.min() * u, c + ts.max() * u]))
        out_score.append(float(overlap[i, j]) * 2.0)
        paired[i] = paired[j] = True
    if cfg.single_min_px > 0:
        for i in np.nonzero(~paired & (length >= cfg.single_min_px * s))[0].tolist():
            out_seg.append(seg[i].copy())
            out_score.append(float(length[i]) * 0.5)
    if not out_seg:
        return Candidates.empty()
    segs = np.asarray(out_seg)
    scores = np.asarray(out_score)
    segs, scores = _merge_collinear(segs, scores, cfg, s)
    order = np.argsort(-scores)[: cfg.max_candidates]
    return Candidates(segs[order], scores[order])


def _ridge_profile(
    img: NDArray[np.float32], origins: FloatArray, dirs: FloatArray, ts: FloatArray, half: float
) -> tuple[FloatArray, NDArray[np.float32]]:
    """Thin-bar strength (L, T) float64 and the colour on the line (L, T, C) float32 along L lines
    ``origins[l] + t dirs[l]`` ((L, 2) px, unit (L, 2)) at ``ts`` (T,) px. Strength: for each sample
    the best, over the colour channels and over centre offsets of -1/0/+1 px across the line, of the
    smaller contrast of the centre against the two sides ``half`` px away, with one sign (brighter or
    darker than both). An edge (one side like the centre) or a uniform region (the hands, a sleeve)
    scores ~0."""
    n_l, n_t = len(origins), len(ts)
    offs = np.array([-half - 1.0, -half, -half + 1.0, -1.0, 0.0, 1.0, half - 1.0, half, half + 1.0])
    # sample maps laid out offset-major, (9 L, T): each offset's samples are contiguous below
    bx = origins[:, 0, None] + ts[None, :] * dirs[:, 0, None]  # (L, T)
    by = origins[:, 1, None] + ts[None, :] * dirs[:, 1, None]
    mx = (bx[None] + offs[:, None, None] * -dirs[None, :, 1, None]).astype(np.float32)  # (9, L, T)
    my = (by[None] + offs[:, None, None] * dirs[None, :, 0, None]).astype(np.float32)
    smp = cv2.remap(
        img, mx.reshape(-1, n_t), my.reshape(-1, n_t), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    g = smp.reshape(3, 3, n_l * n_t, -1)  # (side -, centre, side +) x (-1, 0, +1 px) x samples x C
    hi, lo = g.max(axis=1), g.min(axis=1)
    bar = np.maximum(np.minimum(hi[1] - hi[0], hi[1] - hi[2]), np.minimum(lo[0] - lo[1], lo[2] - lo[1]))
    best = bar.max(axis=1)
    colour = np.asarray(g[1, 1], dtype=np.float32).reshape(n_l, n_t, -1)
    return np.asarray(best, dtype=np.float64).reshape(n_l, n_t), colour


def follow_shaft(
    frame: NDArray[np.uint8],
    a: FloatArray,
    b: FloatArray,
    config: ClubConfig | None = None,
    mask: NDArray[np.uint8] | None = None,
    colour_trim: bool = True,
) -> tuple[FloatArray, FloatArray] | None:
    """The visible extent of the thin bar that a shaft estimate ``a -> b`` ((2,) float64 px each) lies on.

    LSD often finds only part of the shaft (over a textured body its edges break up), and the hands
    end of a hypothesis is where its edges happened to stop, not where the shaft disappears into the
    hands. Along the estimate's line, re-aimed within ``extend_angle_deg`` about its midpoint (a short
    piece's angle is not precise enough to follow far), the thin-bar profile (:func:`_ridge_profile`)
    is followed outward while it stays above ``extend_fraction`` of its strength on the estimate
    (gaps of ``extend_gap_px`` bridged). Returns the ends ``(a', b')`` of the longest such run that
    covers at least half of the estimate (in the order of ``a``, ``b``), or None when the estimate is
    not on a bar (a limb edge, a blur) or ``extend_px`` is 0. ``frame`` (H, W, 3) or (H, W) uint8;
    ``mask`` (H, W) uint8 foreground or None: where it is a thin foreground bar on the line (foreground
    at the centre, background on both sides) the shaft goes on too, however faint its contrast in the
    image (a grey shaft against a pale sky)."""
    cfg = config or ClubConfig()
    if cfg.extend_px <= 0:
        return None
    h, w = frame.shape[:2]
    s = _scale(h)
    half = max(2.0, cfg.ridge_half_px * s)
    reach = cfg.extend_px * s
    gap = max(1, int(round(cfg.extend_gap_px * s)))
    jump = cfg.extend_jump_px * s
    min_run = cfg.extend_min_run_px * s
    length = float(np.hypot(*(b - a)))
    if length < 1.0:
        return None
    mid = (a + b) * 0.5
    base = math.atan2(b[1] - a[1], b[0] - a[0])
    ts = np.arange(-0.5 * length - reach, 0.5 * length + 1.0, 1.0)  # followed toward ``a`` only
    on_seg = np.abs(ts) <= 0.5 * length
    n_seg = int(np.count_nonzero(on_seg))
    cs = np.concatenate([[0], np.cumsum(on_seg)])
    # candidate lines: re-aimed about the midpoint and shifted across (an LSD midline can be off by
    # a px or two and a few degrees), all profiles in one batch
    deltas = np.radians(np.arange(-cfg.extend_angle_deg, cfg.extend_angle_deg + 1e-6, 0.75))
    shifts = np.arange(-1.5, 1.51, 1.5) * max(1.0, s)
    dd, ss = np.meshgrid(deltas, shifts, indexing="ij")
    dd, ss = dd.ravel(), ss.ravel()
    dirs = np.stack([np.cos(base + dd), np.sin(base + dd)], axis=1)
    mids = mid[None, :] + ss[:, None] * np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    pts = mids[:, None, :] + ts[None, :, None] * dirs[:, None, :]
    # only the image around the lines is converted (the whole frame costs more than the profiles)
    pad = half + 3.0
    x0 = int(max(0, math.floor(float(pts[..., 0].min()) - pad)))
    y0 = int(max(0, math.floor(float(pts[..., 1].min()) - pad)))
    x1 = int(min(w, math.ceil(float(pts[..., 0].max()) + pad) + 1))
    y1 = int(min(h, math.ceil(float(pts[..., 1].max()) + pad) + 1))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    crop = frame[y0:y1, x0:x1]
    img = crop.astype(np.float32) if crop.ndim == 2 else crop.reshape(y1 - y0, x1 - x0, -1).astype(np.float32)
    r, colour = _ridge_profile(img, mids - np.array([x0, y0]), dirs, ts, half)  # (lines, T), (lines, T, C)
    inside = (pts[..., 0] >= 0) & (pts[..., 0] <= w - 1) & (pts[..., 1] >= 0) & (pts[..., 1] <= h - 1)
    r[~inside] = 0.0
    ref = float(np.max(np.median(r[:, on_seg], axis=1)))
    if ref < cfg.extend_min_contrast:
        return None
    on = r >= max(cfg.extend_fraction * ref, 0.5 * cfg.extend_min_contrast)
    if mask is not None and mask.shape == (h, w):
        nrm = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)[:, None, :]

        def fg(off: float) -> NDArray[np.bool_]:
            q = np.rint(pts + off * nrm).astype(np.int64)
            qx, qy = np.clip(q[..., 0], 0, w - 1), np.clip(q[..., 1], 0, h - 1)
            return np.asarray(mask[qy, qx] > 0)

        on |= fg(0.0) & ~fg(-half - 1.0) & ~fg(half + 1.0) & inside
    # runs of bar on every line at once (gaps of ``gap`` bridged); per line the run that covers most
    # of the estimate (the first of equals)
    li, ix = np.nonzero(on)
    if len(li) == 0:
        return None
    brk = np.nonzero((np.diff(ix) > gap + 1) | (np.diff(li) != 0))[0]
    r_line = li[np.concatenate([[0], brk + 1])]
    r_start = ix[np.concatenate([[0], brk + 1])]
    r_end = ix[np.concatenate([brk, [len(ix) - 1]])]
    cover = cs[r_end + 1] - cs[r_start]
    order = np.lexsort((-cover, r_line))  # stable: by line, then most cover first
    top = np.concatenate([[True], r_line[order][1:] != r_line[order][:-1]])
    line_first = np.searchsorted(r_line, r_line)  # index of each run's line's first run
    cand = order[top]
    cand = cand[cover[cand] >= 0.5 * n_seg]
    if len(cand) == 0:
        return None
    # the key of a line is (bar length, -|delta| - 0.01 |shift|, -line): the longest bar wins, then the
    # least re-aimed line, then the first line; a line's bar is at most its chosen run extended over
    # all its earlier runs, so the lines are tried in the order of that bound, until none can win
    tie = -np.abs(dd) - 0.01 * np.abs(ss)
    bound = r_end[cand] - r_start[line_first[cand]]
    best: tuple[int, float, int, int, int] | None = None  # (length, tie, -line, first run, chosen run)
    for j in cand[np.lexsort((r_line[cand], -tie[r_line[cand]], -bound))].tolist():
        lj = int(r_line[j])
        if best is not None and (int(r_end[j] - r_start[line_first[j]]), float(tie[lj]), -lj) < best[:3]:
            break
        # toward the hands the shaft can pass behind a hand, an arm or the head and reappear: a run
        # of bar long enough not to be a limb crossing the line continues it across a longer gap
        # (and of the shaft's colour: the dark gap between two forearms is a bar too)
        first = j
        own: NDArray[np.float32] | None = None
        while (
            first > line_first[j]
            and r_start[first] - r_end[first - 1] <= jump
            and r_end[first - 1] - r_start[first - 1] >= min_run
        ):
            if own is None:
                own = np.median(colour[lj, r_start[j] : r_end[j] + 1], axis=0)
            prev = np.median(colour[lj, r_start[first - 1] : r_end[first - 1] + 1], axis=0)
            if float(np.max(np.abs(prev - own))) > cfg.extend_colour_tol:
                break
            first -= 1
        key = (int(r_end[j] - r_start[first]), float(tie[lj]), -lj, first, j)
        if best is None or key[:3] > best[:3]:
            best = key
    assert best is not None
    lb = -best[2]
    start, end = int(r_start[best[3]]), int(r_end[best[4]])
    if colour_trim and cfg.extend_colour_trim_px > 0:
        # the bar can run on past the shaft into the hands (a finger or the gap between the fists is a
        # thin skin-coloured bar on the shaft's line at the takeaway): the hands end goes back over an
        # off-colour tail to where the shaft's own colour resumes (two samples in a row)
        own_idx = np.flatnonzero(on_seg[start : end + 1]) + start
        cap = int(cfg.extend_colour_trim_px * s)
        if len(own_idx) and end - start > 2 * cap:
            # (the estimate's own near end can be on the hands too: the tail is searched into it)
            own_c = np.median(colour[lb, own_idx], axis=0)
            ok = np.max(np.abs(colour[lb, start : start + cap + 2] - own_c), axis=1) <= cfg.extend_colour_tol
            both = np.flatnonzero(ok[:-1] & ok[1:])
            if len(both):
                start += int(both[0])
    m, u = mids[lb], dirs[lb]
    return m + float(ts[start]) * u, m + float(ts[end]) * u


def _merge_collinear(
    segs: FloatArray, scores: FloatArray, cfg: ClubConfig, s: float
) -> tuple[FloatArray, FloatArray]:
    """Greedy merge (best score first) of hypotheses on one line: pieces of a partly occluded shaft."""
    order = np.argsort(-scores)
    segs, scores = segs[order], scores[order]
    used = np.zeros(len(segs), dtype=bool)
    out_s: list[FloatArray] = []
    out_c: list[float] = []
    cos_tol = math.cos(math.radians(cfg.merge_angle_deg))
    for i in range(len(segs)):
        if used[i]:
            continue
        a, b = segs[i, :2], segs[i, 2:]
        u = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
        nrm = np.array([-u[1], u[0]])
        ts = [0.0, float((b - a) @ u)]
        score = scores[i]
        for j in range(i + 1, len(segs)):
            if used[j]:
                continue
            p, q = segs[j, :2], segs[j, 2:]
            v = (q - p) / max(float(np.hypot(*(q - p))), 1e-9)
            if abs(float(u @ v)) < cos_tol:
                continue
            tol = cfg.merge_offset_px * s
            if abs(float((p - a) @ nrm)) > tol or abs(float((q - a) @ nrm)) > tol:
                continue
            tp, tq = float((p - a) @ u), float((q - a) @ u)
            gap = max(min(tp, tq) - max(ts), min(ts) - max(tp, tq), 0.0)
            if gap > cfg.merge_gap_px * s:  # collinear but far apart: another structure
                continue
            used[j] = True
            ts += [tp, tq]
            score += scores[j]
        out_s.append(np.concatenate([a + min(ts) * u, a + max(ts) * u]))
        out_c.append(float(score))
    return np.asarray(out_s), np.asarray(out_c)


def _wrap(a: FloatArray | float) -> FloatArray:
    """Wrap to [-pi, pi)."""
    return np.asarray((np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi)


def _oriented(seg: FloatArray, ref_angle: float) -> tuple[FloatArray, FloatArray, float]:
    """(near end, far end, direction angle) of a segment, oriented so its direction is closest to
    ``ref_angle`` (unwrapped to be within pi of it)."""
    a, b = seg[:2], seg[2:]
    ang = math.atan2(b[1] - a[1], b[0] - a[0])
    diff = float(_wrap(ang - ref_angle))
    if abs(diff) > math.pi / 2:
        a, b = b, a
        diff = float(_wrap(diff + math.pi))
    return a, b, ref_angle + diff


@dataclass
class _Frame:
    index: int
    stamp_ns: int
    cands: Candidates
    mask: NDArray[np.uint8] | None = None
    body_dist: NDArray[np.float32] | None = None  # distance to the body, px (see body_distance)
    image: NDArray[np.uint8] | None = None  # kept for the final hands refinement (follow_shaft)
    rows: tuple[int, int] | None = None  # first and last foreground row of ``mask`` (lazy)

    def in_upper_body(self, pt: FloatArray, fraction: float) -> bool:
        """Whether ``pt`` lies in the top ``fraction`` of the foreground's vertical extent."""
        if self.mask is None:
            return False
        top, bottom = self._rows()
        return bool(pt[1] <= top + fraction * (bottom - top))

    def near_top(self, pt: FloatArray, tol: float) -> bool:
        """Whether ``pt`` lies within ``tol`` px below the foreground's first row (or above it)."""
        if self.mask is None:
            return False
        top, bottom = self._rows()
        return bottom >= top and bool(pt[1] <= top + tol)

    def _rows(self) -> tuple[int, int]:
        assert self.mask is not None
        if self.rows is None:
            r = np.flatnonzero(self.mask.any(axis=1))
            self.rows = (int(r[0]), int(r[-1])) if len(r) else (0, -1)
        return self.rows


@dataclass
class _State:
    """Last final estimate that came from a detection (the anchor of the prediction)."""

    index: int
    angle: float
    omega: float  # rad / frame
    hands: FloatArray
    hands_vel: FloatArray  # px / frame
    length: float  # visible shaft length, px (smoothed)
    fresh: bool = False  # re-acquired without a motion estimate (omega, hands_vel unknown)


@dataclass
class _Det:
    index: int
    hands: FloatArray  # visible near end (no grip extension)
    head: FloatArray
    angle: float
    cand: int
    measured: bool = True
    fresh: bool = False  # from a re-acquisition (the state's velocities restart at zero)


@dataclass
class _DPNode:
    cost: float
    angle: float
    omega: float
    hands: FloatArray
    hands_vel: FloatArray
    cand: int  # -1 = miss
    back: int
    gap: int  # frames since the last detection on this path
    index: int  # frame index of this node
    length: float  # visible shaft length, px
    head: FloatArray | None = None
    measured: bool = True  # hands measured (False: placed on the line from the prediction)
    fresh: bool = False  # a re-acquisition (or misses after one): no motion estimate on this path yet


class ClubTracker:
    """Streaming club tracker (see the module docstring). ``push`` one frame at a time."""

    def __init__(self, config: ClubConfig | None = None):
        self.config = config or ClubConfig()
        self._lsd = _lsd(self.config.lsd_scale)
        self._pending: deque[_Frame] = deque()
        self._state: _State | None = None
        self._last_det: _Det | None = None
        self._gap = 0
        self._scale = 1.0
        self._ref_len = 0.0  # longest recent visible shaft, px (foreshortening reference)
        self.frames_detected = 0
        self.frames_total = 0
        # refined hands of recent detected frames (before the robust fit moved them), for that fit
        self._hands_hist: deque[tuple[int, FloatArray]] = deque(maxlen=max(self.config.smooth_past, 1))
        # (frame index, hypothesis) -> [DP hands (2), refined hands (2)] px, reused across look-aheads
        self._refined: dict[tuple[int, int], FloatArray] = {}
        # the last emitted hands (detected or bridged), for a bridge with no detection ahead
        self._out_hist: deque[tuple[int, FloatArray]] = deque(maxlen=5)

    # ---- public API ---------------------------------------------------------------------------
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
            self._scale = _scale(frame.shape[0])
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
        self._pending.append(_Frame(index, stamp_ns, cands, mask, body_dist, image))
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

    # ---- internals ----------------------------------------------------------------------------
    def _finalise_next(self) -> ClubEstimate:
        frame = self._pending[0]
        if self._state is None:
            self._try_init()
        path: list[_DPNode] = []
        if self._state is not None:
            path = self._dp_path()
        self._pending.popleft()
        self.frames_total += 1
        if self._state is None:
            return self._lost(frame)
        if path and path[0].cand >= 0:
            det = self._measure(frame, path[0])
            self._update_state(det)
            return self._emitted(self._emit_det(frame, det, path[1:]))
        self._gap += 1
        if self._gap > self.config.max_gap:
            self._state = None
            self._last_det = None
            self._gap = 0
            self._out_hist.clear()
            return self._lost(frame)
        return self._emitted(self._bridge(frame, path))

    def _emitted(self, est: ClubEstimate) -> ClubEstimate:
        if np.all(np.isfinite(est.hands)):
            self._out_hist.append((est.index, est.hands.copy()))
        return est

    def _lost(self, frame: _Frame) -> ClubEstimate:
        nan2 = np.full(2, np.nan)
        return ClubEstimate(frame.index, frame.stamp_ns, nan2, nan2.copy(), float("nan"), 0.0, False)

    def _hands_point(self, near: FloatArray, far: FloatArray) -> FloatArray:
        return near - (far - near) * self.config.grip_extension

    def _emit_det(self, frame: _Frame, det: _Det, ahead: list[_DPNode]) -> ClubEstimate:
        self.frames_detected += 1
        score = float(frame.cands.scores[det.cand]) if det.cand < len(frame.cands) else 0.0
        length = max(float(np.hypot(*(det.head - det.hands))), 1.0)
        conf = float(min(1.0, 0.5 + 0.5 * score / (2.0 * length)))
        # the refined hands go to the output only: the motion model keeps following the hypotheses'
        # own ends, which are consistent from frame to frame
        hands = self._refined_at(frame, det.cand, det.hands, det.head, det.measured)
        hands = self._crown(frame, self._smooth_hands(frame.index, hands, det.head, ahead))
        return ClubEstimate(
            frame.index,
            frame.stamp_ns,
            hands,
            det.head.copy(),
            det.angle,
            conf,
            True,
        )

    def _refined_at(
        self, frame: _Frame, cand: int, hands: FloatArray, head: FloatArray, measured: bool
    ) -> FloatArray:
        """Output hands point ((2,) px) of hypothesis ``cand`` of ``frame`` with DP hands ``hands``:
        refined along the shaft (:meth:`_refine_hands`), then the grip extension, or back onto the
        foreground when the refined point is off it. Cached per (frame, hypothesis): a look-ahead
        frame's path node is usually the same hypothesis (its hands within a few px on the same line)
        when the frame itself is finalised, and the bar's end barely depends on where the walk starts."""
        if frame.image is None:
            return self._hands_point(hands, head)
        key = (frame.index, cand)
        hit = self._refined.get(key)
        if hit is not None and float(np.hypot(*(hit[:2] - hands))) <= 3.0 * self._scale:
            return hit[2:].copy()
        # the colour trim is for the slow address and takeaway: high in the silhouette (the top, the
        # finish) the shaft behind the head and arms changes colour along its length, and a fast
        # shaft's blur mixes its colour with what is behind it
        cfg, st = self.config, self._state
        trim = (
            st is not None
            and abs(math.degrees(st.omega)) <= cfg.colour_trim_max_deg
            and (
                abs(math.degrees(st.omega)) >= cfg.colour_trim_min_deg
                or float(np.hypot(*st.hands_vel)) >= cfg.colour_trim_min_px * self._scale
            )
            and not frame.in_upper_body(hands, cfg.colour_trim_top)
        )
        hanging = self._hanging(frame, cand, hands, head)
        got = self._refine_hands(frame.image, hands, head, measured, frame.mask, trim, hanging)
        inside = _onto_foreground(frame.mask, got, head)
        # the grip is inside the hands, beyond the visible end of the shaft; but a point off the
        # foreground is past the hands already (the club ends in them): it goes back onto their edge
        got = inside if inside is not None else self._hands_point(got, head)
        got = self._hang_end(frame, got, head)
        self._refined[key] = np.concatenate([hands, got])
        return got

    def _hangs(self, hands: FloatArray, head: FloatArray) -> bool:
        """Whether the shaft ``hands -> head`` hangs from the hands (``hang_min_deg`` below level)."""
        d = head - hands
        n = float(np.hypot(*d))
        return n > 0 and float(d[1]) / n >= math.sin(math.radians(self.config.hang_min_deg))

    def _hanging(
        self, frame: _Frame, cand: int, hands: FloatArray, head: FloatArray
    ) -> tuple[FloatArray, _Frame] | None:
        """The far end of hypothesis ``cand`` on the line ``hands -> head`` ((2,) px) with its frame,
        when the shaft hangs from the hands and the DP's head (the hands plus the tracked length) lies
        past that end; else None. Face-on at the finish the visible shaft starts well below the hands
        (it hangs behind the shoulders), the DP's hands slide down it with the hypotheses' near ends,
        and the tracked length puts the head past the club's: most of ``hands -> head`` is then off
        the bar and :func:`follow_shaft` finds none (64_05 face-on seed 0, frames 69-77: output hands
        55-80 px down the shaft). The hypothesis' own extent is on it (:meth:`_refine_hands`)."""
        if self.config.hang_top_px <= 0 or cand >= len(frame.cands) or not self._hangs(hands, head):
            return None
        seg = frame.cands.segments[cand]
        length = float(np.hypot(*(head - hands)))
        u = (head - hands) / max(length, 1e-9)
        reach = max(float((seg[:2] - hands) @ u), float((seg[2:] - hands) @ u))
        return (hands + reach * u, frame) if 0.0 < reach < 0.9 * length else None

    def _hang_end(self, frame: _Frame, hands: FloatArray, head: FloatArray) -> FloatArray:
        """Output hands ((2,) px) of a club hanging from hands high in the silhouette moved up the
        shaft's line to where it leaves the foreground, ``crown_drop_px`` back, when that is within
        ``hang_walk_px`` and at the silhouette's top (``hang_top_px``): at the finish the fists are the
        top of the golfer, and the shaft below them, against the head, the arms or a pale sky, is a
        faint bar the refinement loses (64_07 face-on seed 7, frames 65-69: hands 30-50 px down it;
        64_04 face-on seed 7, 60-66: 25-45 px, where the shaft's stretch over the sky is a gap in the
        mask and the point off it went down to the next piece; 64_04 down the line at 60 fps: a 35-px
        gap between the head and the fists, hands 30-60 px down the line where ``_crown`` did not
        reach them). At the top of the backswing the club does not hang; at impact down the line it
        does, but the line leaves the foreground at the chest, 20-30 px below the head."""
        cfg = self.config
        if (
            cfg.hang_walk_px <= 0
            or cfg.hang_top_px <= 0
            or frame.mask is None
            or not self._hangs(hands, head)
            or not frame.in_upper_body(hands, cfg.hang_start)
        ):
            return hands
        s = self._scale
        u = (head - hands) / max(float(np.hypot(*(head - hands))), 1e-9)
        end = _foreground_end(frame.mask, hands, -u, cfg.hang_walk_px * s, cfg.hang_gap_px * s)
        if end is None or not frame.near_top(end, cfg.hang_top_px * s):
            return hands
        out = end + cfg.crown_drop_px * s * u
        return out if float((hands - out) @ u) > 0 else hands

    def _smooth_hands(
        self, index: int, hands: FloatArray, head: FloatArray, ahead: list[_DPNode]
    ) -> FloatArray:
        """Hands moved along their shaft line to a robust quadratic fit of the hands over the last
        ``smooth_past`` detected frames, this one and the look-ahead path's detections, when this
        frame is an outlier of it (see :mod:`golf_tracking.core.club.smooth`)."""
        cfg = self.config
        if cfg.smooth_past == 0:
            return hands
        for k in [k for k in self._refined if k[0] < index]:
            del self._refined[k]
        obs = [(i, h) for i, h in self._hands_hist if index - i <= cfg.smooth_past]
        self._hands_hist.append((index, hands.copy()))
        obs.append((index, hands))
        cur = len(obs) - 1
        tol = cfg.smooth_tol_px * self._scale
        for node, fr in zip(ahead, list(self._pending), strict=False):
            if node.cand >= 0 and node.head is not None:
                obs.append((fr.index, self._refined_at(fr, node.cand, node.hands, node.head, node.measured)))
        t = np.array([float(i) for i, _ in obs])
        fit = robust_quadratic(t, np.array([h for _, h in obs]), tol, cfg.smooth_min_inliers)
        if fit is None or fit[1][cur]:
            return hands
        return correct_along_shaft(hands, head, evaluate_quadratic(fit[0], t, float(index)))

    def _bridge(self, frame: _Frame, path: list[_DPNode]) -> ClubEstimate:
        """Estimate for a frame without a detection: cubic Hermite interpolation between the last
        detection and the next one on the look-ahead path, else constant-velocity extrapolation."""
        st, last = self._state, self._last_det
        if st is None or last is None:
            return self._lost(frame)
        nxt = next((n for n in path[1:] if n.cand >= 0), None)
        length = float(np.hypot(*(last.head - last.hands)))
        if nxt is not None:
            span = float(nxt.index - last.index)
            s = (frame.index - last.index) / span
            h00 = 2 * s**3 - 3 * s**2 + 1
            h10 = s**3 - 2 * s**2 + s
            h01 = -2 * s**3 + 3 * s**2
            h11 = s**3 - s**2
            ang = h00 * last.angle + h10 * span * st.omega + h01 * nxt.angle + h11 * span * nxt.omega
            hands = (
                h00 * last.hands + h10 * span * st.hands_vel + h01 * nxt.hands + h11 * span * nxt.hands_vel
            )
            length = (1 - s) * length + s * nxt.length
            conf = 0.5
        else:
            dt = frame.index - last.index
            # the motion is extrapolated with a decaying velocity: a long gap must not run away
            r = 0.7
            dt_eff = (1.0 - r**dt) / (1.0 - r)
            ang = last.angle + st.omega * dt_eff
            hands = last.hands + st.hands_vel * dt_eff
            conf = max(0.1, 0.45 - 0.05 * dt)
            out = self._extrapolate_output(frame)
            if out is not None:
                head = out + length * np.array([math.cos(ang), math.sin(ang)])
                return ClubEstimate(frame.index, frame.stamp_ns, out, head, float(ang), conf, False)
        head = hands + length * np.array([math.cos(ang), math.sin(ang)])
        return ClubEstimate(
            frame.index, frame.stamp_ns, self._crown(frame, self._hands_point(hands, head)), head, float(ang),
            conf, False,
        )

    def _extrapolate_output(self, frame: _Frame) -> FloatArray | None:
        """(2,) px: the emitted hands of the last frames extrapolated to ``frame`` by a least-squares
        quadratic in time; None without 4 of them in the last 5 frames or when the fit runs off the
        silhouette (the DP's extrapolation then stays; moving the fit onto the nearest body pixel
        instead held the hands at the crown on the face_on_driver bag: top 2 -> 5 frames off). A
        bridge with no detection ahead must not extrapolate the DP's own hands: face-on at the top
        they are a shaft piece's end above the head (the output has them at the fists,
        :meth:`_crown`) and drift further off the silhouette, and their velocity there is the piece's
        jitter, while the hands reverse into the downswing (64_08 face-on: a 6-frame run 30-90 px
        above the hands was taken as the top)."""
        index = frame.index
        obs = [(i, h) for i, h in self._out_hist if index - i <= 5]
        if len(obs) < 4 or frame.body_dist is None:
            return None
        t = np.array([float(i - index) for i, _ in obs])
        coef = np.polyfit(t, np.array([h for _, h in obs]), 2)  # (3, 2), highest power first
        out = np.asarray(coef[-1], dtype=np.float64)  # the fit at t = 0
        # the hands are on the silhouette: a fit that runs off it (the fast downswing) is not used
        return out if _sample(frame.body_dist, out) <= self.config.attach_px * self._scale else None

    def _crown(self, frame: _Frame, hands: FloatArray) -> FloatArray:
        """Output hands near the top of the silhouette moved to its crown there: at the top of the
        backswing the fists are the highest part of the golfer (above the head), while the shaft behind
        and above the head gives few, short edges and the estimate follows a limb edge or drifts. The
        highest point of the body (the shaft opened away, :func:`body_distance`) within
        ``crown_radius_px`` of the estimate, ``crown_drop_px`` below it; unchanged when the estimate is
        lower than ``crown_fraction`` of the silhouette's height from its top, or no body is near."""
        cfg = self.config
        if cfg.crown_fraction <= 0 or frame.body_dist is None or not np.all(np.isfinite(hands)):
            return hands
        if not frame.in_upper_body(hands, cfg.crown_fraction):
            return hands
        h, w = frame.body_dist.shape
        r = cfg.crown_radius_px * self._scale
        x0, x1 = max(int(hands[0] - r), 0), min(int(hands[0] + r) + 1, w)
        y0, y1 = max(int(hands[1] - r), 0), min(int(hands[1] + r) + 1, h)
        if x1 <= x0 or y1 <= y0:
            return hands
        ys, xs = np.nonzero(frame.body_dist[y0:y1, x0:x1] == 0)
        near = np.hypot(xs + x0 - hands[0], ys + y0 - hands[1]) <= r
        if not near.any():
            return hands
        ys, xs = ys[near], xs[near]
        top = int(ys.min())
        return np.array([float(xs[ys == top].mean()) + x0, top + y0 + cfg.crown_drop_px * self._scale])

    def _measure(self, frame: _Frame, node: _DPNode) -> _Det:
        assert node.head is not None
        return _Det(
            frame.index, node.hands.copy(), node.head.copy(), node.angle, node.cand, node.measured,
            node.fresh,
        )

    def _refine_hands(
        self,
        image: NDArray[np.uint8],
        hands: FloatArray,
        head: FloatArray,
        measured: bool = True,
        mask: NDArray[np.uint8] | None = None,
        colour_trim: bool = True,
        hanging: tuple[FloatArray, _Frame] | None = None,
    ) -> FloatArray:
        """Hands moved along the shaft line to where the visible bar ends on the hands side
        (:func:`follow_shaft`): the hypothesis' near end is where its edges stopped, not where the shaft
        enters the hands. Bounded: at most ``extend_px`` outward; inward ``trim_px`` for measured hands,
        half the shaft for hands placed from the motion prediction (which can overshoot the grip).
        ``hanging``: (the hypothesis' far end, its frame) from :meth:`_hanging`: when ``hands -> head``
        is not on a bar, the bar is followed from ``hands`` to that end instead, and kept when it ends
        high in the silhouette (``hang_start``)."""
        cfg = self.config
        got = follow_shaft(image, hands, head, cfg, mask, colour_trim)
        if got is None and hanging is not None:
            got = follow_shaft(image, hands, hanging[0], cfg, mask, colour_trim)
            # (a club hanging lower in the silhouette is not the finish's: at impact a bar found from
            # the hypothesis' end alone runs up a forearm)
            if got is not None and not hanging[1].in_upper_body(got[0], cfg.hang_start):
                got = None
        if got is None:
            return hands
        length = float(np.hypot(*(head - hands)))
        u = (head - hands) / max(length, 1e-9)
        t = float((got[0] - hands) @ u)
        if t > (self.config.trim_px * self._scale if measured else 0.5 * length):
            # the bar starts well inside the estimate: a faint (blurred, low-contrast) stretch of the
            # shaft near the hands, more often than a limb edge merged into the hypothesis; but at the
            # takeaway face-on a hypothesis on the lead forearm (on the shaft's line) does start the
            # track up the arm: a stretch that is mostly not of the bar's colour is not the shaft
            if not (colour_trim and t <= 0.5 * length and _off_colour(image, got, hands, self.config)):
                return hands
        return hands + t * u

    def _update_state(self, det: _Det) -> None:
        st = self._state
        length = float(np.hypot(*(det.head - det.hands)))
        if st is None or self._last_det is None or det.fresh:
            omega, hv, length_s = 0.0, np.zeros(2), length
        else:
            dt = max(det.index - st.index, 1)
            omega = 0.7 * (det.angle - st.angle) / dt + 0.3 * st.omega
            hv = 0.7 * (det.hands - st.hands) / dt + 0.3 * st.hands_vel
            length_s = 0.7 * st.length + 0.3 * length
        self._state = _State(det.index, det.angle, omega, det.hands, hv, length_s, det.fresh)
        self._ref_len = max(0.995 * self._ref_len, length_s)
        self._last_det = det
        self._gap = 0

    def _dp_path(self) -> list[_DPNode]:
        """Best path of hypotheses/misses over pending[0 .. lookahead] from the current state (one
        node per layer)."""
        cfg = self.config
        st = self._state
        assert st is not None
        sig_a = math.radians(cfg.angle_sigma_deg)
        layers: list[list[_DPNode]] = []
        root = _DPNode(
            0.0, st.angle, st.omega, st.hands, st.hands_vel, -1, -1, self._gap, st.index, st.length,
            fresh=st.fresh,
        )
        prev_layer = [root]
        for fr in list(self._pending)[: cfg.lookahead + 1]:
            layer: list[_DPNode] = []
            best = min(range(len(prev_layer)), key=lambda k: prev_layer[k].cost)
            pb = prev_layer[best]
            dtb = fr.index - pb.index
            layer.append(
                _DPNode(
                    pb.cost + cfg.miss_cost,
                    pb.angle + pb.omega * dtb,
                    pb.omega,
                    pb.hands + pb.hands_vel * dtb,
                    pb.hands_vel,
                    -1,
                    best,
                    pb.gap + 1,
                    fr.index,
                    pb.length,
                    fresh=pb.fresh,
                )
            )
            segs = fr.cands.segments
            for c in range(len(segs)):
                best_node = self._birth(fr, c, best, pb)
                for k, p in enumerate(prev_layer):
                    node = self._transition(fr, c, k, p, sig_a)
                    if node is not None and (best_node is None or node.cost < best_node.cost):
                        best_node = node
                if best_node is not None:
                    layer.append(best_node)
            layers.append(layer)
            # Keep the miss node and the cheapest few hypotheses as predecessors of the next layer
            # (the rest cannot win against them under the same motion model; bounds the DP's cost).
            keep = sorted(range(1, len(layer)), key=lambda i: layer[i].cost)[: cfg.dp_beam]
            prev_layer = [layer[0]] + [layer[i] for i in keep]
            layers[-1] = prev_layer  # back-pointers of the next layer index this pruned list
        k = min(range(len(prev_layer)), key=lambda i: prev_layer[i].cost)
        path: list[_DPNode] = []
        for li in range(len(layers) - 1, -1, -1):
            node = layers[li][k]
            path.append(node)
            k = node.back
        path.reverse()
        return path

    def _reward(self, score: float) -> float:
        """DP reward of a hypothesis' support (a sharp shaft's edge pair scores ~2x its length)."""
        ref = max(self._ref_len, 20.0 * self._scale)
        return self.config.score_weight * min(score / (2.0 * ref), 1.5)

    def _birth(self, fr: _Frame, c: int, k: int, p: _DPNode) -> _DPNode | None:
        """Re-acquisition: hypothesis ``c`` taken as the club without the motion prediction (fixed
        cost), oriented by the body. This lets the path leave a track that has gone wrong."""
        cfg = self.config
        if fr.body_dist is None:
            return None
        s = self._scale
        seg = fr.cands.segments[c]
        a0, b0 = seg[:2], seg[2:]
        da, db = _sample(fr.body_dist, a0), _sample(fr.body_dist, b0)
        if abs(da - db) <= cfg.end_margin_px * s or min(da, db) > cfg.attach_px * s:
            return None
        near, far = (a0, b0) if da < db else (b0, a0)
        length = float(np.hypot(*(far - near)))
        if length < 0.5 * self._ref_len:
            return None
        ang = p.angle + float(_wrap(math.atan2(far[1] - near[1], far[0] - near[0]) - p.angle))
        cost = p.cost + cfg.birth_cost - self._reward(float(fr.cands.scores[c]))
        free = max(0.3 * self._ref_len, 10.0 * s)
        cost += cfg.free_weight * max(0.0, 1.0 - max(da, db) / free) ** 2
        # No motion estimate survives a re-acquisition; gap=2 widens the next gates, and ``fresh``
        # opens the next step's angle and hands gates to ``fresh_gate_*`` (see _transition).
        return _DPNode(
            cost, ang, 0.0, near.copy(), np.zeros(2), c, k, 2, fr.index, length, far.copy(), fresh=True
        )

    def _transition(self, fr: _Frame, c: int, k: int, p: _DPNode, sig_a: float) -> _DPNode | None:
        """DP node for hypothesis ``c`` of ``fr`` reached from ``p`` (None when gated out). Both
        orientations of the hypothesis are tried: continuity of the angle decides when the shaft is
        well seen; when it was foreshortened (pointing at the camera, its image angle is unreliable)
        or after misses, the gate opens and the end nearer the golfer's body is preferred as the
        hands."""
        cfg = self.config
        s = self._scale
        if p.gap >= 2 and float(fr.cands.scores[c]) < cfg.resume_min_score_px * s:
            # after misses the gates are wide (and the angle extrapolated over the gap may still spin
            # with the backswing's velocity); a faint edge inside the body that happens to lie on
            # that angle (64_04 face-on seed 0, frame 37: 17 px, score 10) must not resume the track
            return None
        seg = fr.cands.segments[c]
        dt = fr.index - p.index
        pred_a = p.angle + p.omega * dt
        step_a = abs(p.omega * dt)
        foreshortened = p.length < 0.5 * self._ref_len
        gate_a = math.radians(cfg.angle_gate_deg) * (1 + 0.25 * p.gap) + 0.5 * step_a
        sig_ang = sig_a * (1.0 + 0.5 * p.gap) + 0.25 * step_a
        if foreshortened:
            gate_a, sig_ang = math.pi, max(sig_ang, math.radians(45.0))
        elif p.fresh:
            # no angular velocity yet after a re-acquisition: the fast downswing / follow-through
            # turns the shaft by tens of degrees per frame at 30 fps
            wide = math.radians(cfg.fresh_gate_deg)
            gate_a, sig_ang = max(gate_a, wide), max(sig_ang, 0.25 * wide)
        pred_h = p.hands + p.hands_vel * dt
        step_h = float(np.hypot(*(p.hands_vel * dt)))
        # the hands gate stops widening after 4 misses: over a long bridge (the shaft behind the head
        # at the top, face-on) it would otherwise reach a limb edge at the waist
        gate_p = cfg.position_gate_px * s * (1 + 0.25 * min(p.gap, 4)) + step_h
        sig_p = cfg.position_sigma_px * s + 0.5 * step_h
        if p.fresh:
            gate_p, sig_p = max(gate_p, cfg.fresh_gate_px * s), max(sig_p, 0.25 * cfg.fresh_gate_px * s)
        best: _DPNode | None = None
        a0, b0 = seg[:2], seg[2:]
        options = [(a0, b0), (b0, a0)]
        if fr.body_dist is not None:
            da, db = _sample(fr.body_dist, a0), _sample(fr.body_dist, b0)
            if abs(da - db) > cfg.end_margin_px * s:
                # one end clearly nearer the body: that is the hands end, whatever the prediction says
                options = [(a0, b0)] if da < db else [(b0, a0)]
        for near, far in options:
            ang = pred_a + float(_wrap(math.atan2(far[1] - near[1], far[0] - near[0]) - pred_a))
            ra = ang - pred_a
            if abs(ra) > gate_a:
                continue
            # hands prediction vs. the hypothesis: distance to its line, and to the hands point
            u = (far - near) / max(float(np.hypot(*(far - near))), 1e-9)
            off = pred_h - near
            perp = abs(float(off[0] * u[1] - off[1] * u[0]))
            if perp > gate_p:
                continue
            hands, head, length, measured = _hands_head(near, far, u, pred_h, p.length, fr.mask)
            if (
                not measured
                and p.gap > 0
                and cfg.silhouette_top > 0
                and fr.body_dist is not None
                and _sample(fr.body_dist, hands) > cfg.attach_px * s
            ):
                # after misses, hands placed from the prediction off the body (the attach test below
                # would drop the hypothesis): the club ends in the hands, which are inside the
                # silhouette; face-on at the top the shaft is foreshortened, its pieces behind the
                # head short, and a prediction from the address length overshoots past the head into
                # the background. Only high in the silhouette: lower down (the downswing, down the
                # line) the edge of the body on a limb's line would keep a lost track alive.
                edge = _last_on_mask(fr.mask, near, hands)
                if edge is None or not fr.in_upper_body(edge, cfg.silhouette_top):
                    continue
                hands, head = edge, edge + u * length
            dh = float(np.hypot(*(hands - pred_h)))
            if dh > gate_p:
                continue
            cost = p.cost + (ra / sig_ang) ** 2 + (perp / sig_p) ** 2 + 0.5 * (dh / sig_p) ** 2
            cost -= self._reward(float(fr.cands.scores[c]))
            if fr.body_dist is not None:
                # the club hangs from the hands: its hands end touches the body, its head end sticks out
                dn = _sample(fr.body_dist, hands)
                if dn > cfg.attach_px * s:
                    continue
                df = _sample(fr.body_dist, head)
                cost += cfg.end_weight * min(max(dn - df, 0.0) / (10.0 * s), 4.0) ** 2
                # the club head sticks out of the silhouette; an edge of a limb does not
                free = max(0.3 * self._ref_len, 10.0 * s)
                cost += cfg.free_weight * max(0.0, 1.0 - df / free) ** 2
                if not measured and cfg.inside_placed_cost > 0:
                    # hands placed from the prediction far up the line of a short hypothesis that lies
                    # wholly inside the silhouette: the only evidence is a line through the body (a
                    # collar, chest or leg edge), the hands are the DP's own guess, and their velocity
                    # decays (see below), so such a path stands still. In the face-on downswing, where
                    # the shaft is a blur, it is cheaper than misses and outlasts the re-acquisition
                    # of the shaft when it reappears (64_04 face-on seed 3: hands held at the collar
                    # over frames 40-53). A small cost: at the top the same placements are right.
                    inner = max(_sample(fr.body_dist, near), _sample(fr.body_dist, far))
                    lead = float((near - hands) @ u)
                    if inner <= cfg.end_margin_px * s and lead > cfg.inside_placed_lead * max(
                        p.length, self._ref_len
                    ):
                        cost += cfg.inside_placed_cost
            if best is None or cost < best.cost:
                omega = 0.7 * (ang - p.angle) / dt + 0.3 * p.omega if not foreshortened else p.omega
                # a hands point placed from the prediction must not feed its own velocity
                hv = 0.7 * (hands - p.hands) / dt + 0.3 * p.hands_vel if measured else 0.5 * p.hands_vel
                best = _DPNode(cost, ang, omega, hands, hv, c, k, 0, fr.index, length, head, measured)
        return best

    def _try_init(self) -> None:
        """Start a track on the first frames of the pending window whose hypotheses form a smooth
        triple (constant angular velocity, consistent line position), the best-supported one on the
        longest bar (``init_bar_weight``)."""
        cfg = self.config
        frames = list(self._pending)
        if len(frames) < 3:
            return
        s = self._scale
        f0, f1, f2 = frames[0], frames[1], frames[2]
        if not (len(f0.cands) and len(f1.cands) and len(f2.cands)):
            return
        tol = math.radians(cfg.init_angle_deg)
        triple: dict[int, float] = {}  # f0 hypothesis -> best score of a smooth triple through it
        for a in range(len(f0.cands)):
            sa = f0.cands.segments[a]
            ang0 = math.atan2(sa[3] - sa[1], sa[2] - sa[0])
            for b in range(len(f1.cands)):
                sb = f1.cands.segments[b]
                _, _, ang1 = _oriented(sb, ang0)
                if abs(ang1 - ang0) > math.radians(40):
                    continue
                if not _line_consistent(sa, sb, cfg.init_offset_px * s * 2):
                    continue
                for c in range(len(f2.cands)):
                    sc = f2.cands.segments[c]
                    _, _, ang2 = _oriented(sc, 2 * ang1 - ang0)
                    if abs(ang2 - 2 * ang1 + ang0) > tol:
                        continue
                    if not _line_consistent(sb, sc, cfg.init_offset_px * s * 2):
                        continue
                    score = float(f0.cands.scores[a] + f1.cands.scores[b] + f2.cands.scores[c])
                    triple[a] = max(triple.get(a, score), score)
        if not triple:
            return
        if cfg.init_bar_weight > 0 and f0.image is not None:
            # the shaft is a long thin bar, though LSD breaks it into pieces over the legs; a short,
            # strong static line (face-on, the plate's horizon showing through the shirt) must not
            # win: rank by the length of the bar each hypothesis lies on too (followed both ways)
            for k in triple:
                sk = f0.cands.segments[k]
                got_a = follow_shaft(f0.image, sk[:2], sk[2:], cfg, f0.mask)
                got_b = follow_shaft(f0.image, sk[2:], sk[:2], cfg, f0.mask)
                ea = got_a[0] if got_a is not None else sk[:2]
                eb = got_b[0] if got_b is not None else sk[2:]
                triple[k] += cfg.init_bar_weight * float(np.hypot(*(eb - ea)))
        seg = f0.cands.segments[max(triple, key=lambda k: triple[k])]
        a, b = seg[:2], seg[2:]
        # Orientation of a fresh track: the hands are the end nearer the golfer's body (the upper end
        # when there is no mask: the club hangs down at address).
        if f0.body_dist is not None and _sample(f0.body_dist, a) != _sample(f0.body_dist, b):
            near_first = _sample(f0.body_dist, a) < _sample(f0.body_dist, b)
        else:
            near_first = bool(a[1] <= b[1])
        if not near_first:
            a, b = b, a
        ang = math.atan2(b[1] - a[1], b[0] - a[0])
        # Anchored one frame before f0 so that the DP's first layer measures f0 itself.
        self._state = _State(f0.index - 1, ang, 0.0, a.copy(), np.zeros(2), float(np.hypot(*(b - a))))
        self._ref_len = float(np.hypot(*(b - a)))
        self._last_det = None
        self._gap = 0


def _hands_head(
    near: FloatArray,
    far: FloatArray,
    u: FloatArray,
    pred_hands: FloatArray,
    length: float,
    mask: NDArray[np.uint8] | None,
    tol: float = 6.0,
) -> tuple[FloatArray, FloatArray, float, bool]:
    """Hands point (visible near end, no grip extension), head, updated shaft length and whether the
    hands were measured (False: placed from the prediction), from an oriented hypothesis.

    A hypothesis shorter than the shaft is a piece of it: motion blur fades the head end, and over a
    textured body the edges break up near the hands. Its near end is the hands when it agrees with
    the motion model's prediction (within ``tol`` px along the shaft) or lies beyond it; when the
    prediction is further out, the near end is a break in the edges and the hands go to the
    prediction's projection on the measured line (unless following the line back from the near end
    leaves the foreground there: then the hands are where it enters it)."""
    seg_len = float(np.hypot(*(far - near)))
    if seg_len >= 0.9 * length:
        new_len = 0.7 * length + 0.3 * seg_len if seg_len <= 1.5 * length else seg_len
        return near.copy(), far.copy(), new_len, True
    along = float((pred_hands - near) @ u)  # > 0: the prediction lies toward the head from near
    if along >= -tol:
        # the near end is at or beyond the predicted hands: trust it, foreshortened or not
        new_len = 0.8 * length + 0.2 * seg_len if seg_len >= 0.6 * length else length
        return (
            near.copy(),
            near + u * max(seg_len, new_len) if seg_len < 0.6 * length else far.copy(),
            new_len,
            True,
        )
    if mask is not None:
        reach = min(length - seg_len, -along + tol)
        ks = np.arange(0.0, max(reach, 0.0) + 1.0)
        inside = _on_mask_along(mask, near, -u, ks)
        if not inside[0] and np.any(inside):
            # the line leaves the foreground beyond the near end and re-enters it at the hands
            k0 = float(ks[int(np.argmax(inside))])
            hands = near - u * k0
            return hands, hands + u * length, length, True
    hands = near - u * (-along)
    return hands, hands + u * length, length, False


def _off_colour(
    image: NDArray[np.uint8], bar: tuple[FloatArray, FloatArray], far: FloatArray, cfg: ClubConfig
) -> bool:
    """Whether most of the line from the bar's end ``bar[0]`` to ``far`` ((2,) px) differs from the
    median colour of the bar ``bar[0] -> bar[1]`` by more than ``extend_colour_tol`` (any channel)."""
    h, w = image.shape[:2]

    def samples(p: FloatArray, q: FloatArray) -> NDArray[np.float32]:
        n = max(int(np.hypot(*(q - p))), 1)
        ks = (np.arange(n) + 0.5) / n
        pts = np.rint(p[None, :] + ks[:, None] * (q - p)[None, :]).astype(np.int64)
        x, y = np.clip(pts[:, 0], 0, w - 1), np.clip(pts[:, 1], 0, h - 1)
        return np.asarray(image[y, x], dtype=np.float32).reshape(n, -1)

    own = np.median(samples(bar[0], bar[1]), axis=0)
    diff = np.max(np.abs(samples(bar[0], far) - own), axis=1)
    return bool(np.mean(diff > cfg.extend_colour_tol) > 0.5)


def _on_mask_along(
    mask: NDArray[np.uint8], start: FloatArray, u: FloatArray, ks: FloatArray
) -> NDArray[np.bool_]:
    """(len(ks),) bool: whether ``mask`` is foreground at the pixels nearest ``start + k * u`` ((2,) px
    and a direction; ``ks`` px along it); False outside the image."""
    h, w = mask.shape
    pts = np.rint(start[None, :] + ks[:, None] * u[None, :]).astype(np.int64)
    ok = (pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)
    fg = np.zeros(len(ks), dtype=bool)
    fg[ok] = mask[pts[ok, 1], pts[ok, 0]] > 0
    return fg


def _last_on_mask(mask: NDArray[np.uint8] | None, start: FloatArray, end: FloatArray) -> FloatArray | None:
    """(2,) px: the last foreground pixel of ``mask`` on the segment ``start -> end`` walking from
    ``start``, which must be on the foreground; None otherwise (or without a mask)."""
    if mask is None:
        return None
    d = end - start
    ks = np.arange(0.0, float(np.hypot(*d)) + 1.0)
    u = d / max(float(ks[-1]), 1e-9)
    fg = _on_mask_along(mask, start, u, ks)
    if not fg[0]:
        return None
    return np.asarray(start + float(ks[int(np.flatnonzero(fg)[-1])]) * u, dtype=np.float64)


def _foreground_end(
    mask: NDArray[np.uint8], start: FloatArray, u: FloatArray, reach: float, gap: float
) -> FloatArray | None:
    """(2,) px: the last foreground pixel of ``mask`` walking from ``start`` along the unit ``u``
    across gaps of up to ``gap`` px, when the foreground starts within ``gap`` of ``start`` and ends
    within ``reach`` px of it; None otherwise (it goes on further: an arm, the body)."""
    ks = np.arange(0.0, reach + gap + 1.0)
    idx = np.flatnonzero(_on_mask_along(mask, start, u, ks))
    if len(idx) == 0 or idx[0] > gap:
        return None
    brk = np.flatnonzero(np.diff(idx) > gap + 1)
    last = int(idx[brk[0]]) if len(brk) else int(idx[-1])
    if last > reach or (len(brk) == 0 and last >= len(ks) - 1 - gap):
        return None
    return np.asarray(start + float(ks[last]) * u, dtype=np.float64)


def _onto_foreground(
    mask: NDArray[np.uint8] | None, hands: FloatArray, head: FloatArray
) -> FloatArray | None:
    """(2,) px: ``hands`` moved along the shaft toward ``head`` onto the first foreground pixel, when it
    lies off the foreground ``mask`` ((H, W) uint8, nonzero = foreground); None when it is on it (or
    there is no mask, or no foreground within half the shaft)."""
    if mask is None or mask.size == 0:
        return None
    d = head - hands
    length = float(np.hypot(*d))
    if length < 1.0:
        return None
    ks = np.arange(0.0, 0.5 * length)
    fg = _on_mask_along(mask, hands, d / length, ks)
    if fg[0] or not fg.any():
        return None
    return np.asarray(hands + float(ks[int(np.argmax(fg))]) * (d / length), dtype=np.float64)


def _sample(img: NDArray[np.float32], pt: FloatArray) -> float:
    h, w = img.shape
    x = min(max(int(round(pt[0])), 0), w - 1)
    y = min(max(int(round(pt[1])), 0), h - 1)
    return float(img[y, x])


def body_distance(mask: NDArray[np.uint8], config: ClubConfig | None = None) -> NDArray[np.float32] | None:
    """Distance (px, (H, W) float32) to the golfer's body: the largest blob of the foreground mask once
    thin parts (the shaft) are opened away, so the club head is not part of it. None for an empty mask.
    Computed at half resolution (it only ranks the two ends of a shaft)."""
    cfg = config or ClubConfig()
    h, w = mask.shape
    small = cv2.resize(
        (mask > 0).astype(np.uint8), (max(w // 2, 1), max(h // 2, 1)), interpolation=cv2.INTER_NEAREST
    )
    s = _scale(h) / 2.0
    k = max(3, int(round(cfg.body_open_px * s)) | 1)
    body = cv2.morphologyEx(small, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(body, connectivity=8)
    if n < 2:
        return None
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    outside = np.where(labels == big, 0, 255).astype(np.uint8)
    dist = cv2.distanceTransform(outside, cv2.DIST_L2, 3) * 2.0
    return np.asarray(cv2.resize(dist, (w, h), interpolation=cv2.INTER_NEAREST), dtype=np.float32)


def _line_consistent(s1: FloatArray, s2: FloatArray, tol: float) -> bool:
    """Midpoint of each segment within ``tol`` px of the other's line."""
    for p, q in ((s1, s2), (s2, s1)):
        a, b = q[:2], q[2:]
        u = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
        m = (p[:2] + p[2:]) * 0.5 - a
        if abs(float(m[0] * u[1] - m[1] * u[0])) > tol:
            return False
    return True


def track_frames(
    frames: list[NDArray[np.uint8]],
    masks: list[NDArray[np.uint8] | None] | None = None,
    config: ClubConfig | None = None,
    stamps_ns: list[int] | None = None,
    background: NDArray[np.uint8] | None = None,
) -> list[ClubEstimate]:
    """Run a :class:`ClubTracker` over a whole sequence of grey or BGR frames (offline convenience)."""
    tr = ClubTracker(config)
    out: list[ClubEstimate] = []
    for i, f in enumerate(frames):
        m = masks[i] if masks is not None else None
        out += tr.push(i, stamps_ns[i] if stamps_ns else i, f, m, background)
    out += tr.flush()
    return out
