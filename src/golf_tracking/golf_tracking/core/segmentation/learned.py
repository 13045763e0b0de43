"""Person segmentation learned from data (MediaPipe selfie segmentation on OpenCV DNN), for videos
without a background plate, and the rule that fuses it with a plate mask.

Images are ``(H, W, 3) uint8`` BGR (or ``(H, W) uint8`` mono); probability maps ``(H, W) float64`` in
[0, 1] at image size; masks ``(H, W) uint8`` with 255 = foreground; boxes ``(x0, y0, x1, y1)`` float
pixels of the image (x right, y down, half-open).

Per frame, :class:`PersonSegmenter`:

1. *Find the person* (first frame, or when the person was lost): one pass of the model over the whole
   frame, squeezed to the model input without letterboxing (the landscape model, 256 x 144, when the
   frame is at least :data:`LANDSCAPE_ASPECT` times wider than high, else the square one, 256 x 256).
   The person is the connected component of ``p > threshold`` with the largest probability mass times
   its elongation (height / width, clipped to [0.5, 3]): a standing person is taller than wide, which
   tells the golfer from trees or bushes the model also half believes in.
2. *Segment in a square crop* around the person's box grown by ``crop_scale`` (the previous frame's
   box once tracking): the model sees the golfer at its full input resolution, which is what makes
   arms and legs come out (on the 320 x 240 example bags the median IoU against the true silhouette
   goes from 0.50-0.81 for the full frame to 0.85-0.91 for the crop). Outside the crop the
   probability is 0, so distractors away from the golfer vanish. When the person's component touches
   a crop edge inside the image the crop is grown and segmented once more.
3. *Binary mask*: ``p > threshold`` (:data:`DEFAULT_THRESHOLD`, 0.6: the model's boundary is a few
   pixels wider than the person, and 0.6 gave the best IoU on the example bags, 0.5 and 0.7 within
   0.01), keeping the person's component and those within ``attach_px`` of it.

The model knows people, not golf clubs: the shaft is thin, blurred and absent from its training data.
With a plate, :func:`fuse` adds it back from the plate mask (``benchmarks/bench_learned.py``, median IoU
on the example bags' renders: learned alone 0.911 / 0.854 / 0.899, plate alone 0.948 / 0.911 / 0.926,
fused 0.945 / 0.898 / 0.933 for face-on / down the line / small golfer). Without one, a motion cue
(pixels that differ from both previous frames, attached to the person) was tried and lowered the
median IoU on the example bags by about 0.02 (the body's own moving edges outweigh the shaft), so the
shaft is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from golf_tracking.core.arrays import FloatArray, UInt8Array
from golf_tracking.core.config import setting
from golf_tracking.core.paths import data_path

__all__ = [
    "DEFAULT_THRESHOLD",
    "FUSE_FILL",
    "LANDSCAPE_ASPECT",
    "SEGMENTATION_MODELS",
    "PersonSegmenter",
    "SegmentationResult",
    "SegmenterConfig",
    "SquareCrop",
    "fuse",
    "load_tflite",
    "mask_box",
    "model_input",
]

#: Shipped model files (golf_tracking/data/models/) by layout, with their input size (width, height).
SEGMENTATION_MODELS: dict[str, tuple[str, tuple[int, int]]] = {
    "square": ("selfie_segmentation.tflite", (256, 256)),
    "landscape": ("selfie_segmentation_landscape.tflite", (256, 144)),
}
#: A frame at least this many times wider than high is fed to the landscape model (halfway between
#: the square model's 1 and the landscape model's 16 / 9).
LANDSCAPE_ASPECT = 1.4
#: Person probability above which a pixel is foreground.
DEFAULT_THRESHOLD = 0.6
#: Person probability above which :func:`fuse` adds a pixel the plate mask missed.
FUSE_FILL = 0.95


def load_tflite(filename: str) -> cv2.dnn.Net:
    """A shipped TFLite model (golf_tracking/data/models/``filename``) on OpenCV DNN, one thread.

    OpenCV's thread count is process-wide: this sets it to 1, the budget of a node on a small machine.
    Raises FileNotFoundError when the file is not installed."""
    path = data_path("models", filename)
    if not Path(path).is_file():
        raise FileNotFoundError(f"model {path} is not installed")
    cv2.setNumThreads(1)
    net = cv2.dnn.readNetFromTFLite(str(path))
    return net


def model_input(bgr: UInt8Array, size: tuple[int, int]) -> np.ndarray:
    """(1, 3, h, w) float32 RGB in [0, 1] of an image squeezed to ``size`` = (w, h)."""
    img = bgr if bgr.ndim == 3 else cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
    shrink = img.shape[1] > size[0] or img.shape[0] > size[1]
    small = cv2.resize(img, size, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    rgb = cv2.cvtColor(small, cv2.COLOR_BGR2RGB).astype(np.float32) * np.float32(1.0 / 255.0)
    return np.ascontiguousarray(rgb.transpose(2, 0, 1)[None])


@dataclass(frozen=True)
class SquareCrop:
    """A square window of an image: top-left corner (x0, y0) and side, px of the image (may extend
    past the image border, which reads as black)."""

    x0: int
    y0: int
    side: int

    @classmethod
    def around(cls, box: tuple[float, float, float, float], scale: float, min_side: int = 16) -> SquareCrop:
        """The square centred on ``box`` with side ``scale`` x its longer edge (at least ``min_side``)."""
        x0, y0, x1, y1 = box
        side = max(min_side, int(math.ceil(max(x1 - x0, y1 - y0) * scale)))
        cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        return cls(int(round(cx - side / 2.0)), int(round(cy - side / 2.0)), side)

    def extract(self, img: np.ndarray) -> np.ndarray:
        """The window of ``img`` ((H, W) or (H, W, C)), ``(side, side[, C])``, black outside the image."""
        h, w = img.shape[:2]
        out = np.zeros((self.side, self.side) + img.shape[2:], dtype=img.dtype)
        sx0, sy0 = max(0, self.x0), max(0, self.y0)
        sx1, sy1 = min(w, self.x0 + self.side), min(h, self.y0 + self.side)
        if sx1 > sx0 and sy1 > sy0:
            out[sy0 - self.y0:sy1 - self.y0, sx0 - self.x0:sx1 - self.x0] = img[sy0:sy1, sx0:sx1]
        return out

    def window(self, shape: tuple[int, int]) -> tuple[int, int, int, int] | None:
        """The part of the crop inside an image of ``shape`` = (H, W): (x0, y0, x1, y1) image px,
        half-open; None when the crop lies wholly outside."""
        h, w = shape
        sx0, sy0 = max(0, self.x0), max(0, self.y0)
        sx1, sy1 = min(w, self.x0 + self.side), min(h, self.y0 + self.side)
        return (sx0, sy0, sx1, sy1) if sx1 > sx0 and sy1 > sy0 else None

    def paste(self, patch: FloatArray, shape: tuple[int, int]) -> FloatArray:
        """``patch`` (any square size, resized to ``side``) placed in a zero ``shape`` = (H, W) map."""
        out = np.zeros(shape, dtype=np.float64)
        win = self.window(shape)
        if win is not None:
            sx0, sy0, sx1, sy1 = win
            big = cv2.resize(patch, (self.side, self.side), interpolation=cv2.INTER_LINEAR)
            out[sy0:sy1, sx0:sx1] = big[sy0 - self.y0:sy1 - self.y0, sx0 - self.x0:sx1 - self.x0]
        return out

    def to_image(self, uv: FloatArray, size: float) -> FloatArray:
        """Points ``(N, 2)`` of a ``size`` x ``size`` model input made from this crop, in its pixels with
        the origin at the input's top-left corner (MediaPipe's convention) -> image px with pixel
        centres at integer coordinates (the camera model's convention)."""
        return (np.asarray(uv, dtype=np.float64) * (self.side / size)
                + np.array([self.x0, self.y0], dtype=np.float64) - 0.5)


def mask_box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Bounding box (x0, y0, x1, y1) px (half-open) of the nonzero pixels of ``mask``; None if empty."""
    rows = np.flatnonzero(np.any(mask, axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(np.any(mask, axis=0))
    return float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)


@dataclass(frozen=True)
class SegmenterConfig:
    """Parameters of :class:`PersonSegmenter` (pixels of the processed image)."""

    threshold: float = setting(DEFAULT_THRESHOLD, "Person probability above which a pixel is foreground",
                               lo=0.05, hi=0.95, read_only=False)
    crop_scale: float = setting(1.2, "Side of the segmentation crop / longer edge of the person's box",
                                lo=1.0, hi=4.0, read_only=False)
    attach_px: int = setting(6, "Mask components within this distance of the person's are kept, px",
                             lo=0, hi=200, read_only=False)
    min_area_fraction: float = setting(0.002, "Smallest person component, fraction of the frame area",
                                       lo=0.0, hi=0.5, read_only=False)
    max_regrow: int = 1  # extra crop passes when the person touches the crop border


@dataclass(frozen=True)
class SegmentationResult:
    """One frame: ``prob`` (H, W) float64 in [0, 1]; ``mask`` (H, W) uint8 255 = person; ``box`` of the
    person's component (image px) or None when nobody was found; ``confidence`` = mean probability
    inside the mask (0 when empty); ``found`` = True when this frame re-found the person from the full
    frame (first frame or after a loss)."""

    prob: FloatArray
    mask: UInt8Array
    box: tuple[float, float, float, float] | None
    confidence: float
    found: bool


class PersonSegmenter:
    """Stateful per-video person segmentation (see the module docstring); ``reset()`` forgets the
    person. ``segment(frame)`` returns a :class:`SegmentationResult`; ``probability(frame)`` a full-frame
    probability map without cropping or tracking."""

    def __init__(self, config: SegmenterConfig | None = None) -> None:
        self.config = config or SegmenterConfig()
        self._nets = {k: load_tflite(f) for k, (f, _) in SEGMENTATION_MODELS.items()}
        self._box: tuple[float, float, float, float] | None = None

    def reset(self) -> None:
        self._box = None

    def _run(self, layout: str, img: np.ndarray) -> FloatArray:
        """Model output for ``img`` squeezed to the model input, ``(h, w) float64`` at model size."""
        net = self._nets[layout]
        net.setInput(model_input(img, SEGMENTATION_MODELS[layout][1]))
        return np.asarray(net.forward()[0, 0], dtype=np.float64)

    def probability(self, frame: np.ndarray) -> FloatArray:
        """Person probability of the whole frame, ``(H, W) float64`` (model chosen by aspect)."""
        h, w = frame.shape[:2]
        layout = "landscape" if w >= LANDSCAPE_ASPECT * h else "square"
        out = cv2.resize(self._run(layout, frame), (w, h), interpolation=cv2.INTER_LINEAR)
        return np.clip(out, 0.0, 1.0)

    def _person(self, prob: FloatArray, near: tuple[float, float, float, float] | None, frame_area: int
                ) -> tuple[UInt8Array, tuple[float, float, float, float] | None]:
        """Mask of the person's component (and the ones attached to it) and its box, px of ``prob``;
        the person is the component overlapping ``near`` most when given, else the best-scoring one;
        components smaller than ``min_area_fraction`` of ``frame_area`` (px) are not candidates."""
        cfg = self.config
        binary = (prob > cfg.threshold).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        if n <= 1:
            return np.zeros(prob.shape, np.uint8), None
        area = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
        mass = np.bincount(labels.ravel(), weights=prob.ravel(), minlength=n)[1:]
        if near is not None:
            x0, y0, x1, y1 = (int(v) for v in near)
            inside = labels[max(0, y0):max(0, y1), max(0, x0):max(0, x1)].ravel()
            score = np.bincount(inside, minlength=n)[1:].astype(np.float64)
        else:
            elong = np.clip(stats[1:, cv2.CC_STAT_HEIGHT] / np.maximum(stats[1:, cv2.CC_STAT_WIDTH], 1),
                            0.5, 3.0)
            score = mass * elong
        score[area < cfg.min_area_fraction * frame_area] = 0.0
        if not np.any(score > 0):
            return np.zeros(prob.shape, np.uint8), None
        main = (labels == 1 + int(np.argmax(score))).astype(np.uint8)
        if cfg.attach_px > 0:
            k = 2 * cfg.attach_px + 1
            near_main = cv2.dilate(main, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
            keep = np.zeros(n, bool)
            keep[np.unique(labels[(near_main > 0) & (binary > 0)])] = True
            keep[0] = False
            out = keep[labels]
        else:
            out = main > 0
        return (out * np.uint8(255)).astype(np.uint8), mask_box(main)

    def segment(self, frame: np.ndarray) -> SegmentationResult:
        """Segment one frame, using and updating the tracked person box."""
        cfg = self.config
        h, w = frame.shape[:2]
        found = self._box is None
        box = self._box
        if box is None:
            _, box = self._person(self.probability(frame), None, h * w)
        if box is None:
            return SegmentationResult(np.zeros((h, w)), np.zeros((h, w), np.uint8), None, 0.0, True)
        scale = cfg.crop_scale
        for attempt in range(cfg.max_regrow + 1):
            crop = SquareCrop.around(box, scale)
            prob, mask, new_box = self._segment_crop(frame, crop, box)
            if new_box is None or attempt == cfg.max_regrow or not _touches(new_box, crop, (h, w)):
                break
            box, scale = new_box, scale * 1.5
        self._box = new_box
        conf = float(prob[mask > 0].mean()) if new_box is not None else 0.0
        return SegmentationResult(prob, mask, new_box, conf, found)

    def _segment_crop(self, frame: np.ndarray, crop: SquareCrop, near: tuple[float, float, float, float]
                      ) -> tuple[FloatArray, UInt8Array, tuple[float, float, float, float] | None]:
        """Probability, person mask and box of the frame from the model run on ``crop`` (the
        component search runs on the crop's window only: everything outside is 0)."""
        h, w = frame.shape[:2]
        prob = np.clip(crop.paste(self._run("square", crop.extract(frame)), (h, w)), 0.0, 1.0)
        mask = np.zeros((h, w), np.uint8)
        win = crop.window((h, w))
        if win is None:
            return prob, mask, None
        x0, y0, x1, y1 = win
        local = (near[0] - x0, near[1] - y0, near[2] - x0, near[3] - y0)
        mask[y0:y1, x0:x1], box = self._person(prob[y0:y1, x0:x1], local, h * w)
        if box is None:
            return prob, mask, None
        return prob, mask, (box[0] + x0, box[1] + y0, box[2] + x0, box[3] + y0)


def _touches(box: tuple[float, float, float, float], crop: SquareCrop, shape: tuple[int, int]) -> bool:
    """True when ``box`` reaches a crop edge that lies inside the image (so the person may go on)."""
    h, w = shape
    x0, y0, x1, y1 = box
    return ((x0 <= crop.x0 + 1 and crop.x0 > 0) or (y0 <= crop.y0 + 1 and crop.y0 > 0)
            or (x1 >= crop.x0 + crop.side - 1 and crop.x0 + crop.side < w)
            or (y1 >= crop.y0 + crop.side - 1 and crop.y0 + crop.side < h))


def fuse(plate_mask: np.ndarray, learned_prob: FloatArray, threshold: float = DEFAULT_THRESHOLD,
         fill: float = FUSE_FILL) -> UInt8Array:
    """Foreground from a plate mask ``(H, W)`` (nonzero = differs from the plate) and a person
    probability ``(H, W)`` in [0, 1]; ``(H, W) uint8`` 255 = foreground.

    Rule: a connected component of the plate mask is kept whole when some of its pixels have person
    probability above ``threshold`` (it touches the person: the golfer with the club shaft, which the
    model does not see, hanging from the hands) and dropped otherwise (walkers, flags, shadows away
    from the golfer); pixels with probability above ``fill`` are added (holes where the golfer matches
    the plate's colour; a high bar, as the model's boundary is blurrier than the plate's).
    """
    plate = (np.asarray(plate_mask) > 0).astype(np.uint8)
    prob = np.asarray(learned_prob, dtype=np.float64)
    if plate.shape != prob.shape:
        raise ValueError(f"plate mask {plate.shape} and probability {prob.shape} differ in shape")
    n, labels = cv2.connectedComponents(plate, connectivity=8)
    keep = np.zeros(n, bool)
    keep[np.unique(labels[(prob > threshold) & (plate > 0)])] = True
    keep[0] = False
    return ((keep[labels] | (prob > fill)) * np.uint8(255)).astype(np.uint8)
