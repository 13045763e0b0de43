"""The launch file builds its nodes from golf_tracking.graph (run against stand-ins for launch /
launch_ros, which exist only on a real ROS install); graph rows agree with their nodes, the contract
and setup.py."""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import types
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.context import Context

from golf_msgs_py import contract
from golf_tracking.graph import (
    EXECUTABLES,
    GRAPH_NODES,
    PLAYER,
    RECORDER,
    console_scripts,
    max_lead,
    node_parameters,
    pace_topics,
)

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "src/golf_tracking/launch/golf_pipeline.launch.py"


class _Recorded:
    """Stand-in for a launch action or substitution: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def _stub_modules(monkeypatch: pytest.MonkeyPatch) -> None:
    names = {"launch": ("LaunchDescription",), "launch.actions": ("DeclareLaunchArgument",),
             "launch.conditions": ("IfCondition",),
             "launch.substitutions": ("LaunchConfiguration", "PythonExpression"),
             "launch_ros": (), "launch_ros.actions": ("Node",)}
    for mod_name, classes in names.items():
        mod = types.ModuleType(mod_name)
        for cls in classes:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, mod_name, mod)


def _launch_nodes(monkeypatch: pytest.MonkeyPatch) -> dict[str, dict[str, Any]]:
    _stub_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location("golf_pipeline_launch", LAUNCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    actions = description.args[0]
    return {a.kwargs["executable"]: a.kwargs for a in actions if type(a).__name__ == "Node"}


def test_launch_runs_the_graph(monkeypatch: pytest.MonkeyPatch) -> None:
    nodes = _launch_nodes(monkeypatch)
    assert list(nodes) == [RECORDER] + [row.executable for row in GRAPH_NODES] + [PLAYER]
    for row in GRAPH_NODES:
        (params,) = nodes[row.executable]["parameters"]
        assert set(params) == set(node_parameters(row))
    (player,) = nodes[PLAYER]["parameters"]
    assert player["pace_topics"] == pace_topics() and player["max_lead"] == max_lead()
    assert player["offline"] is True


def test_graph_rows_are_contract_topics_and_console_scripts() -> None:
    for row in GRAPH_NODES:
        assert row.per_frame_topic in contract.BY_NAME, row.per_frame_topic
        assert importlib.import_module(row.module).main is not None
    scripts = console_scripts()
    assert [s.split(" = ")[0] for s in scripts] == [*EXECUTABLES, "golf-swing"]
    assert len(set(EXECUTABLES)) == len(EXECUTABLES)
    assert "console_scripts()" in (ROOT / "src/golf_tracking/setup.py").read_text()


def test_max_lead_covers_node_delays() -> None:
    assert max_lead() >= max(row.delay_frames + 2 for row in GRAPH_NODES)
    assert max_lead([]) == 3


@pytest.mark.dds
def test_graph_delays_cover_each_nodes_latency() -> None:
    """A row's delay_frames must cover the latency its node declares by default (the club tracker's
    ``lookahead``), else the player's pacing would wait on a message that is not due yet; a row
    passes ``offline`` exactly to the nodes that declare it."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=96)
    try:
        for row in GRAPH_NODES:
            node = getattr(importlib.import_module(row.module), row.cls)(context=ctx)
            try:
                if node.has_parameter("lookahead"):
                    assert row.delay_frames >= node.get_parameter("lookahead").value, row.cls
                assert node.has_parameter("offline") == row.offline, row.cls
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
