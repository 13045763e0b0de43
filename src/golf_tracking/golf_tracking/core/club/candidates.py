"""Per-frame shaft hypotheses, after Lepetit, Shahrokhni & Fua (CVPR 2003): line segments from OpenCV's
LSD on a thin-bar evidence image restricted to the (dilated) foreground, paired when they are close,
nearly parallel and of opposite gradient polarity (the two edges of a thin bright or dark bar), then
merged when collinear. Each hypothesis is a midline segment with a score (its supported length).

Segments are ``(4,) float64 [u1, v1, u2, v2]`` px (u right, v down); pixel sizes of the config are for
a 480-px-high image and scale with :func:`image_scale`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.config import ClubConfig, ClubError, EvidenceConfig

__all__ = [
    "Candidates",
    "detect_shaft_candidates",
    "image_scale",
    "line_segment_detector",
    "merge_collinear",
    "pair_segments",
    "shaft_evidence",
]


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
        """No hypotheses (a frame without a usable image or without lines)."""
        return Candidates(np.zeros((0, 4)), np.zeros(0))


def image_scale(height: int) -> float:
    """Scale of the config's pixel sizes for an image ``height`` px high (1 at 480 lines)."""
    return height / 480.0


def line_segment_detector(scale: float = 0.6) -> cv2.LineSegmentDetector:
    """OpenCV's LSD with standard refinement at internal image ``scale`` (``lsd_scale``)."""
    return cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD, scale)


def _kernel(cfg: EvidenceConfig, s: float) -> NDArray[np.uint8]:
    k = max(3, int(round(cfg.thin_kernel_px * s)) | 1)
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)), dtype=np.uint8)


def _against_plate(
    frame: NDArray[np.uint8], background: NDArray[np.uint8], cfg: EvidenceConfig, s: float
) -> NDArray[np.uint8]:
    """(H, W) uint8: the top-hat (``blur_kernel_px``) of the per-pixel maximum channel difference of
    ``frame`` to the plate ``background`` (same size), after the plate's global gain is matched."""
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
    k = cfg.illumination_stride
    fs = frame[::k, ::k].reshape(-1, frame.shape[2] if frame.ndim == 3 else 1).astype(np.float32)
    bs = b[::k, ::k].reshape(fs.shape).astype(np.float32)
    gain = np.median(fs / np.maximum(bs, cfg.illumination_floor), axis=0)
    if np.any(np.abs(gain - 1.0) > cfg.illumination_tol):
        levels = np.arange(256, dtype=np.float32)[:, None]
        lut = np.clip(levels * gain[None, :] + 0.5, 0, 255).astype(np.uint8)
        b = cv2.LUT(b, lut.reshape(1, 256, -1)) if b.ndim == 3 else cv2.LUT(b, lut[:, 0])
    diff = cv2.absdiff(frame, b)
    if diff.ndim == 3:
        diff = cv2.max(cv2.max(diff[:, :, 0], diff[:, :, 1]), diff[:, :, 2])
    # wider top-hat against the plate: a motion-blurred shaft is a fan several px wide
    kd = max(3, int(round(cfg.blur_kernel_px * s)) | 1)
    kern = cv2.getStructuringElement(cv2.MORPH_RECT, (kd, kd))
    return np.asarray(cv2.morphologyEx(diff, cv2.MORPH_TOPHAT, kern), dtype=np.uint8)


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
    cfg = (config or ClubConfig()).evidence
    if frame.dtype != np.uint8 or frame.ndim not in (2, 3):
        raise ClubError(f"frame must be (H, W) or (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
    h, w = frame.shape[:2]
    s = image_scale(h)
    kern = _kernel(cfg, s)
    gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    thin = cv2.add(
        cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, kern), cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, kern)
    )
    if mask is not None:
        if mask.shape != (h, w):
            raise ClubError(f"mask shape {mask.shape} does not match the image {(h, w)}")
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
            raise ClubError(f"background shape {background.shape[:2]} does not match the image {(h, w)}")
        ev = cv2.max(ev, _against_plate(frame, background, cfg, s))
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
    club = config or ClubConfig()
    cfg = club.evidence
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
    ev = shaft_evidence(frame, mask, background, club)
    h = ev.shape[0]
    s = image_scale(h)
    det = lsd if lsd is not None else line_segment_detector(cfg.lsd_scale)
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
    cands = pair_segments(seg, d, length, cfg, s)
    if up > 1:  # back to the input's pixels (centre-of-pixel origin)
        cands = Candidates((cands.segments + 0.5) / up - 0.5, cands.scores / up)
    return cands


def pair_segments(
    seg: FloatArray, d: FloatArray, length: FloatArray, cfg: EvidenceConfig, s: float
) -> Candidates:
    """Shaft hypotheses from LSD segments ``seg`` (N, 4) px with their vectors ``d`` (N, 2) px and
    lengths (N,) px: antiparallel edges close across and overlapping along are paired into their
    midline (score: ``pair_score_gain`` x overlap), long unpaired segments kept as weaker hypotheses,
    collinear pieces merged (:func:`merge_collinear`); the ``max_candidates`` best, by decreasing
    score. ``s``: :func:`image_scale` of the image."""
    n = len(seg)
    dirs = d / length[:, None]
    mids = (seg[:, :2] + seg[:, 2:]) * 0.5
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    cos_ij = dirs @ dirs.T  # LSD orients segments by gradient: the two edges of a bar are antiparallel
    parallel = cos_ij < -math.cos(math.radians(cfg.max_pair_angle_deg))
    rel = mids[None, :, :] - mids[:, None, :]  # rel[i, j] = mid_j - mid_i
    perp = np.abs(np.einsum("ijk,ik->ij", rel, normals))
    close = (perp <= cfg.max_pair_width_px * s) & (perp >= cfg.min_pair_width_px)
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
        out_score.append(float(overlap[i, j]) * cfg.pair_score_gain)
        paired[i] = paired[j] = True
    if cfg.single_min_px > 0:
        for i in np.nonzero(~paired & (length >= cfg.single_min_px * s))[0].tolist():
            out_seg.append(seg[i].copy())
            out_score.append(float(length[i]) * cfg.single_score_gain)
    if not out_seg:
        return Candidates.empty()
    segs = np.asarray(out_seg)
    scores = np.asarray(out_score)
    segs, scores = merge_collinear(segs, scores, cfg, s)
    order = np.argsort(-scores)[: cfg.max_candidates]
    return Candidates(segs[order], scores[order])


def merge_collinear(
    segs: FloatArray, scores: FloatArray, cfg: EvidenceConfig, s: float
) -> tuple[FloatArray, FloatArray]:
    """Greedy merge (best score first) of hypotheses on one line: pieces of a partly occluded shaft.
    ``segs`` (K, 4) px, ``scores`` (K,) px; returns the merged segments (M, 4) px and their summed
    scores (M,), best first. ``s``: :func:`image_scale` of the image."""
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
