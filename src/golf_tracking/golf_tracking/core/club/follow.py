"""Following a shaft estimate's line in the image along the thin-bar profile.

LSD often finds only part of the shaft (over a textured body its edges break up), and the hands end
of a hypothesis is where its edges happened to stop, not where the shaft disappears into the hands.
:func:`follow_shaft` re-aims the estimate's line within a few degrees and walks the thin-bar profile
(:func:`ridge_profile`) toward the hands, across occlusions where the bar reappears with the shaft's
colour. Points are ``(2,) float64`` px ``(u, v)``; images ``(H, W, 3)`` BGR or ``(H, W)`` grey uint8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray, IntArray
from golf_tracking.core.club.candidates import image_scale
from golf_tracking.core.club.config import ClubConfig, FollowConfig

__all__ = ["follow_shaft", "off_colour", "ridge_profile"]


def ridge_profile(
    img: NDArray[np.float32], origins: FloatArray, dirs: FloatArray, ts: FloatArray, half: float
) -> tuple[FloatArray, NDArray[np.float32]]:
    """Thin-bar strength (L, T) float64 and the colour on the line (L, T, C) float32 along L lines
    ``origins[l] + t dirs[l]`` ((L, 2) px, unit (L, 2)) at ``ts`` (T,) px. Strength: for each sample
    the best, over the colour channels and over centre offsets of -1/0/+1 px across the line, of the
    smaller contrast of the centre against the two sides ``half`` px away, with one sign (brighter or
    darker than both). An edge (one side like the centre) or a uniform region (the hands, a sleeve)
    scores ~0. ``img`` (H, W) or (H, W, C) float32, grey levels."""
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


@dataclass(frozen=True, eq=False)
class _Lines:
    """The re-aimed lines of one estimate: ``mids`` (L, 2) px, unit ``dirs`` (L, 2), samples at ``ts``
    (T,) px along them (``pts`` (L, T, 2) px), the re-aim ``dd`` (L,) rad and shift ``ss`` (L,) px,
    ``on_seg`` (T,) bool: the sample lies on the estimate itself."""

    mids: FloatArray
    dirs: FloatArray
    ts: FloatArray
    pts: FloatArray
    dd: FloatArray
    ss: FloatArray
    on_seg: NDArray[np.bool_]


def _aimed_lines(
    a: FloatArray, b: FloatArray, length: float, reach: float, cfg: FollowConfig, s: float
) -> _Lines:
    """Candidate lines of the estimate ``a -> b``: re-aimed about its midpoint and shifted across (an
    LSD midline can be off by a px or two and a few degrees), sampled from ``reach`` px beyond ``a``
    to ``b`` (followed toward ``a`` only)."""
    mid = (a + b) * 0.5
    base = math.atan2(b[1] - a[1], b[0] - a[0])
    ts = np.arange(-0.5 * length - reach, 0.5 * length + 1.0, 1.0)
    on_seg = np.abs(ts) <= 0.5 * length
    deltas = np.radians(np.arange(-cfg.extend_angle_deg, cfg.extend_angle_deg + 1e-6, cfg.aim_step_deg))
    shifts = np.arange(-cfg.shift_px, cfg.shift_px + 0.01, cfg.shift_px) * max(1.0, s)
    dd, ss = np.meshgrid(deltas, shifts, indexing="ij")
    dd, ss = dd.ravel(), ss.ravel()
    dirs = np.stack([np.cos(base + dd), np.sin(base + dd)], axis=1)
    mids = mid[None, :] + ss[:, None] * np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    pts = mids[:, None, :] + ts[None, :, None] * dirs[:, None, :]
    return _Lines(mids, dirs, ts, pts, dd, ss, on_seg)


def _bar_on_lines(
    frame: NDArray[np.uint8], lines: _Lines, half: float, cfg: FollowConfig, mask: NDArray[np.uint8] | None
) -> tuple[NDArray[np.bool_], NDArray[np.float32]] | None:
    """Where each line is on the bar ((L, T) bool) and the colour on it ((L, T, C) float32), or None
    when the lines leave the image or the estimate is not on a bar of ``extend_min_contrast``."""
    h, w = frame.shape[:2]
    pts = lines.pts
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
    r, colour = ridge_profile(img, lines.mids - np.array([x0, y0]), lines.dirs, lines.ts, half)
    inside = (pts[..., 0] >= 0) & (pts[..., 0] <= w - 1) & (pts[..., 1] >= 0) & (pts[..., 1] <= h - 1)
    r[~inside] = 0.0
    ref = float(np.max(np.median(r[:, lines.on_seg], axis=1)))
    if ref < cfg.extend_min_contrast:
        return None
    on = r >= max(cfg.extend_fraction * ref, cfg.floor_share * cfg.extend_min_contrast)
    if mask is not None and mask.shape == (h, w):
        nrm = np.stack([-lines.dirs[:, 1], lines.dirs[:, 0]], axis=1)[:, None, :]

        def fg(off: float) -> NDArray[np.bool_]:
            q = np.rint(pts + off * nrm).astype(np.int64)
            qx, qy = np.clip(q[..., 0], 0, w - 1), np.clip(q[..., 1], 0, h - 1)
            return np.asarray(mask[qy, qx] > 0)

        # a thin foreground bar on the line (foreground at the centre, background on both sides)
        on |= fg(0.0) & ~fg(-half - 1.0) & ~fg(half + 1.0) & inside
    return on, colour


@dataclass(frozen=True, eq=False)
class _Runs:
    """Runs of bar on every line (gaps bridged): ``line``, ``start``, ``end`` (R,) sample indices,
    ``cover`` (R,) samples of the estimate covered, ``line_first`` (R,) index of the line's first run."""

    line: IntArray
    start: IntArray
    end: IntArray
    cover: IntArray
    line_first: IntArray


