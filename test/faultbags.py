"""Faulty input bags for the fault-injection tests: a short cut of a bundled bag with one fault class
injected (bad encoding, wrong size, bad intrinsics, no plate, out-of-order or duplicate stamps)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from golf_msgs_py import contract
from golf_msgs_py.typestore import msg_class
from golf_tracking.bagio import BagReader, BagWriter

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "bags" / "small_golfer"

#: (topic, message, index among that topic's messages) -> message or None (dropped)
Edit = Callable[[str, Any, int], Any]


def derive(dst: Path, edit: Edit | None = None, src: Path = SMALL, frames: int = 12) -> Path:
    """Copy the inputs (no ground truth) of the first ``frames`` images of ``src`` to ``dst``,
    passing every message through ``edit``; bag times are kept (a changed header stamp is not)."""
    seen: dict[str, int] = {}
    with BagReader(src) as r, BagWriter(dst) as w:
        topics = [t.name for t in contract.INPUT_TOPICS if t.name in r.topics()]
        types = r.topics()
        for topic, msgtype, stamp, data in r.messages(topics):
            k = seen.get(topic, 0)
            seen[topic] = k + 1
            if topic == contract.IMAGE.name and k >= frames:
                continue
            msg = deserialize_message(data, msg_class(types[topic][0]))
            if edit is not None:
                msg = edit(topic, msg, k)
            if msg is None:
                continue
            w.write_raw(topic, msgtype, serialize_message(msg), stamp)
    return dst


def encoding(enc: str, first_bad: int = 4) -> Edit:
    """Images from ``first_bad`` on in ``enc`` (yuv422: 2 bytes a pixel, 16UC1: 2 bytes a pixel)."""
    def edit(topic: str, msg: Any, k: int) -> Any:
        if topic == contract.IMAGE.name and k >= first_bad:
            msg.encoding = enc
            msg.step = 2 * msg.width
            msg.data = np.zeros(msg.height * msg.step, np.uint8).tobytes()
        return msg
    return edit


def shrink_images(first_bad: int = 4) -> Edit:
    """Images from ``first_bad`` on half as wide as the plate and camera_info."""
    def edit(topic: str, msg: Any, k: int) -> Any:
        if topic == contract.IMAGE.name and k >= first_bad:
            w = msg.width // 2
            rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)
            msg.data = np.ascontiguousarray(rows[:, : w * 3]).tobytes()
            msg.width, msg.step = w, w * 3
        return msg
    return edit


def focal(value: float) -> Edit:
    """camera_info with fx = fy = ``value`` (0 or NaN: unusable)."""
    def edit(topic: str, msg: Any, k: int) -> Any:
        if topic == contract.CAMERA_INFO.name:
            k_ = list(msg.k)
            k_[0] = k_[4] = value
            msg.k = k_
            p = list(msg.p)
            p[0] = p[5] = value
            msg.p = p
        return msg
    return edit


def no_topic(name: str) -> Edit:
    """Drop every message of ``name`` (e.g. the background plate)."""
    return lambda topic, msg, k: None if topic == name else msg


def swap_stamps(i: int, j: int, src: Path = SMALL) -> Edit:
    """Images ``i`` and ``j`` exchange their header stamps (out-of-order stamps)."""
    cls = msg_class(contract.IMAGE.msgtype)
    with BagReader(src) as r:
        orig = [deserialize_message(d, cls).header.stamp for _, _, _, d in r.messages([contract.IMAGE.name])]

    def edit(topic: str, msg: Any, k: int) -> Any:
        if topic == contract.IMAGE.name and k in (i, j):
            msg.header.stamp = orig[j if k == i else i]
        return msg
    return edit


def duplicate_stamp(i: int) -> Edit:
    """Image ``i`` carries the header stamp of image ``i - 1``."""
    prev: dict[str, Any] = {}

    def edit(topic: str, msg: Any, k: int) -> Any:
        if topic == contract.IMAGE.name:
            if k == i:
                msg.header.stamp = prev["stamp"]
            prev["stamp"] = msg.header.stamp
        return msg
    return edit

