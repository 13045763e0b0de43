"""The slow stand-in node as a module of its own: ``--processes`` starts a graph row as ``main`` of its
module, so a row naming FakeSlowNode must name a module whose ``main`` runs FakeSlowNode."""

from __future__ import annotations

from fake_nodes import FakeSlowNode

from golf_tracking.nodes.base import run_node

__all__ = ["FakeSlowNode", "main"]


def main(args: list[str] | None = None) -> int:
    return run_node(FakeSlowNode, args)
