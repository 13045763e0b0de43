"""Load any supported mocap file as a canonical swing in the ``golfer`` frame.

Supported: CMU BVH in the cgspeed rig and in the re-rigged variant (``.bvh``), and C3D marker captures
with the GEARS marker set (``.c3d``, turned into joint angles by :mod:`golf_tracking.core.mocap.ik`).

Normalisation (so every swing shares one frame): rotate about z and translate so that at the address
frame the trail->lead ankle direction is +x (toward the target for a right-handed golfer; the golfer
faces -y), the ankles' midpoint is at x = y = 0 and the lowest toe tip is at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from golf_tracking.core.mocap.bvh import read_bvh
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.ik import clip_from_c3d
from golf_tracking.core.mocap.keyposes import KeyPostures, find_key_postures, stance_axis
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, MotionClip, clip_from_bvh

__all__ = ["SUPPORTED_SUFFIXES", "Swing", "load_clip", "load_swing", "normalise_to_golfer_frame"]

SUPPORTED_SUFFIXES: tuple[str, ...] = (".bvh", ".c3d")


@dataclass(frozen=True, eq=False)
class Swing:
    """A normalised mocap swing.

    clip: the motion in the ``golfer`` frame (see module docstring).
    keys: key posture frames in ``clip``.
    kind: "full_swing" or "putt".
    """

    clip: MotionClip
    keys: KeyPostures
    kind: str


def normalise_to_golfer_frame(clip: MotionClip, address_frame: int) -> MotionClip:
    """Rigidly move ``clip`` into the golfer frame defined at ``address_frame``."""
    pos = clip.positions()
    x = stance_axis(pos[address_frame], clip.handedness)
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    r = np.stack([x, y, z])  # rows: new axes in old coordinates
    at = pos[address_frame]
    mid = 0.5 * (at[JOINT_INDEX["left_ankle"]] + at[JOINT_INDEX["right_ankle"]])
    floor = min(pos[address_frame, JOINT_INDEX["left_toe_tip"], 2],
                pos[address_frame, JOINT_INDEX["right_toe_tip"], 2])
    origin = np.array([mid[0], mid[1], floor])
    return clip.transformed(r, -r @ origin)


def load_clip(path: str | Path, write_ik_cache: bool = False, use_ik_cache: bool = True) -> MotionClip:
    """Raw canonical clip of a mocap file (not normalised). Raises ValueError for unsupported files.

    C3D captures go through IK (cached, see ``ik.clip_from_c3d``; ``write_ik_cache`` stores the result)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"mocap file not found: {p}")
    suffix = p.suffix.lower()
    if suffix == ".bvh":
        return clip_from_bvh(read_bvh(p))
    if suffix == ".c3d":
        return clip_from_c3d(p, write_cache=write_ik_cache, use_cache=use_ik_cache)
    raise MocapError(f"{p}: unsupported mocap format {suffix!r}; supported: {', '.join(SUPPORTED_SUFFIXES)}")


def load_swing(path: str | Path, kind: str = "auto", write_ik_cache: bool = False,
               use_ik_cache: bool = True) -> Swing:
    """Load a mocap file, find its key postures and normalise it into the golfer frame."""
    clip = load_clip(path, write_ik_cache, use_ik_cache)
    keys = find_key_postures(clip, kind)
    if kind == "auto":
        hands_z = 0.5 * (clip.positions()[:, JOINT_INDEX["left_hand"], 2]
                         + clip.positions()[:, JOINT_INDEX["right_hand"], 2])
        kind = "full_swing" if np.ptp(hands_z) > 0.25 else "putt"
    return Swing(normalise_to_golfer_frame(clip, keys.address), keys, kind)
