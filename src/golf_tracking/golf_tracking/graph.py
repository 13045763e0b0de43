"""The node graph that ``golf-swing track`` runs between bag_player and bag_recorder.

Each row names a node class (module under ``golf_tracking.nodes`` and class name) and its per-frame
topic: the topic on which it publishes exactly one message per input image. The player paces itself
on these topics (lossless offline runs) and the pipeline waits for them before it stops. Rows are in
data-flow order; each engineer adds the row of their node when it works.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class GraphNode:
    module: str  # e.g. "golf_tracking.nodes.club_tracker"
    cls: str  # e.g. "ClubTrackerNode"
    per_frame_topic: str  # contract topic with one message per input image
    # Frames the node may hold back before publishing for an image (a sliding window); the player's
    # max_lead is set above the largest delay so pacing never waits on a message not yet due.
    delay_frames: int = 0
    # Extra parameter overrides for this node in `golf-swing track` runs (offline:=true is always set),
    # as (name, value) pairs, e.g. (("flush_timeout_s", 5.0),).
    params: tuple[tuple[str, Any], ...] = ()


GRAPH_NODES: list[GraphNode] = [
    GraphNode("golf_tracking.nodes.foreground_masking", "ForegroundMaskingNode", "/golf/foreground_mask"),
    GraphNode("golf_tracking.nodes.club_tracker", "ClubTrackerNode", "/golf/club", delay_frames=3),
    GraphNode("golf_tracking.nodes.joint_tracker", "JointTrackerNode", "/golf/joints_2d"),
    GraphNode("golf_tracking.nodes.motion_optimizer", "MotionOptimizerNode", "/golf/joint_states"),
    GraphNode("golf_tracking.nodes.swing_metrics", "SwingMetricsNode", "/golf/swing_metrics"),
]
