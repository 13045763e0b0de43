"""Message types by ``pkg/msg/Name`` for both sides: the rosbags typestore (bag files) and rclpy
classes (live topics). Every contract type is present in both (checked by :func:`check_contract`)."""

from __future__ import annotations

import importlib
from functools import cache
from typing import Any

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from golf_msgs_py.contract import ALL_TOPICS

STORE = Stores.ROS2_JAZZY


@cache
def typestore() -> Typestore:
    """The shared rosbags typestore (ROS 2 Jazzy definitions)."""
    return get_typestore(STORE)


def _split(msgtype: str) -> tuple[str, str]:
    parts = msgtype.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise ValueError(f"message type must look like 'pkg/msg/Name', got {msgtype!r}")
    return parts[0], parts[2]


@cache
def msg_class(msgtype: str) -> Any:
    """rclpy message class for ``pkg/msg/Name`` (imports ``pkg.msg``); ValueError naming the type if
    it cannot be found."""
    pkg, name = _split(msgtype)
    try:
        module = importlib.import_module(f"{pkg}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {msgtype!r} is not available to rclpy ({exc})") from None


def msgtype_of(msg: Any) -> str:
    """``pkg/msg/Name`` of an rclpy message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


def check_contract() -> None:
    """Raise ValueError naming any contract type missing from the typestore or from rclpy."""
    store = typestore()
    missing = [t.msgtype for t in ALL_TOPICS if t.msgtype not in store.fielddefs]
    if missing:
        raise ValueError(f"contract types missing from the rosbags {STORE.name} typestore: {missing}")
    for t in ALL_TOPICS:
        msg_class(t.msgtype)
