"""Image <-> numpy: every encoding, padding, endianness and the rejection of malformed messages."""

from typing import Any

import numpy as np
import pytest
from sensor_msgs.msg import Image

from golf_msgs_py.convert import stamp_to_ns
from golf_msgs_py.image import array_to_image, bgr_from_image, image_to_array

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("encoding,shape,dtype", [
    ("mono8", (5, 7), np.uint8), ("bgr8", (4, 6, 3), np.uint8), ("rgb8", (3, 2, 3), np.uint8),
    ("16UC1", (6, 5), np.uint16),
])
def test_round_trip(encoding: str, shape: tuple[int, ...], dtype: type[np.integer[Any]]) -> None:
    arr = RNG.integers(0, np.iinfo(dtype).max, size=shape, dtype=dtype)
    msg = array_to_image(arr, encoding, 1_234_567_890_123, "camera_optical")
    assert (msg.height, msg.width, msg.encoding) == (shape[0], shape[1], encoding)
    assert msg.step * msg.height == len(msg.data)
    assert stamp_to_ns(msg.header.stamp) == 1_234_567_890_123
    back = image_to_array(msg)
    assert back.dtype == dtype and back.shape == shape
    np.testing.assert_array_equal(back, arr)


def _padded(arr: np.ndarray, encoding: str, pad: int, bigendian: bool = False) -> Image:
    h, w = arr.shape[:2]
    raw = arr.astype(arr.dtype.newbyteorder(">" if bigendian else "<")).tobytes()
    row = len(raw) // h
    data = b"".join(raw[i * row:(i + 1) * row] + b"\xee" * pad for i in range(h))
    return Image(height=h, width=w, encoding=encoding, is_bigendian=bigendian, step=row + pad,
                 data=data)


def test_step_padding_is_stripped() -> None:
    arr = RNG.integers(0, 255, size=(4, 5, 3), dtype=np.uint8)
    np.testing.assert_array_equal(image_to_array(_padded(arr, "bgr8", 3)), arr)


@pytest.mark.parametrize("bigendian", [False, True])
def test_16bit_endianness(bigendian: bool) -> None:
    arr = np.array([[1, 256, 65535], [4660, 0, 43981]], dtype=np.uint16)
    out = image_to_array(_padded(arr, "16UC1", 2, bigendian))
    assert out.dtype == np.dtype(np.uint16)  # native order whatever the wire order
    np.testing.assert_array_equal(out, arr)


def test_result_does_not_alias_message() -> None:
    arr = np.zeros((2, 2), np.uint8)
    msg = array_to_image(arr, "mono8", 0, "")
    out = image_to_array(msg)
    out[0, 0] = 9
    assert msg.data[0] == 0


def test_bgr_from_rgb_and_mono() -> None:
    rgb = RNG.integers(0, 255, size=(3, 4, 3), dtype=np.uint8)
    np.testing.assert_array_equal(bgr_from_image(array_to_image(rgb, "rgb8", 0, "")), rgb[:, :, ::-1])
    mono = RNG.integers(0, 255, size=(3, 4), dtype=np.uint8)
    bgr = bgr_from_image(array_to_image(mono, "mono8", 0, ""))
    assert bgr.shape == (3, 4, 3) and all((bgr[:, :, c] == mono).all() for c in range(3))
    with pytest.raises(ValueError, match="16UC1"):
        bgr_from_image(array_to_image(np.zeros((2, 2), np.uint16), "16UC1", 0, ""))


def test_rejects_unknown_encoding() -> None:
    msg = Image(height=1, width=1, encoding="yuv422", step=2, data=b"\x00\x00")
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422'"):
        image_to_array(msg)
    with pytest.raises(ValueError, match="unsupported image encoding 'bayer'"):
        array_to_image(np.zeros((2, 2), np.uint8), "bayer", 0, "")


def test_rejects_size_mismatch() -> None:
    msg = Image(height=2, width=2, encoding="mono8", step=2, data=b"\x00" * 5)
    with pytest.raises(ValueError, match=r"5 bytes but step \* height = 2 \* 2 = 4"):
        image_to_array(msg)


def test_rejects_short_step() -> None:
    msg = Image(height=2, width=4, encoding="bgr8", step=8, data=b"\x00" * 16)
    with pytest.raises(ValueError, match="step 8 is shorter"):
        image_to_array(msg)


def test_rejects_wrong_array() -> None:
    with pytest.raises(ValueError, match=r"shape \(H, W, 3\)"):
        array_to_image(np.zeros((2, 2), np.uint8), "bgr8", 0, "")
    with pytest.raises(ValueError, match="dtype uint16"):
        array_to_image(np.zeros((2, 2), np.uint8), "16UC1", 0, "")


def test_empty_image() -> None:
    out = image_to_array(Image(height=0, width=0, encoding="bgr8", step=0, data=b""))
    assert out.shape == (0, 0, 3)
