"""sensor_msgs/Image <-> numpy without cv_bridge.

Supported encodings: ``mono8`` (H, W) uint8, ``bgr8`` / ``rgb8`` (H, W, 3) uint8, ``16UC1`` (H, W)
uint16. Row padding (``step`` > width * pixel size) is stripped on read; ``is_bigendian`` is honoured
for 16-bit data. Anything else (unknown encoding, a data size that is not ``step * height``, a step
shorter than a row) raises ValueError naming what was wrong.
"""

from __future__ import annotations

import sys

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import Image

from golf_msgs_py.convert import ns_to_stamp

# encoding -> (channels, dtype)
ENCODINGS: dict[str, tuple[int, np.dtype]] = {
    "mono8": (1, np.dtype(np.uint8)),
    "bgr8": (3, np.dtype(np.uint8)),
    "rgb8": (3, np.dtype(np.uint8)),
    "16UC1": (1, np.dtype(np.uint16)),
}
_HOST_BIGENDIAN = sys.byteorder == "big"


def _layout(encoding: str) -> tuple[int, np.dtype]:
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(
            f"unsupported image encoding {encoding!r}; supported: {', '.join(ENCODINGS)}"
        ) from None


def image_to_array(msg: Image) -> NDArray[np.generic]:
    """Pixels of ``msg`` as a new C-contiguous array in the message's own channel order.

    mono8 -> (H, W) uint8; bgr8/rgb8 -> (H, W, 3) uint8; 16UC1 -> (H, W) uint16 (native byte order).
    """
    channels, dtype = _layout(msg.encoding)
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    row = w * channels * dtype.itemsize
    if step < row:
        raise ValueError(
            f"image step {step} is shorter than one {msg.encoding} row of width {w} ({row} bytes)")
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if data.size != step * h:
        raise ValueError(
            f"image data has {data.size} bytes but step * height = {step} * {h} = {step * h} "
            f"({msg.encoding} {w}x{h})")
    if h == 0 or w == 0:
        shape = (h, w, channels) if channels > 1 else (h, w)
        return np.zeros(shape, dtype=dtype)
    rows = data.reshape(h, step)[:, :row].copy()  # copy: never alias the message buffer
    shape = (h, w, channels) if channels > 1 else (h, w)
    if dtype.itemsize == 1:
        return rows.reshape(shape)
    wire = dtype.newbyteorder(">" if msg.is_bigendian else "<")
    return rows.view(wire).reshape(shape).astype(dtype, copy=False)


def bgr_from_image(msg: Image) -> NDArray[np.uint8]:
    """(H, W, 3) uint8 BGR pixels of a bgr8, rgb8 or mono8 image; ValueError for other encodings."""
    if msg.encoding not in ("bgr8", "rgb8", "mono8"):
        raise ValueError(f"cannot convert {msg.encoding!r} image to BGR (need bgr8, rgb8 or mono8)")
    arr = image_to_array(msg)
    if msg.encoding == "bgr8":
        return arr  # type: ignore[return-value]  # bgr8 pixels are uint8 (image_to_array)
    if msg.encoding == "rgb8":
        return np.ascontiguousarray(arr[:, :, ::-1])
    return np.repeat(arr[:, :, None], 3, axis=2)


def array_to_image(arr: NDArray[np.generic], encoding: str, stamp_ns: int, frame_id: str) -> Image:
    """Image message holding ``arr`` (no padding, host byte order) with the given header.

    ``arr`` must match the encoding: (H, W) uint8 for mono8, (H, W, 3) uint8 for bgr8/rgb8 (channels
    already in that order), (H, W) uint16 for 16UC1.
    """
    channels, dtype = _layout(encoding)
    a = np.asarray(arr)
    want_ndim = 3 if channels > 1 else 2
    if a.ndim != want_ndim or (channels > 1 and a.shape[2] != channels):
        want = "(H, W, 3)" if channels > 1 else "(H, W)"
        raise ValueError(f"{encoding} image needs an array of shape {want}, got {a.shape}")
    if a.dtype != dtype:
        raise ValueError(f"{encoding} image needs dtype {dtype}, got {a.dtype}")
    msg = Image()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = _HOST_BIGENDIAN if dtype.itemsize > 1 else False
    msg.step = int(a.shape[1] * channels * dtype.itemsize)
    msg.data = np.ascontiguousarray(a).tobytes()
    return msg
