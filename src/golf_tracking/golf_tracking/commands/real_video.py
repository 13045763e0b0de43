"""``golf-swing track`` on real video: which graph a bag gets, the golfer's height, the frame map.

An input without a background plate (a phone or broadcast clip: no ``/camera/background`` in the bag)
runs :func:`golf_tracking.graph.video_graph`: the foreground node falls back to the learned person
segmentation by itself (its ``mode`` auto), and the body landmarks node feeds the fit and the summary.
An input with a plate (the synthetic bags, a tripod clip with ``--background``) runs the plain graph.

``--height`` (m) sets the motion optimizer's ``height``: the golfer's standing height, a strong prior
on the global body scale the fit refines over its first windows (``refine_scale``; the scale is the
height over the model skeleton's standing height); it is recorded in the bag's ``frame_map.json`` as
``golfer_height_m`` too.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path
from typing import Any

from golf_msgs_py import contract
from golf_tracking.bagio import BagReader
from golf_tracking.commands.ingest import LETTERBOX_MODES
from golf_tracking.core.mocap.proportions import standing_height
from golf_tracking.core.mocap.skeleton import Skeleton
from golf_tracking.core.video import FRAME_MAP_FILE
from golf_tracking.graph import GRAPH_NODES, GraphNode, video_graph

__all__ = ["MODEL_HEIGHT_M", "add_track_options", "check_height", "copy_frame_map", "graph_for", "has_plate",
           "no_golfer_frames"]

#: Standing height of the model skeleton, m (FitConfig.scale_guess = 1 at this height).
MODEL_HEIGHT_M = standing_height(Skeleton())
#: Standing heights ``--height`` accepts, m (FitConfig.height's range).
HEIGHT_RANGE_M = (1.0, 2.5)


def add_track_options(p: argparse.ArgumentParser) -> None:
    """``--height`` and ``--letterbox`` (the ingest options for real footage)."""
    p.add_argument("--height", type=float, help="golfer's standing height, m (1.0-2.5): a strong prior on "
                   "the fitted body size (recorded in frame_map.json for a video input)")
    p.add_argument("--letterbox", choices=LETTERBOX_MODES, default="auto",
                   help="video input: crop black letterbox / pillarbox bars: auto (default) or off")


def check_height(height: float | None) -> str | None:
    """The error message for a height out of range (FitConfig.height's), else None."""
    lo, hi = HEIGHT_RANGE_M
    if height is not None and not lo <= height <= hi:
        return f"--height must be in [{lo:.2f}, {hi:.2f}] m, got {height}"
    return None


def has_plate(bag: Path) -> bool:
    """Whether the input bag holds a background plate."""
    with BagReader(bag) as r:
        return contract.BACKGROUND.name in r.topics()


def graph_for(bag: Path, height: float | None, base: list[GraphNode] | None = None
              ) -> tuple[list[GraphNode] | None, str]:
    """The graph rows for ``bag`` (None: the pipeline's default graph) and a one-line description of
    the path taken; ``base``: the plain graph (default GRAPH_NODES)."""
    plain = GRAPH_NODES if base is None else base
    params: dict[str, tuple[tuple[str, object], ...]] = {}
    if height is not None:
        params["motion_optimizer"] = (("height", float(height)),)
    if has_plate(bag):
        if not params:
            return None, "background plate: plate segmentation"
        rows = [GraphNode(r.module, r.cls, r.per_frame_topic, r.delay_frames,
                          r.params + params.get(r.executable, ()), r.offline) for r in plain]
        return rows, "background plate: plate segmentation"
    return video_graph(plain, params), "no background plate: learned segmentation + body landmarks"


def no_golfer_frames(summary: dict[str, Any]) -> int:
    """Frames of a swing.json dictionary flagged ``no_golfer`` (0 off the real-video path)."""
    return sum("no_golfer" in row.get("flags", ()) for row in summary["per_frame"])


def copy_frame_map(bag: Path, out: Path) -> Path | None:
    """Copy the ingest's ``frame_map.json`` (next to the bag's metadata) into the run directory, where
    ``golf-swing eval`` looks for it; None when the bag has none."""
    src = (bag if bag.is_dir() else bag.parent) / FRAME_MAP_FILE
    if not src.is_file():
        return None
    out.mkdir(parents=True, exist_ok=True)
    return Path(shutil.copyfile(src, out / FRAME_MAP_FILE))
