"""Bounded, seeded fuzz of the message converters and the bag reader: random field values, random
bytes, truncated and damaged files. The only errors allowed are the documented ones (ValueError from a
converter, BagError from the bag reader)."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bagfixtures import make_bag
from geometry_msgs.msg import Pose, PoseArray
from sensor_msgs.msg import CameraInfo, Image, JointState, TimeReference

from golf_msgs_py.convert import (
    msg_to_intrinsics,
    msg_to_joint_angles,
    msg_to_keypoints,
    msg_to_phase,
    msg_to_points3d,
    msg_to_scalars,
)
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_tracking.bagio import BagError, BagReader, cdr_header_stamp
from golf_tracking.inputcheck import check_input

N = 300
_FLOATS = np.array([0.0, -1.0, 1.0, 1e308, -1e-308, np.nan, np.inf, -np.inf, 320.0, 0.5])


def _floats(rng: np.random.Generator, n: int) -> list[float]:
    return [float(v) for v in rng.choice(_FLOATS, size=n)]


def _joint_state(rng: np.random.Generator) -> JointState:
    m = JointState()
    names = ["head", "hands", "club_head", "", "x" * 40, "head"]
    m.name = [str(v) for v in rng.choice(names, size=int(rng.integers(0, 6)))]
    m.position = _floats(rng, int(rng.integers(0, 7)))
    m.velocity = _floats(rng, int(rng.integers(0, 7)))
    m.effort = _floats(rng, int(rng.integers(0, 7)))
    m.header.stamp.sec = int(rng.integers(-5, 5))
    return m


def _camera_info(rng: np.random.Generator) -> CameraInfo:
    m = CameraInfo()
    m.width, m.height = (int(v) for v in rng.integers(0, 3, size=2) * 160)
    m.k = _floats(rng, 9)
    m.p = _floats(rng, 12)
    return m


def _image(rng: np.random.Generator) -> Image:
    m = Image()
    m.encoding = str(rng.choice(["mono8", "bgr8", "rgb8", "16UC1", "yuv422", "32FC1", ""]))
    m.width, m.height = (int(v) for v in rng.integers(0, 6, size=2))
    m.step = int(rng.integers(0, 20))
    m.is_bigendian = bool(rng.integers(0, 2))
    m.data = rng.integers(0, 256, size=int(rng.integers(0, 80)), dtype=np.uint8).tobytes()
    return m


def _pose_array(rng: np.random.Generator) -> PoseArray:
    m = PoseArray()
    for _ in range(int(rng.integers(0, 4))):
        p = Pose()
        p.position.x, p.position.y, p.position.z = _floats(rng, 3)
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = _floats(rng, 4)
        m.poses.append(p)
    return m


def _time_ref(rng: np.random.Generator) -> TimeReference:
    m = TimeReference()
    m.source = str(rng.choice(["address", "top", "", "bogus"]))
    m.time_ref.sec = int(rng.integers(-3, 3))
    return m


CASES: list[tuple[Callable[[np.random.Generator], Any], list[Callable[[Any], Any]]]] = [
    (_joint_state, [msg_to_keypoints, msg_to_scalars, msg_to_joint_angles]),
    (_camera_info, [msg_to_intrinsics]),
    (_image, [image_to_array, bgr_from_image]),
    (_pose_array, [msg_to_points3d]),
    (_time_ref, [msg_to_phase]),
]


@pytest.mark.parametrize("make, convert", CASES, ids=[c[0].__name__ for c in CASES])
def test_converters_raise_only_value_error(make: Callable[[np.random.Generator], Any],
                                           convert: list[Callable[[Any], Any]]) -> None:
    rng = np.random.default_rng(16)
    outcomes = {"ok": 0, "ValueError": 0}
    for _ in range(N):
        msg = make(rng)
        for f in convert:
            try:
                f(msg)
                outcomes["ok"] += 1
            except ValueError:
                outcomes["ValueError"] += 1
    assert sum(outcomes.values()) == N * len(convert) and outcomes["ok"] > 0


def test_header_stamp_of_random_bytes_never_raises() -> None:
    rng = np.random.default_rng(7)
    for n in range(N):
        data = rng.integers(0, 256, size=n % 40, dtype=np.uint8).tobytes()
        out = cdr_header_stamp(data)
        assert out is None if len(data) < 12 else isinstance(out, int)


def _read_all(path: Path) -> int:
    with BagReader(path) as r:
        return sum(1 for _ in r.messages())


def test_damaged_bags_raise_bag_error(tmp_path: Path) -> None:
    good = make_bag(tmp_path / "good", n=6)
    assert _read_all(good) == 8
    mcap = next(good.glob("*.mcap"))
    raw = mcap.read_bytes()
    rng = np.random.default_rng(3)
    cuts = sorted({int(v) for v in rng.integers(0, len(raw), size=12)} | {0, 8, len(raw) - 1})
    for k, cut in enumerate(cuts):
        for kind in ("truncated", "noise", "flipped"):
            bag = tmp_path / f"{kind}{k}"
            shutil.copytree(good, bag)
            f = next(bag.glob("*.mcap"))
            if kind == "truncated":
                f.write_bytes(raw[:cut])
            elif kind == "noise":
                f.write_bytes(rng.integers(0, 256, size=cut, dtype=np.uint8).tobytes())
            else:
                b = bytearray(raw)
                b[cut] ^= 0xFF
                f.write_bytes(bytes(b))
            try:
                _read_all(bag)
                check_input(bag, need_plate=False, need_camera_info=False)
            except BagError:
                pass  # the documented error, naming the bag


def test_damaged_metadata_raises_bag_error(tmp_path: Path) -> None:
    for k, text in enumerate(["", "[[[", "rosbag2_bagfile_information: 3\n", "\x00\xff"]):
        bag = make_bag(tmp_path / f"b{k}", n=1)
        (bag / "metadata.yaml").write_text(text)
        with pytest.raises(BagError):
            _read_all(bag)


def test_random_file_is_not_a_bag(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    for k, suffix in enumerate([".mcap", ".db3", ".txt"]):
        f = tmp_path / f"x{k}{suffix}"
        f.write_bytes(rng.integers(0, 256, size=200, dtype=np.uint8).tobytes())
        with pytest.raises(BagError):
            _read_all(f)