def _runs(on: NDArray[np.bool_], on_seg: NDArray[np.bool_], gap: int) -> _Runs | None:
    li, ix = np.nonzero(on)
    if len(li) == 0:
        return None
    cs = np.concatenate([[0], np.cumsum(on_seg)])
    brk = np.nonzero((np.diff(ix) > gap + 1) | (np.diff(li) != 0))[0]
    r_line = li[np.concatenate([[0], brk + 1])]
    r_start = ix[np.concatenate([[0], brk + 1])]
    r_end = ix[np.concatenate([brk, [len(ix) - 1]])]
    cover = cs[r_end + 1] - cs[r_start]
    return _Runs(r_line, r_start, r_end, cover, np.searchsorted(r_line, r_line))


def _longest_bar(
    runs: _Runs, lines: _Lines, colour: NDArray[np.float32], jump: float, min_run: float, cfg: FollowConfig
) -> tuple[int, int, int] | None:
    """(line, start, end) of the longest bar (sample indices) over the lines' runs that cover at least
    ``min_cover`` of the estimate, each extended toward the hands across occlusions of up to ``jump``
    px by runs of at least ``min_run`` px of the shaft's colour; None without such a run."""
    n_seg = int(np.count_nonzero(lines.on_seg))
    r_line, r_start, r_end, cover, line_first = runs.line, runs.start, runs.end, runs.cover, runs.line_first
    order = np.lexsort((-cover, r_line))  # stable: by line, then most cover first
    top = np.concatenate([[True], r_line[order][1:] != r_line[order][:-1]])
    cand = order[top]
    cand = cand[cover[cand] >= cfg.min_cover * n_seg]
    if len(cand) == 0:
        return None
    # the key of a line is (bar length, -|delta| - tie |shift|, -line): the longest bar wins, then the
    # least re-aimed line, then the first line; a line's bar is at most its chosen run extended over
    # all its earlier runs, so the lines are tried in the order of that bound, until none can win
    tie = -np.abs(lines.dd) - cfg.shift_tie * np.abs(lines.ss)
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
    return -best[2], int(r_start[best[3]]), int(r_end[best[4]])


def _colour_trimmed_start(
    colour: NDArray[np.float32], on_seg: NDArray[np.bool_], start: int, end: int, cfg: FollowConfig, s: float
) -> int:
    """The bar's hands end moved back over an off-colour tail (a finger or the gap between the fists is
    a thin skin-coloured bar on the shaft's line at the takeaway) to where the shaft's own colour
    resumes (two samples in a row); ``colour`` (T, C) of the chosen line."""
    own_idx = np.flatnonzero(on_seg[start : end + 1]) + start
    cap = int(cfg.extend_colour_trim_px * s)
    if len(own_idx) and end - start > 2 * cap:
        # (the estimate's own near end can be on the hands too: the tail is searched into it)
        own_c = np.median(colour[own_idx], axis=0)
        ok = np.max(np.abs(colour[start : start + cap + 2] - own_c), axis=1) <= cfg.extend_colour_tol
        both = np.flatnonzero(ok[:-1] & ok[1:])
        if len(both):
            start += int(both[0])
    return start


