"""``DIR/overlay.mp4``: the input video with the run's skeleton, club and phase labels, at the input rate.

Browsers play H.264 in MP4 and VP8/VP9 in WebM. OpenCV's bundled FFmpeg writes H.264 ('avc1') only where
an H.264 encoder exists; the opencv-python-headless wheel pinned here has none (its only H.264 encoder is
the V4L2 hardware one, absent on ordinary machines), so the writer falls back in this order:

1. ``overlay.mp4``, H.264 ('avc1') -- when the local OpenCV can encode it;
2. ``overlay.webm``, VP8 ('VP80') -- what the pinned wheel writes: plays in Chrome, Firefox, Edge and
   Safari >= 14.1 (VP9 is also available but about ten times slower to encode);
3. ``overlay.mp4``, MPEG-4 part 2 ('mp4v') -- plays in VLC / ffplay, not in most browsers.

The same pass over the images keeps the frames the report needs (raw and annotated), so the input bag
is read once.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from golf_tracking.core.arrays import UInt8Array
from golf_tracking.report.draw import draw_estimates
from golf_tracking.report.run import RunView, iter_images

#: (fourcc, file name, what it is), in the order tried.
CODECS: tuple[tuple[str, str, str], ...] = (
    ("avc1", "overlay.mp4", "H.264 in MP4"),
    ("VP80", "overlay.webm", "VP8 in WebM"),
    ("mp4v", "overlay.mp4", "MPEG-4 part 2 in MP4 (not playable in most browsers)"),
)


@dataclass
class Overlay:
    """What :func:`write_overlay` wrote: ``path`` (None when nothing was written), ``codec`` (a
    :data:`CODECS` description), ``frames`` written, and ``kept`` {frame: (raw, annotated)} BGR images."""

    path: Path | None
    codec: str
    frames: int
    kept: dict[int, tuple[UInt8Array, UInt8Array]] = field(default_factory=dict)


def _open(out_dir: Path, fps: float, size: tuple[int, int]) -> tuple[cv2.VideoWriter, Path, str] | None:
    # FFmpeg reads its log level when OpenCV first loads it: keep the expected failed probes quiet.
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # failed probes are expected
    try:
        for fourcc, name, what in CODECS:
            path = out_dir / name
            w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), fps, size)
            if w.isOpened():
                return w, path, what
            w.release()
            path.unlink(missing_ok=True)
    finally:
        cv2.utils.logging.setLogLevel(level)
    return None


def write_overlay(view: RunView, bag: Path | None, out_dir: Path, keep: tuple[int, ...] = (),
                  video: bool = True) -> Overlay:
    """Annotate every frame of ``bag`` that belongs to the run, write the video into ``out_dir`` (when
    ``video``) and keep the frames listed in ``keep``. Without an image bag nothing is written."""
    result = Overlay(None, "", 0)
    if video:  # a video of an earlier run must not survive next to a new report
        for stale in {name for _, name, _ in CODECS}:
            (out_dir / stale).unlink(missing_ok=True)
    if bag is None:
        return result
    writer: cv2.VideoWriter | None = None
    wanted = set(keep)
    try:
        for i, img in iter_images(view, bag):
            drawn = draw_estimates(view, i, img)
            if i in wanted:
                result.kept[i] = (img, drawn)
            if not video:
                if len(result.kept) == len(wanted):
                    break
                continue
            if writer is None:
                opened = _open(out_dir, view.fps if view.fps > 0 else 30.0, (img.shape[1], img.shape[0]))
                if opened is None:
                    video = False
                    continue
                writer, result.path, result.codec = opened
            writer.write(np.ascontiguousarray(drawn))
            result.frames += 1
    finally:
        if writer is not None:
            writer.release()
    return result
