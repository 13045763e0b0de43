"""Helpers of the workspace integration tests: deterministic images and small input bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.convert import intrinsics_to_msg
from golf_msgs_py.image import array_to_image
from golf_msgs_py.types import CameraIntrinsics
from golf_tracking.bagio import BagWriter

T0 = 1_700_000_000_000_000_000
FPS = 30.0
ROOT = Path(__file__).resolve().parents[1]
BUNDLED_FACE_ON = ROOT / "bags" / "face_on_driver"


def frame(i: int, h: int = 48, w: int = 64) -> np.ndarray:
    """Deterministic (h, w, 3) uint8 test image, distinct per index."""
    rng = np.random.default_rng(i)
    return rng.integers(0, 256, size=(h, w, 3), dtype=np.uint8)


def image_stamp(i: int) -> int:
    return T0 + int(round(i * 1e9 / FPS))


def make_bag(path: Path, n: int = 20, h: int = 48, w: int = 64, storage: str = "mcap",
             background: bool = True) -> Path:
    """A small input bag: camera_info, optional background plate and n bgr8 images at 30 fps."""
    cam = CameraIntrinsics(w, h, 1.2 * w, 1.2 * w, (w - 1) / 2, (h - 1) / 2, contract.CAMERA_FRAME)
    with BagWriter(path, storage) as bag:  # type: ignore[arg-type]  # BagWriter checks the storage
        bag.write(contract.CAMERA_INFO.name, intrinsics_to_msg(cam, T0), T0)
        if background:
            bag.write(contract.BACKGROUND.name,
                      array_to_image(frame(999, h, w), "bgr8", T0, contract.CAMERA_FRAME), T0)
        for i in range(n):
            s = image_stamp(i)
            bag.write(contract.IMAGE.name, array_to_image(frame(i, h, w), "bgr8", s,
                                                          contract.CAMERA_FRAME), s)
    return path


def face_on_bag(tmp_dir: Path) -> Path:
    """The bundled face-on example bag, or the same recipe (64_08, face-on, 320x240, seed 1) rendered
    to ``tmp_dir / "face_on"`` if it is not built yet."""
    if (BUNDLED_FACE_ON / "metadata.yaml").is_file():
        return BUNDLED_FACE_ON
    from golf_tracking.commands.synth import synthesize_to_bag
    from golf_tracking.core.synth.synthesis import SynthConfig

    out = tmp_dir / "face_on"
    mocap = ROOT / "src/golf_tracking/golf_tracking/data/cmu_golf/64_08.bvh"
    synthesize_to_bag(mocap, out, SynthConfig(view="face-on", width=320, height=240, seed=1))
    return out