def follow_shaft(
    frame: NDArray[np.uint8],
    a: FloatArray,
    b: FloatArray,
    config: ClubConfig | None = None,
    mask: NDArray[np.uint8] | None = None,
    colour_trim: bool = True,
) -> tuple[FloatArray, FloatArray] | None:
    """The visible extent of the thin bar that a shaft estimate ``a -> b`` ((2,) float64 px each) lies on.

    Along the estimate's line, re-aimed within ``extend_angle_deg`` about its midpoint (a short piece's
    angle is not precise enough to follow far), the thin-bar profile (:func:`ridge_profile`) is followed
    outward while it stays above ``extend_fraction`` of its strength on the estimate (gaps of
    ``extend_gap_px`` bridged). Returns the ends ``(a', b')`` of the longest such run that covers at
    least half of the estimate (in the order of ``a``, ``b``), or None when the estimate is not on a
    bar (a limb edge, a blur) or ``extend_px`` is 0. ``frame`` (H, W, 3) or (H, W) uint8; ``mask``
    (H, W) uint8 foreground or None: where it is a thin foreground bar on the line (foreground at the
    centre, background on both sides) the shaft goes on too, however faint its contrast in the image
    (a grey shaft against a pale sky). ``colour_trim``: the hands end goes back over a short
    off-colour tail (``extend_colour_trim_px``)."""
    cfg = (config or ClubConfig()).follow
    if cfg.extend_px <= 0:
        return None
    s = image_scale(frame.shape[0])
    half = max(cfg.ridge_half_min_px, cfg.ridge_half_px * s)
    length = float(np.hypot(*(b - a)))
    if length < 1.0:
        return None
    lines = _aimed_lines(a, b, length, cfg.extend_px * s, cfg, s)
    got = _bar_on_lines(frame, lines, half, cfg, mask)
    if got is None:
        return None
    on, colour = got
    runs = _runs(on, lines.on_seg, max(1, int(round(cfg.extend_gap_px * s))))
    if runs is None:
        return None
    bar = _longest_bar(runs, lines, colour, cfg.extend_jump_px * s, cfg.extend_min_run_px * s, cfg)
    if bar is None:
        return None
    lb, start, end = bar
    if colour_trim and cfg.extend_colour_trim_px > 0:
        start = _colour_trimmed_start(colour[lb], lines.on_seg, start, end, cfg, s)
    m, u = lines.mids[lb], lines.dirs[lb]
    return m + float(lines.ts[start]) * u, m + float(lines.ts[end]) * u


def off_colour(
    image: NDArray[np.uint8], bar: tuple[FloatArray, FloatArray], far: FloatArray, config: ClubConfig
) -> bool:
    """Whether most (``off_colour_share``) of the line from the bar's end ``bar[0]`` to ``far`` ((2,)
    px) differs from the median colour of the bar ``bar[0] -> bar[1]`` by more than
    ``extend_colour_tol`` grey levels (any channel)."""
    h, w = image.shape[:2]

    def samples(p: FloatArray, q: FloatArray) -> NDArray[np.float32]:
        n = max(int(np.hypot(*(q - p))), 1)
        ks = (np.arange(n) + 0.5) / n
        pts = np.rint(p[None, :] + ks[:, None] * (q - p)[None, :]).astype(np.int64)
        x, y = np.clip(pts[:, 0], 0, w - 1), np.clip(pts[:, 1], 0, h - 1)
        return np.asarray(image[y, x], dtype=np.float32).reshape(n, -1)

    own = np.median(samples(bar[0], bar[1]), axis=0)
    diff = np.max(np.abs(samples(bar[0], far) - own), axis=1)
    return bool(np.mean(diff > config.follow.extend_colour_tol) > config.refine.off_colour_share)
