"""The launch file parses and names exactly the nodes that exist as console scripts; graph rows agree
with their nodes."""

from __future__ import annotations

import ast
import importlib
import os
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context

from golf_tracking.graph import GRAPH_NODES

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "src/golf_tracking/launch/golf_pipeline.launch.py"


def _graph_table() -> list[tuple[str, str]]:
    tree = ast.parse(LAUNCH.read_text())  # launch / launch_ros exist only on a real ROS install
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "GRAPH":
            return [tuple(e) for e in ast.literal_eval(node.value)]  # type: ignore[misc]
    raise AssertionError("GRAPH table not found")


def test_launch_parses_and_matches_setup() -> None:
    tree = ast.parse(LAUNCH.read_text())
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names
    setup = (ROOT / "src/golf_tracking/setup.py").read_text()
    for exe, topic in _graph_table():
        assert f'"{exe}"' in setup
        assert topic.startswith("/golf/")


def test_graph_nodes_are_in_launch() -> None:
    table = dict(_graph_table())
    for row in GRAPH_NODES:
        exe = row.module.rsplit(".", 1)[-1]
        assert table.get(exe) == row.per_frame_topic, f"{exe} missing or different in the launch file"


def test_launch_max_lead_covers_node_delays() -> None:
    tree = ast.parse(LAUNCH.read_text())
    lead = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                and getattr(n.targets[0], "id", "") == "MAX_LEAD")
    assert lead >= max([3] + [row.delay_frames + 2 for row in GRAPH_NODES])


@pytest.mark.dds
def test_graph_delays_cover_each_nodes_latency() -> None:
    """A row's delay_frames must cover the latency its node declares by default (the club tracker's
    ``lookahead``), else the player's pacing would wait on a message that is not due yet."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=96)
    try:
        for row in GRAPH_NODES:
            node = getattr(importlib.import_module(row.module), row.cls)(context=ctx)
            try:
                if node.has_parameter("lookahead"):
                    assert row.delay_frames >= node.get_parameter("lookahead").value, row.cls
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
