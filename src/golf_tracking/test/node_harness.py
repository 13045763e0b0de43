"""Shared scaffolding of the in-process DDS node tests: one private Context per test, the node under test
plus a test I/O node on one executor, discovery wait, and spinning until enough messages arrived.

Imported by the test modules of this directory as ``from node_harness import ...`` (pytest's default
``prepend`` import mode puts the directory of a test module on sys.path).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any, Generic, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from golf_tracking.nodes.base import make_executor

NodeT = TypeVar("NodeT", bound=Node)
H = TypeVar("H", bound="NodeHarness[Any]")


class NodeHarness(Generic[NodeT]):
    """The node under test and a test I/O node (``self.io``) on one executor (``self.ex``). Subclasses
    create their publishers and subscriptions on ``self.io``, then call :meth:`start`."""

    def __init__(self, ctx: Context, node: NodeT, io_name: str) -> None:
        self.ctx = ctx
        self.node = node
        self.io = Node(io_name, context=ctx)

    def start(self, ready: Callable[[], bool], timeout: float = 10.0) -> None:
        """Put both nodes on an executor and spin until ``ready()`` (discovery done), at most timeout s."""
        self.ex = make_executor(self.ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.io)
        deadline = time.monotonic() + timeout
        while not ready():
            self.ex.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, "discovery timed out"

    def spin_until_true(self, cond: Callable[[], bool], timeout: float = 30.0, period: float = 0.02) -> None:
        """Spin until ``cond()`` or timeout s pass; fail if it still does not hold."""
        deadline = time.monotonic() + timeout
        while not cond() and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=period)
        assert cond(), "timed out"

    def spin_for(self, seconds: float, period: float = 0.02) -> None:
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=period)

    def spin_for_count(
        self, count: Callable[[], int], n: int, timeout: float, period: float, what: str
    ) -> None:
        """Spin until ``count() >= n`` or timeout s pass; fail naming how many of n ``what`` arrived."""
        deadline = time.monotonic() + timeout
        while count() < n and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=period)
        assert count() >= n, f"got {count()} of {n} {what}"

    def close(self) -> None:
        """Stop the executor and destroy both nodes."""
        self.ex.shutdown()
        self.io.destroy_node()
        self.node.destroy_node()


@contextmanager
def private_context(domain: int) -> Iterator[Context]:
    """An initialised rclpy Context of its own on DDS ``domain``, shut down on exit."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def run_node(
    domain: int,
    make_node: Callable[..., Node],
    make_harness: Callable[[Context, Any], H],
    params: Mapping[str, Any],
    body: Callable[[H], None],
) -> None:
    """Build ``make_node(context=, parameter_overrides=)`` (offline=True unless params say otherwise) in a
    private Context on ``domain``, wrap it in ``make_harness(ctx, node)``, run ``body`` on the harness, and
    tear everything down even when body fails."""
    with private_context(domain) as ctx:
        node = make_node(
            context=ctx,
            parameter_overrides=[Parameter(k, value=v) for k, v in {"offline": True, **params}.items()],
        )
        h = make_harness(ctx, node)
        try:
            body(h)
        finally:
            h.close()
