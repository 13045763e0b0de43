"""Several nodes in one process: what ``golf-swing track --processes`` starts for each process group.

The nodes of a group share one Context (one DDS participant: messages between them never leave the
process) and one SingleThreadedExecutor; the groups run in parallel, one process each. The command
line is one JSON argument: a list of ``{"module": ..., "cls": ..., "params": {name: value}, "ends":
bool}`` (:func:`group_command`). The process ends on SIGINT / SIGTERM, or once every node marked
``ends`` has finished (its ``done`` Future completed: the recorder); when no node is marked and every
node finishes by itself (has a ``done``: the player, the recorder, a node that quits), once all have;
the nodes are destroyed while the context is still valid (they flush what they hold back, the
recorder closes its bag). Exit code: the largest ``exit_code`` of the group's nodes; 1 when a node
cannot be built (a ValueError: one ``error:`` line on stderr) or the argument is not such a list.
"""

from __future__ import annotations

import importlib
import json
import signal
import sys
from collections.abc import Sequence
from types import FrameType
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from golf_tracking.graph import PLAYER, RECORDER
from golf_tracking.nodes.base import make_executor

__all__ = ["PROCESS_GROUPS", "group_command", "main", "parse_spec", "process_groups"]


#: ``--processes``: the executables that share a process (one Context, one executor: messages between
#: them stay in the process). One group per core of the 2-core target, of about equal CPU per frame at
#: 640x480: player + recorder + masks + club, joints + fit + metrics; the images cross between processes
#: once. An executable in no group (body_landmarks, test nodes) runs in a process of its own.
PROCESS_GROUPS: tuple[tuple[str, ...], ...] = (
    (RECORDER, PLAYER, "foreground_masking", "club_tracker"),
    ("joint_tracker", "motion_optimizer", "swing_metrics"),
)

_Member = tuple[str, str, str, dict[str, Any]]  # executable, module, class name, parameters


def process_groups(members: list[_Member], alone: Sequence[str] = ()) -> list[list[_Member]]:
    """``members`` split into the processes of ``--processes``: by PROCESS_GROUPS (in the members'
    order within a group), then one process for each member in no group or named in ``alone`` (a
    live camera, which must not wait for the nodes' callbacks)."""
    groups: list[list[_Member]] = []
    placed: set[int] = set()
    for names in PROCESS_GROUPS:
        names = tuple(n for n in names if n not in alone)
        group = [m for i, m in enumerate(members) if m[0] in names and i not in placed]
        placed.update(i for i, m in enumerate(members) if m[0] in names)
        if group:
            groups.append(group)
    groups += [[m] for i, m in enumerate(members) if i not in placed]
    return groups


def group_command(nodes: Sequence[tuple[str, str, dict[str, Any]]], ends: Sequence[str] = ()) -> list[str]:
    """The command line running ``nodes`` ((module, class name, ROS parameters) each) in one process;
    ``ends``: the class names whose end ends the process (empty: the module docstring's default)."""
    spec = [{"module": m, "cls": c, "params": p, "ends": c in ends} for m, c, p in nodes]
    code = "import sys; from golf_tracking.node_group import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, json.dumps(spec)]


def parse_spec(text: str) -> list[tuple[str, str, dict[str, Any], bool]]:
    """The (module, class name, parameters, ends) rows of a group's JSON argument; ValueError naming
    what is wrong."""
    try:
        rows = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"the node group is not JSON: {exc}") from None
    if not isinstance(rows, list) or not rows:
        raise ValueError("the node group must be a non-empty JSON list of nodes")
    out = []
    for row in rows:
        if not (isinstance(row, dict) and isinstance(row.get("module"), str)
                and isinstance(row.get("cls"), str) and isinstance(row.get("params", {}), dict)):
            raise ValueError(f"a node of the group needs 'module', 'cls' and 'params' (a mapping): {row!r}")
        out.append((row["module"], row["cls"], dict(row.get("params", {})), bool(row.get("ends", False))))
    return out


def _overrides(params: dict[str, Any]) -> list[Parameter]:
    # Empty lists are left out: they equal the defaults, and rclpy cannot type an empty list.
    return [Parameter(k, value=v) for k, v in params.items() if not (isinstance(v, list) and not v)]


def main(argv: Sequence[str]) -> int:
    """Run the group given as the single JSON argument (module docstring); returns the exit code."""
    if len(argv) != 1:
        print("error: node_group takes one JSON argument (the nodes)", file=sys.stderr, flush=True)
        return 1
    try:
        spec = parse_spec(argv[0])
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 1
    ctx = Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []

    def _stop(signum: int, frame: FrameType | None) -> None:
        stop.append(signum)

    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    built: list[Any] = []
    code = 0
    try:
        try:
            for module, cls, params, _ in spec:
                node_cls = getattr(importlib.import_module(module), cls)
                built.append(node_cls(context=ctx, parameter_overrides=_overrides(params)))
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return 1
        ex = make_executor(ctx)
        for n in built:
            ex.add_node(n)
        marked = [n for n, row in zip(built, spec, strict=True) if row[3]]
        dones = [getattr(n, "done", None) for n in marked or built]
        finishing = [d for d in dones if d is not None] if marked or None not in dones else []
        try:
            while not stop and ctx.ok() and not (finishing and all(d.done() for d in finishing)):
                ex.spin_once(timeout_sec=0.1)
            for d in finishing:
                if d.done() and d.exception() is not None:
                    raise d.exception()
        finally:
            ex.shutdown()
        code = max((int(getattr(n, "exit_code", 0) or 0) for n in built), default=0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in reversed(built):  # the recorder, built first, last: it closes the bag
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
