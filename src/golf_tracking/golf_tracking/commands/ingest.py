"""Turn a video (mp4, avi, ...) into an input bag: bgr8 images, camera info and background plate.

Intrinsics come from --focal (px) or, by default, a 60 degree horizontal field of view guess
(fx = fy = width / (2 tan 30 deg)); the principal point is the image centre. Stamps start at
--t0 seconds and advance by 1/fps (the video's rate, or --fps).

Real footage: the decoder applies the container's rotation metadata (OpenCV's
CAP_PROP_ORIENTATION_AUTO, on by default; the rotation it reports is recorded), black letterbox /
pillarbox bars are found over all frames to be ingested and cropped away (``--letterbox auto``, the
default; ``off`` keeps the full frame), then --scale resizes. ``DIR/frame_map.json`` (next to the bag's
metadata.yaml, :data:`FRAME_MAP_FILE`) records the crop, scale and rotation
(:class:`golf_tracking.core.video.FrameMap`) plus whether the focal was given and the golfer's height
(--golfer-height, m, optional), so results can be mapped back to pixels of the original frame.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.convert import intrinsics_to_msg
from golf_msgs_py.image import array_to_image
from golf_msgs_py.types import CameraIntrinsics
from golf_tracking.bagio import STORAGES, BagError, BagWriter
from golf_tracking.commands.errors import fail
from golf_tracking.core.video import FRAME_MAP_FILE, FrameMap, LetterboxDetector

DEFAULT_HFOV_DEG = 60.0
LETTERBOX_MODES = ("auto", "off")


class IngestError(ValueError):
    """The video, background or options cannot be turned into a bag (message says why)."""


def focal_guess(width: int, hfov_deg: float = DEFAULT_HFOV_DEG) -> float:
    """Focal length in px for a horizontal field of view."""
    return width / (2.0 * math.tan(math.radians(hfov_deg) / 2.0))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("video", type=Path, help="input video file")
    p.add_argument("--out", type=Path, required=True, help="bag directory to create")
    add_video_options(p)
    add_real_video_options(p)


def add_real_video_options(p: argparse.ArgumentParser) -> None:
    """Options for real footage (``ingest(letterbox=..., golfer_height=...)``)."""
    p.add_argument("--letterbox", choices=LETTERBOX_MODES, default="auto",
                   help="crop black letterbox / pillarbox bars: auto (default) or off")
    p.add_argument("--golfer-height", type=float, help="golfer's standing height, m (optional)")


def add_video_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fps", type=float, help="frame rate (default: the video's)")
    p.add_argument("--focal", type=float, help="focal length, px (default: 60 deg HFOV guess)")
    p.add_argument("--background", type=Path, help="clean background plate image")
    p.add_argument("--scale", type=float, default=1.0, help="resize factor in (0, 1] (default 1)")
    p.add_argument("--max-frames", type=int, default=0, help="stop after this many frames")
    p.add_argument("--t0", type=float, default=1.0, help="stamp of the first frame, s (default 1)")
    p.add_argument("--storage", choices=STORAGES, default="mcap", help="bag storage (default mcap)")


def _frames(cap: cv2.VideoCapture, max_frames: int) -> Iterator[np.ndarray]:
    n = 0
    while not (max_frames and n >= max_frames):
        ok, frame = cap.read()
        if not ok or frame is None:
            return
        n += 1
        yield frame


def _open(video: Path) -> cv2.VideoCapture:
    cap = cv2.VideoCapture(str(video))
    cap.set(cv2.CAP_PROP_ORIENTATION_AUTO, 1)  # upright frames, as a player shows them
    return cap


def letterbox_crop(video: Path, max_frames: int = 0) -> tuple[int, int, int, int] | None:
    """The picture inside black bars over the first ``max_frames`` (0 = all) decoded frames of
    ``video``, (x0, y0, w, h) px; None when no frame decodes."""
    det = LetterboxDetector()
    cap = _open(video)
    try:
        fed = False
        for frame in _frames(cap, max_frames) if cap.isOpened() else iter(()):
            det.add(frame)
            fed = True
    except ValueError as exc:
        raise IngestError(f"video {video}: {exc}") from None
    finally:
        cap.release()
    return det.crop() if fed else None


def ingest(video: Path, out: Path, *, fps: float | None = None, focal: float | None = None,
           background: Path | None = None, scale: float = 1.0, max_frames: int = 0,
           t0: float = 1.0, storage: str = "mcap", letterbox: str = "auto",
           golfer_height: float | None = None) -> dict[str, float]:
    """Write the bag and its frame map; returns {frames, fps, width, height, focal, crop_x, crop_y,
    crop_w, crop_h, rotation_deg} (crop in px of the original frame). Raises IngestError / BagError."""
    if letterbox not in LETTERBOX_MODES:
        raise IngestError(f"--letterbox must be one of {LETTERBOX_MODES}, got {letterbox!r}")
    if golfer_height is not None and not 0.5 <= golfer_height <= 2.5:
        raise IngestError(f"--golfer-height must be in [0.5, 2.5] m, got {golfer_height}")
    if not video.is_file():
        raise IngestError(f"video {video} does not exist")
    if not 0 < scale <= 1:
        raise IngestError(f"--scale must be in (0, 1], got {scale}")
    if fps is not None and not (fps > 0 and math.isfinite(fps)):
        raise IngestError(f"--fps must be > 0, got {fps}")
    if focal is not None and not (focal > 0 and math.isfinite(focal)):
        raise IngestError(f"--focal must be > 0 px, got {focal}")
    if max_frames < 0:
        raise IngestError(f"--max-frames must be >= 0 (0 = all frames), got {max_frames}")
    if not (t0 >= 0 and math.isfinite(t0)):
        raise IngestError(f"--t0 must be a stamp >= 0 s, got {t0}")
    crop = letterbox_crop(video, max_frames) if letterbox == "auto" else None
    cap = _open(video)
    try:
        ok, first = cap.read() if cap.isOpened() else (False, None)
        if not ok or first is None:
            raise IngestError(f"cannot read video {video}: not a video file or no decodable frame")
        rate = fps if fps is not None else float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not (rate > 0 and math.isfinite(rate)):
            raise IngestError(f"video {video} reports no frame rate; pass --fps")
        rotation = int(round(cap.get(cv2.CAP_PROP_ORIENTATION_META) or 0.0)) % 360
        oh, ow = first.shape[:2]
        fmap = FrameMap(ow, oh, crop if crop is not None else (0, 0, ow, oh), scale, rotation)
        frame = _resize(_crop(first, fmap), scale)
        assert frame is not None
        h, w = frame.shape[:2]
        f = focal if focal is not None else focal_guess(w)
        cam = CameraIntrinsics(w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0, contract.CAMERA_FRAME)
        plate = _background(background, fmap) if background is not None else None
        t0_ns = int(round(t0 * 1e9))
        n = 0
        with BagWriter(out, storage) as bag:  # type: ignore[arg-type]  # BagWriter checks the storage
            bag.write(contract.CAMERA_INFO.name, intrinsics_to_msg(cam, t0_ns), t0_ns)
            if plate is not None:
                bag.write(contract.BACKGROUND.name,
                          array_to_image(plate, "bgr8", t0_ns, contract.CAMERA_FRAME), t0_ns)
            while frame is not None:
                stamp = t0_ns + int(round(n * 1e9 / rate))
                bag.write(contract.IMAGE.name,
                          array_to_image(frame, "bgr8", stamp, contract.CAMERA_FRAME), stamp)
                n += 1
                if max_frames and n >= max_frames:
                    break
                ok, nxt = cap.read()
                frame = _resize(_crop(nxt, fmap), scale) if ok else None
                if frame is not None and frame.shape[:2] != (h, w):
                    raise IngestError(f"video {video}: frame {n} is {frame.shape[1]}x"
                                      f"{frame.shape[0]}, expected {w}x{h}")
    finally:
        cap.release()
    side = {"frame_map": fmap.to_json(), "focal_px": f, "focal_given": focal is not None,
            "golfer_height_m": golfer_height, "video": str(video)}
    (out / FRAME_MAP_FILE).write_text(json.dumps(side, indent=1) + "\n")
    x0, y0, cw, ch = fmap.crop
    return {"frames": n, "fps": rate, "width": w, "height": h, "focal": f, "crop_x": x0, "crop_y": y0,
            "crop_w": cw, "crop_h": ch, "rotation_deg": rotation}


def _crop(img: np.ndarray | None, fmap: FrameMap) -> np.ndarray | None:
    """The frame map's crop of a decoded frame (None passes through; a frame of another size is left
    whole, for the size check to report)."""
    if img is None or img.shape[:2] != (fmap.original_height, fmap.original_width):
        return img
    x0, y0, w, h = fmap.crop
    if (x0, y0, w, h) == (0, 0, fmap.original_width, fmap.original_height):
        return img
    return img[y0:y0 + h, x0:x0 + w]


def _resize(img: np.ndarray | None, scale: float) -> np.ndarray | None:
    if img is None:
        return None
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if scale == 1.0:
        return np.ascontiguousarray(img)
    h, w = img.shape[:2]
    size = (max(1, int(round(w * scale))), max(1, int(round(h * scale))))
    return cv2.resize(img, size, interpolation=cv2.INTER_AREA)


def _background(path: Path, fmap: FrameMap) -> np.ndarray:
    """The plate (same size as the original frames), cropped and scaled like them."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise IngestError(f"cannot read background image {path}")
    out = _resize(_crop(img, fmap), fmap.scale)
    assert out is not None
    w, h = fmap.size
    if out.shape[:2] != (h, w):
        raise IngestError(f"background {path} is {out.shape[1]}x{out.shape[0]} after scaling, "
                          f"the video is {w}x{h}")
    return out


def run(args: argparse.Namespace) -> int:
    try:
        info = ingest(args.video, args.out, fps=args.fps, focal=args.focal,
                      background=args.background, scale=args.scale, max_frames=args.max_frames,
                      t0=args.t0, storage=args.storage, letterbox=args.letterbox,
                      golfer_height=args.golfer_height)
    except (IngestError, BagError) as exc:
        return fail(str(exc))
    print(f"wrote {args.out}: {info['frames']} frames {info['width']}x{info['height']} at "
          f"{info['fps']:.3f} fps, focal {info['focal']:.1f} px"
          f"{' (guess)' if args.focal is None else ''}")
    if info["crop_x"] or info["crop_y"]:
        print(f"black bars cropped: picture at x {info['crop_x']} y {info['crop_y']}, "
              f"{info['crop_w']}x{info['crop_h']} px of the original frame ({args.out / FRAME_MAP_FILE})")
    return 0
