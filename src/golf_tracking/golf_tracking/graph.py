"""The node graph, defined once: what ``golf-swing track`` (golf_tracking.pipeline), the launch file
(launch/golf_pipeline.launch.py) and the package's console scripts (setup.py) are made from.

Each :class:`GraphNode` row names a node (module under ``golf_tracking.nodes``, whose name is also its
executable, and class name), its per-frame topic -- the contract topic on which it publishes exactly
one message per input image -- and the frames it may hold back. bag_player replays the input and
paces itself on the per-frame topics (lossless offline runs); bag_recorder records the outputs and
waits for one message per image on each per-frame topic. Rows are in data-flow order.

This module uses the standard library only: setup.py imports it while building the package, where
golf_msgs_py need not be importable. The topic names are contract names (checked by the tests).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["CLI_SCRIPT", "DECISION_FRAMES", "EXECUTABLES", "GRAPH_NODES", "LANDMARKS_NODE", "PLAYER",
           "RECORDER", "GraphNode", "console_scripts", "max_lead", "node_parameters", "pace_topics",
           "video_graph", "with_choice"]

#: The nodes that feed the graph a bag and record its outputs (executables as well).
PLAYER, RECORDER = "bag_player", "bag_recorder"
#: ``golf-swing``: the command line, as a console script "name = module:function".
CLI_SCRIPT = "golf-swing = golf_tracking.cli:main"


@dataclass(frozen=True)
class GraphNode:
    """One node of the graph.

    module: e.g. ``golf_tracking.nodes.club_tracker`` (its last part is the executable); cls: e.g.
    ``ClubTrackerNode``; per_frame_topic: contract topic with one message per input image;
    delay_frames: frames the node may hold back before publishing for an image (a sliding window),
    so that the player's lead covers it; params: extra (name, value) parameter overrides for offline
    runs; offline: whether the node takes the ``offline`` parameter (lossless QoS).
    """

    module: str
    cls: str
    per_frame_topic: str
    delay_frames: int = 0
    params: tuple[tuple[str, Any], ...] = ()
    offline: bool = True

    @property
    def executable(self) -> str:
        """The console script (``ros2 run golf_tracking <executable>``) and node name."""
        return self.module.rsplit(".", 1)[-1]


#: Frames the motion optimizer may hold back for its model choice (its ``decision_frames`` default).
DECISION_FRAMES = 90

GRAPH_NODES: list[GraphNode] = [
    GraphNode("golf_tracking.nodes.foreground_masking", "ForegroundMaskingNode", "/golf/foreground_mask"),
    GraphNode("golf_tracking.nodes.club_tracker", "ClubTrackerNode", "/golf/club", delay_frames=3),
    GraphNode("golf_tracking.nodes.joint_tracker", "JointTrackerNode", "/golf/joints_2d"),
    # With handedness / stroke 'auto' the optimizer holds frames back until its model choice (at most
    # decision_frames, the node's default); max_pending keeps the joiner from releasing them early.
    GraphNode("golf_tracking.nodes.motion_optimizer", "MotionOptimizerNode", "/golf/joint_states",
              delay_frames=DECISION_FRAMES, params=(("max_pending", DECISION_FRAMES + 30),)),
    GraphNode("golf_tracking.nodes.swing_metrics", "SwingMetricsNode", "/golf/swing_metrics", offline=False),
]

#: The learned body landmarks (BlazePose): run on the real-video path only (an input without a
#: background plate, :func:`video_graph`), so that runs with a plate are those of GRAPH_NODES exactly.
LANDMARKS_NODE = GraphNode("golf_tracking.nodes.body_landmarks", "BodyLandmarksNode", "/golf/body_landmarks")

#: Every node executable of the package: player, recorder and the graph's.
EXECUTABLES: tuple[str, ...] = (PLAYER, RECORDER, *(row.executable for row in GRAPH_NODES),
                                LANDMARKS_NODE.executable)


def video_graph(nodes: list[GraphNode] | None = None, params: dict[str, tuple[tuple[str, Any], ...]] | None
                = None) -> list[GraphNode]:
    """The graph for real video without a plate: ``nodes`` (default GRAPH_NODES) with LANDMARKS_NODE
    after the foreground node (whose mask places its crops; none without a foreground node), and
    ``params`` ({executable: extra (name, value) overrides}) added to the rows they name."""
    rows = list(GRAPH_NODES if nodes is None else nodes)
    at = next((i + 1 for i, r in enumerate(rows) if r.executable == "foreground_masking"), None)
    if at is not None:
        rows.insert(at, LANDMARKS_NODE)
    extra = params or {}
    return [GraphNode(r.module, r.cls, r.per_frame_topic, r.delay_frames,
                      r.params + extra.get(r.executable, ()), r.offline) if r.executable in extra else r
            for r in rows]


def console_scripts() -> list[str]:
    """setup.py's console_scripts: one per executable (``main`` of its module) and the CLI."""
    return [f"{exe} = golf_tracking.nodes.{exe}:main" for exe in EXECUTABLES] + [CLI_SCRIPT]


def pace_topics(nodes: list[GraphNode] | None = None) -> list[str]:
    """The per-frame topics of ``nodes`` (default: the graph), on which the player paces itself."""
    return [row.per_frame_topic for row in (GRAPH_NODES if nodes is None else nodes)]


def max_lead(nodes: list[GraphNode] | None = None) -> int:
    """Images the player may run ahead of the slowest node: above every node's delay_frames + 1, so
    pacing never waits on a message that is not due yet."""
    return max([3] + [row.delay_frames + 2 for row in (GRAPH_NODES if nodes is None else nodes)])


def node_parameters(row: GraphNode, offline: Any = True) -> dict[str, Any]:
    """Parameter overrides of ``row``'s node: ``offline`` (a bool, or a launch substitution) when
    the node takes it, then the row's own ``params``."""
    base: dict[str, Any] = {"offline": offline} if row.offline else {}
    return {**base, **dict(row.params)}


def with_choice(nodes: list[GraphNode] | None, handedness: str = "auto", stroke: str = "auto"
                ) -> list[GraphNode]:
    """The graph rows (default GRAPH_NODES) with the golfer's handedness ('auto' | 'right' | 'left') and
    stroke ('auto' | 'swing' | 'putt') given to the nodes that take them: the club tracker's phase rules
    (``stroke``) and the motion optimizer's model (``handedness``, ``stroke``). With neither 'auto' the
    optimizer fits from the first frame, so its row holds no frames back (``delay_frames`` 0)."""
    if handedness not in ("auto", "right", "left"):
        raise ValueError(f"handedness must be auto, right or left, got {handedness!r}")
    if stroke not in ("auto", "swing", "putt"):
        raise ValueError(f"stroke must be auto, swing or putt, got {stroke!r}")
    fixed = "auto" not in (handedness, stroke)
    rows = []
    for r in GRAPH_NODES if nodes is None else nodes:
        if r.executable == "club_tracker":
            r = GraphNode(r.module, r.cls, r.per_frame_topic, r.delay_frames,
                          r.params + (("stroke", stroke),), r.offline)
        elif r.executable == "motion_optimizer":
            r = GraphNode(r.module, r.cls, r.per_frame_topic, 0 if fixed else r.delay_frames,
                          r.params + (("handedness", handedness), ("stroke", stroke)), r.offline)
        rows.append(r)
    return rows
