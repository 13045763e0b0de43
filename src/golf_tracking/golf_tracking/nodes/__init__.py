"""The suite's ROS 2 nodes (one module per executable, see golf_tracking.graph) and their base."""

from golf_tracking.nodes.base import (
    EXECUTORS,
    STRING_ARRAY,
    Diagnostics,
    GolfNode,
    declare_param,
    make_executor,
    run_node,
)

__all__ = ["EXECUTORS", "STRING_ARRAY", "Diagnostics", "GolfNode", "declare_param", "make_executor",
           "run_node"]
