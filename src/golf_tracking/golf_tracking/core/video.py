"""Video frames as they come from phones, tripods and broadcasts: black letterbox / pillarbox bars, and
the map from processed pixels back to pixels of the original (decoded, upright) frame.

Frames are ``(H, W, 3) uint8`` BGR or ``(H, W) uint8``; crops ``(x0, y0, w, h)`` int px of the original
frame (x right, y down); points ``(N, 2)`` float px with pixel centres at integer coordinates (the
camera model's convention: principal point (W - 1) / 2), so a resize of a crop of width w to
width w' maps u_original = x0 + (u + 0.5) w / w' - 0.5 (w' / w is ``scale`` up to rounding).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from golf_tracking.core.arrays import FloatArray

__all__ = ["BAR_LEVEL", "FRAME_MAP_FILE", "MIN_BAR_FRACTION", "FrameMap", "LetterboxDetector",
           "detect_letterbox"]

#: Sidecar of an ingested bag, in its directory (written by ``golf-swing ingest``): {"frame_map":
#: FrameMap.to_json(), "focal_px", "focal_given", "golfer_height_m" (null when not given), "video"}.
FRAME_MAP_FILE = "frame_map.json"

#: Grey level (max over channels) at or below which a pixel counts as a black bar: bars of compressed
#: video are not exactly 0 (a few levels of ringing and noise), picture content rarely stays this
#: dark across a whole row in every sampled frame.
BAR_LEVEL = 24
#: A bar narrower than this fraction of the frame side is ignored (a dark edge row is not a bar).
MIN_BAR_FRACTION = 0.02
_MAX_BRIGHT_FRACTION = 0.01  # a bar row / column may have this fraction of brighter pixels (noise)


def _bar(content: np.ndarray, min_len: int) -> tuple[int, int]:
    """Leading and trailing bar lengths of one axis: the runs of non-``content`` entries (1-D bool) at
    both ends, kept only as a symmetric pair (both at least ``min_len``, equal within a quarter of
    the longer one or 4 px), else (0, 0)."""
    idx = np.flatnonzero(content)
    if idx.size == 0:
        return 0, 0
    start, end = int(idx[0]), int(content.size - 1 - idx[-1])
    if min(start, end) < min_len or abs(start - end) > max(4.0, 0.25 * max(start, end)):
        return 0, 0
    return start, end


class LetterboxDetector:
    """Black bars of one video, from its frames fed one by one (memory O(H + W)).

    A row (column) belongs to a bar when, in every frame fed, at most 1 % of its pixels are brighter
    than ``level`` (max over channels). Bars are the runs of such rows (columns) at the frame's edges,
    at least ``min_fraction`` of the side long, in symmetric pairs (letterbox: top and bottom;
    pillarbox: left and right): a dark region on one side only is taken to be picture. When the bars
    would leave less than half of either side the video is taken to be dark, not letterboxed.
    """

    def __init__(self, level: int = BAR_LEVEL, min_fraction: float = MIN_BAR_FRACTION) -> None:
        self.level = level
        self.min_fraction = min_fraction
        self._rows: FloatArray | None = None  # (H,) max over frames of the bright fraction per row
        self._cols: FloatArray | None = None  # (W,)

    def add(self, frame: np.ndarray) -> None:
        """Feed one frame ((H, W, 3) or (H, W) uint8); ValueError when its size differs."""
        f = np.asarray(frame)
        bright = (f.max(axis=2) if f.ndim == 3 else f) > self.level
        rows, cols = bright.mean(axis=1), bright.mean(axis=0)
        if self._rows is None or self._cols is None:
            self._rows, self._cols = rows, cols
            return
        if rows.shape != self._rows.shape or cols.shape != self._cols.shape:
            raise ValueError(f"frame {f.shape[1]}x{f.shape[0]} differs in size from the first "
                             f"({self._cols.size}x{self._rows.size})")
        np.maximum(self._rows, rows, out=self._rows)
        np.maximum(self._cols, cols, out=self._cols)

    def crop(self) -> tuple[int, int, int, int]:
        """The picture inside the bars, ``(x0, y0, w, h)`` px; ValueError when no frame was fed."""
        if self._rows is None or self._cols is None:
            raise ValueError("no frame was fed to the letterbox detector")
        h, w = self._rows.size, self._cols.size
        top, bottom = _bar(self._rows > _MAX_BRIGHT_FRACTION, int(np.ceil(self.min_fraction * h)))
        left, right = _bar(self._cols > _MAX_BRIGHT_FRACTION, int(np.ceil(self.min_fraction * w)))
        ch, cw = h - top - bottom, w - left - right
        if ch < h / 2 or cw < w / 2:
            return 0, 0, w, h
        return left, top, cw, ch


def detect_letterbox(frames: Iterable[np.ndarray], level: int = BAR_LEVEL,
                     min_fraction: float = MIN_BAR_FRACTION) -> tuple[int, int, int, int]:
    """The picture inside black bars, ``(x0, y0, w, h)`` px, over all ``frames`` of one video (see
    :class:`LetterboxDetector`). Raises ValueError on no frames or frames of different sizes."""
    det = LetterboxDetector(level, min_fraction)
    for f in frames:
        det.add(f)
    return det.crop()


@dataclass(frozen=True)
class FrameMap:
    """How an ingested frame was made from the decoded video frame: the original (upright, after any
    rotation from the container's metadata) is ``original_width`` x ``original_height`` px, cropped to
    ``crop`` = (x0, y0, w, h), then resized by ``scale`` (processed = round(w x scale) x
    round(h x scale)). ``rotation_deg`` records the rotation the decoder applied (0, 90, 180, 270)."""

    original_width: int
    original_height: int
    crop: tuple[int, int, int, int]
    scale: float = 1.0
    rotation_deg: int = 0

    @classmethod
    def identity(cls, width: int, height: int) -> FrameMap:
        return cls(width, height, (0, 0, width, height))

    @property
    def size(self) -> tuple[int, int]:
        """Processed frame (width, height), px."""
        _, _, w, h = self.crop
        return max(1, int(round(w * self.scale))), max(1, int(round(h * self.scale)))

    def to_original(self, uv: FloatArray) -> FloatArray:
        """Points ``(N, 2)`` (or ``(2,)``) px of the processed frame -> px of the original frame."""
        return (np.asarray(uv, dtype=np.float64) + 0.5) / self._factors() - 0.5 + self._offset()

    def to_processed(self, uv: FloatArray) -> FloatArray:
        """Inverse of :meth:`to_original`."""
        return (np.asarray(uv, dtype=np.float64) - self._offset() + 0.5) * self._factors() - 0.5

    def _factors(self) -> FloatArray:
        """(sx, sy): processed px per original px along each axis (the rounded size's exact ratio)."""
        w, h = self.size
        return np.array([w / self.crop[2], h / self.crop[3]], dtype=np.float64)

    def _offset(self) -> FloatArray:
        return np.array(self.crop[:2], dtype=np.float64)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["crop"] = list(self.crop)
        return d

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FrameMap:
        """From :meth:`to_json`'s dict; ValueError on a malformed one."""
        try:
            x0, y0, w, h = (int(v) for v in data["crop"])
            return cls(int(data["original_width"]), int(data["original_height"]), (x0, y0, w, h),
                       float(data.get("scale", 1.0)), int(data.get("rotation_deg", 0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"malformed frame map {data!r}: {exc}") from None
