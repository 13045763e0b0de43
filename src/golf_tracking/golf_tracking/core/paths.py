"""Files shipped in ``golf_tracking/data/``: their paths and the training library of the motion models."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["LIBRARY", "MODEL_KINDS", "data_path", "model_filename"]

#: Kinds of shipped motion model.
MODEL_KINDS: tuple[str, ...] = ("full_swing", "putt")


def model_filename(kind: str) -> str:
    """File name of a shipped model in golf_tracking/data/."""
    return f"model_{kind}.npz"


def data_path(*parts: str) -> Path:
    """Path of a file shipped in golf_tracking/data/ (the package is installed as files)."""
    return Path(str(resources.files("golf_tracking").joinpath("data", *parts)))


#: Training files of the shipped models, relative to golf_tracking/data/.
LIBRARY: dict[str, tuple[str, ...]] = {
    "full_swing": (
        "cmu_golf/64_08.bvh",
        "cmu_golf/variant_rig/64_04.bvh",
        "cmu_golf/variant_rig/64_05.bvh",
        "cmu_golf/variant_rig/64_07.bvh",
        "gears/C3D_TA_Driver.c3d",
        "gears/C3D_TA_Iron.c3d",
    ),
    "putt": ("cmu_golf/64_11.bvh", "cmu_golf/64_13.bvh"),
}
