"""Frames as the WSL tracker reads them: grey conversion and the level regions of interest.

Images: ``(H, W)`` grey or ``(H, W, 3)`` BGR, uint8 or float; pixel ``(row, col)``, points
``(x, y) = (col, row)`` full-resolution px, origin at the centre of the top-left pixel.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import FloatArray

__all__ = ["Frame", "crop_regions", "crop_source", "to_gray"]

#: A frame the tracker crops from: uint8 grey or BGR as given, or float32 grey.
Frame = npt.NDArray[np.uint8] | npt.NDArray[np.float32]


def to_gray(image: npt.NDArray[np.generic]) -> npt.NDArray[np.float32]:
    """``(H, W)`` float32 grey image from grey or BGR, uint8/uint16/float input."""
    if image.ndim == 3 and image.shape[2] == 3:
        img: npt.NDArray[np.uint8] | npt.NDArray[np.float32] = (
            image.astype(np.uint8, copy=False) if image.dtype == np.uint8
            else image.astype(np.float32, copy=False))
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32, copy=False)
    if image.ndim == 2:
        return image.astype(np.float32, copy=False)
    raise ValueError(f"image must be (H, W) grey or (H, W, 3) BGR, got shape {image.shape}")


def crop_source(image: npt.NDArray[np.generic]) -> Frame:
    """The frame the tracker crops its regions from: uint8 grey or BGR as given (each crop is
    converted to grey on its own, the same pixels as :func:`to_gray` of the whole frame at a fraction
    of the cost), anything else as :func:`to_gray`."""
    if image.dtype == np.uint8 and (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        return image.astype(np.uint8, copy=False)
    return to_gray(image)


def crop_regions(src: Frame, level: int, centers: FloatArray, side: int
                 ) -> tuple[npt.NDArray[np.float32], FloatArray]:
    """Grey ROIs ``(K, side, side)`` float32 of pyramid level ``level`` (``2**level`` full-res px per
    level px) centred near ``centers`` (K, 2) px in ``src`` (a frame as returned by
    :func:`crop_source`) and their origins (K, 2), full-res px of ROI pixel (0, 0). Parts off the
    frame replicate its border; a region wholly outside raises ValueError."""
    full = side * (2**level)
    origin = np.round(centers) - full // 2
    crops = np.empty((len(centers), side, side), np.float32)
    h, w = src.shape[:2]
    for i, o in enumerate(origin):
        x0, y0 = int(o[0]), int(o[1])
        xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + full, w), min(y0 + full, h)
        if xa >= xb or ya >= yb:
            raise ValueError(f"region at {o.tolist()} lies outside the {w}x{h} frame")
        crop: npt.NDArray[np.generic] = src[ya:yb, xa:xb]
        if crop.ndim == 3:
            crop = cv2.cvtColor(src[ya:yb, xa:xb], cv2.COLOR_BGR2GRAY)
        if (xb - xa, yb - ya) != (full, full):  # off the frame: replicate its border
            crop = cv2.copyMakeBorder(crop.astype(src.dtype, copy=False), ya - y0, y0 + full - yb,
                                      xa - x0, x0 + full - xb, cv2.BORDER_REPLICATE)
        level_crop = crop.astype(np.float32, copy=False)
        for _ in range(level):
            level_crop = np.asarray(cv2.pyrDown(level_crop), np.float32)
        crops[i] = level_crop
    return crops, origin
