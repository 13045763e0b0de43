"""Shared node plumbing: process entry point, parameter declaration, executors, diagnostics.

Every node module has one Node class with the constructor
``XNode(*, context=None, parameter_overrides=None)`` and ``main(args=None)`` that calls
:func:`run_node`. A node that finishes on its own (the bag player) exposes ``done`` (an
``rclpy.task.Future``) and optionally ``exit_code``; :func:`run_node` then spins until it completes.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from golf_msgs_py import contract
from golf_msgs_py.convert import diagnostics_msg
from golf_msgs_py.qos import qos_for

N = TypeVar("N", bound=Node)

EXECUTORS = ("single", "events")


def make_executor(context: Context | None = None, kind: str = "single") -> Any:
    """An executor for ``context``: ``single`` (SingleThreadedExecutor) or ``events``
    (rclpy.experimental.EventsExecutor). MultiThreadedExecutor is deliberately not offered: on the
    2-core target it processed 11-17 images/s against hundreds for the single-threaded one."""
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


def run_node(cls: Callable[..., N], args: Sequence[str] | None = None, *,
             executor: str = "single") -> int:
    """Process entry point: init rclpy, build ``cls()``, spin (until ``node.done`` if it has one),
    and always destroy the node and shut down. Returns the exit code (``node.exit_code`` if set,
    else 0; 1 when construction failed with a ValueError; 0 after SIGINT / SIGTERM).

    SIGINT and SIGTERM only stop the spinning: the context stays valid while ``destroy_node`` runs,
    so a node can still publish what it holds back (flush pending frames, final diagnostics) and a
    recorder can close its bag. rclpy's own handlers would shut the context down first.
    """
    rclpy.init(args=list(args) if args is not None else None,
               signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []

    def _stop(signum: int, frame: FrameType | None) -> None:
        stop.append(signum)

    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    node: N | None = None
    code = 0
    try:
        try:
            node = cls()
        except ValueError as exc:  # bad parameter / input: one clear line, no traceback
            print(f"error: {exc}", file=sys.stderr, flush=True)
            return 1
        ex = make_executor(kind=executor)
        ex.add_node(node)
        done = getattr(node, "done", None)
        try:
            # Short waits so that the Python signal handler gets to run.
            while not stop and rclpy.ok() and not (done is not None and done.done()):
                ex.spin_once(timeout_sec=0.1)
            if done is not None and done.done() and done.exception() is not None:
                raise done.exception()  # type: ignore[misc]
        finally:
            ex.shutdown()
        code = int(getattr(node, "exit_code", 0) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


def declare_param(node: Node, name: str, default: Any, description: str, *,
                  float_range: tuple[float, float, float] | None = None,
                  int_range: tuple[int, int, int] | None = None,
                  read_only: bool = False,
                  choices: Sequence[str] | None = None,
                  param_type: int | None = None) -> Any:
    """Declare ``name`` with a full ParameterDescriptor and return its (validated) value.

    ``float_range`` / ``int_range`` are (from, to, step) with step 0 = continuous. ``choices``
    restricts a string. ``param_type`` (a ``ParameterType`` constant) is needed only for empty-list
    defaults. An integer given for a float parameter is accepted. Any invalid value raises
    ValueError naming the parameter, its value and what is allowed.
    """
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only)
    if param_type is not None:
        desc.type = param_type
    if float_range is not None:
        lo, hi, step = float_range
        desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                        step=float(step))]
    if int_range is not None:
        lo_i, hi_i, step_i = int_range
        desc.integer_range = [IntegerRange(from_value=int(lo_i), to_value=int(hi_i),
                                           step=int(step_i))]
    if choices is not None:
        desc.additional_constraints = "one of: " + ", ".join(choices)
    overrides = node._parameter_overrides  # rclpy keeps CLI/-p and constructor overrides here
    given = overrides.get(name)
    if isinstance(default, float) and given is not None and given.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
    try:
        if param_type is not None and isinstance(default, list) and not default:
            # An empty list has no element type: declare the type, read [] when nothing was given.
            value = node.declare_parameter(name, Parameter.Type(param_type), desc).value
            value = [] if value is None else value
        else:
            value = node.declare_parameter(name, default, desc).value
    except ParameterException as exc:
        allowed = ""
        if float_range is not None:
            allowed = f" (allowed: [{float_range[0]}, {float_range[1]}])"
        elif int_range is not None:
            allowed = f" (allowed: [{int_range[0]}, {int_range[1]}])"
        shown = given.value if given is not None else default
        raise ValueError(f"parameter {name!r} of node {node.get_name()!r}: invalid value "
                         f"{shown!r}{allowed}: {exc}") from None
    if choices is not None and value not in choices:
        raise ValueError(f"parameter {name!r} of node {node.get_name()!r}: {value!r} is not one of "
                         f"{tuple(choices)}")
    return value


STRING_ARRAY = ParameterType.PARAMETER_STRING_ARRAY


class Diagnostics:
    """Per-node processing statistics on /diagnostics.

    Call :meth:`record` with each frame's processing time; a DiagnosticArray (count, mean / max /
    last processing time in ms, rate, plus any :meth:`set` values) is published at most every
    ``period_s`` seconds of wall time, stamped with the last frame's stamp, and once more by
    :meth:`publish`. No timer: the node's own callbacks drive it, so offline runs stay deterministic.
    """

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name,
                                          qos_for(contract.DIAGNOSTICS))
        self.period_s = period_s
        self.count = 0
        self.total_s = 0.0
        self.max_s = 0.0
        self.last_s = 0.0
        self.values: dict[str, float | str] = {}
        self.level = 0
        self.message = "ok"
        self._stamp_ns = 0
        self._t0 = time.monotonic()
        self._last_pub = self._t0

    def set(self, key: str, value: float | str) -> None:
        self.values[key] = value

    def status(self, level: int, message: str) -> None:
        self.level, self.message = level, message

    def record(self, seconds: float, stamp_ns: int) -> None:
        self.count += 1
        self.total_s += seconds
        self.last_s = seconds
        self.max_s = max(self.max_s, seconds)
        self._stamp_ns = stamp_ns
        now = time.monotonic()
        if now - self._last_pub >= self.period_s:
            self.publish(now)

    def snapshot(self, now: float | None = None) -> dict[str, float | str]:
        elapsed = (now if now is not None else time.monotonic()) - self._t0
        vals: dict[str, float | str] = {
            "frames": self.count,
            "proc_ms_mean": 1e3 * self.total_s / self.count if self.count else 0.0,
            "proc_ms_max": 1e3 * self.max_s,
            "proc_ms_last": 1e3 * self.last_s,
            "rate_hz": self.count / elapsed if elapsed > 0 else 0.0,
        }
        vals.update(self.values)
        return vals

    def publish(self, now: float | None = None) -> None:
        if not self._node.context.ok():
            return  # shutting down after the context went: nothing can be sent any more
        now = now if now is not None else time.monotonic()
        self._last_pub = now
        self._pub.publish(diagnostics_msg(self._stamp_ns, self._node.get_fully_qualified_name(),
                                          self.level, self.message, self.snapshot(now)))
