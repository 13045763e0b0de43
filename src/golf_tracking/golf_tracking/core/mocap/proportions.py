"""Builds of a golfer: standing height and per-segment lengths of a :class:`Skeleton`.

A build is a mapping from segment name (:data:`SEGMENTS`) to a length factor (1 = the skeleton's own);
left and right change together. :func:`with_proportions` applies it to the bone offsets,
:func:`standing_height` measures the stature (metres, floor to head top with the legs straight and the
trunk upright), so that ``skeleton.scaled(h / standing_height(skeleton))`` stands ``h`` m tall.

:func:`random_proportions` draws a build from the spread of adult segment lengths once stature is
factored out: about 3-5 % (one standard deviation) per segment relative to stature in the adult
populations of the NASA Anthropometric Source Book (NASA RP-1024, 1978, vol. II) and in Drillis & Contini's
segment-to-stature ratios (1966); :data:`PROPORTION_SD` = 4 %, each factor log-normal, clipped at 2.5 sd.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, Skeleton

__all__ = [
    "PROPORTION_SD",
    "SEGMENTS",
    "leg_length",
    "parse_proportions",
    "random_proportions",
    "standing_height",
    "with_proportions",
]

#: Segment name -> the joints whose offsets (from their parents) make the segment. ``torso``: lumbar,
#: thoracic and lower neck bones; ``head``: upper neck and skull; ``pelvis``: hip width and drop;
#: ``shoulders``: chest to shoulder joints.
SEGMENTS: dict[str, tuple[str, ...]] = {
    "thigh": ("left_knee", "right_knee"),
    "shank": ("left_ankle", "right_ankle"),
    "pelvis": ("left_hip", "right_hip"),
    "torso": ("spine", "chest", "neck"),
    "shoulders": ("left_shoulder", "right_shoulder"),
    "upper_arm": ("left_elbow", "right_elbow"),
    "forearm": ("left_wrist", "right_wrist"),
    "head": ("upper_neck", "head", "head_top"),
}

#: Standard deviation of a segment's length relative to stature (fraction), see the module docstring.
PROPORTION_SD = 0.04
#: Accepted range of a length factor.
FACTOR_RANGE = (0.5, 1.5)


def _check(factors: Mapping[str, float]) -> None:
    lo, hi = FACTOR_RANGE
    for name, f in factors.items():
        if name not in SEGMENTS:
            raise MocapError(f"unknown body segment {name!r}; known: {', '.join(SEGMENTS)}")
        if not (np.isfinite(f) and lo <= f <= hi):
            raise MocapError(f"length factor of {name!r} must be in [{lo}, {hi}], got {f}")


def with_proportions(skeleton: Skeleton, factors: Mapping[str, float]) -> Skeleton:
    """The skeleton with each named segment's bone offsets multiplied by its factor (both sides).

    Raises MocapError for an unknown segment or a factor outside :data:`FACTOR_RANGE`."""
    _check(factors)
    off = skeleton.offsets.copy()
    for name, f in factors.items():
        for joint in SEGMENTS[name]:
            off[skeleton.index(joint)] *= float(f)
    return Skeleton(skeleton.names, skeleton.parents, off)


def standing_height(skeleton: Skeleton) -> float:
    """Stature, m: floor to head top standing upright with straight legs (the mean of both legs: hip
    drop + thigh + shank + ankle height above the toe, then the vertical extent of the trunk, neck and
    skull bones from the pelvis). Needs the canonical joint names."""
    off = skeleton.offsets
    trunk = sum(abs(off[JOINT_INDEX[k], 2]) for k in ("spine", "chest", "neck", "upper_neck", "head_top"))
    return leg_length(skeleton) + float(trunk)


def leg_length(skeleton: Skeleton) -> float:
    """Height of the pelvis above the floor standing upright with straight legs, m (see
    :func:`standing_height`)."""
    off = skeleton.offsets
    n = np.linalg.norm(off, axis=1)
    j = JOINT_INDEX
    return float(np.mean([abs(off[j[f"{s}_hip"], 2]) + n[j[f"{s}_knee"]] + n[j[f"{s}_ankle"]]
                          + abs(off[j[f"{s}_toe"], 2]) for s in ("left", "right")]))


def random_proportions(seed: int, sd: float = PROPORTION_SD) -> dict[str, float]:
    """A seeded random build: every segment's factor log-normal with standard deviation ``sd``, clipped
    at 2.5 sd (:data:`SEGMENTS` order; the same seed gives the same build)."""
    if not (np.isfinite(sd) and 0.0 <= sd <= 0.2):
        raise MocapError(f"proportion sd must be in [0, 0.2], got {sd}")
    z = np.clip(np.random.default_rng(seed).standard_normal(len(SEGMENTS)), -2.5, 2.5)
    return {name: float(np.exp(sd * v)) for name, v in zip(SEGMENTS, z, strict=True)}


def parse_proportions(spec: str) -> dict[str, float]:
    """``'forearm=1.1,thigh=0.95'`` or ``'random:SEED'`` -> {segment: factor}; '' -> {}.

    Raises MocapError naming the bad part."""
    text = spec.strip()
    if not text:
        return {}
    if text.startswith("random:"):
        seed = text.split(":", 1)[1].strip()
        if not seed.lstrip("-").isdigit():
            raise MocapError(f"proportions {spec!r}: 'random:SEED' needs an integer seed")
        return random_proportions(int(seed))
    out: dict[str, float] = {}
    for part in text.split(","):
        name, eq, value = part.partition("=")
        name = name.strip()
        try:
            f = float(value)
        except ValueError:
            f = float("nan")
        if not eq or not name or not np.isfinite(f):
            raise MocapError(f"proportions {spec!r}: expected SEGMENT=FACTOR, got {part.strip()!r}")
        if name in out:
            raise MocapError(f"proportions {spec!r}: segment {name!r} given twice")
        out[name] = f
    _check(out)
    return out
