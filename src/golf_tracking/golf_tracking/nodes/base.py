"""The node base and the plumbing every node shares: process entry point, parameters, diagnostics.

Every node module has one :class:`GolfNode` subclass with the constructor
``XNode(*, context=None, parameter_overrides=None)`` and ``main(args=None)`` that calls
:func:`run_node`. The base owns the node's :class:`Diagnostics` (``self.diag``), declares parameters
from a config class (:meth:`GolfNode.declare_config`), reports parameter overrides that no declaration
used (a misspelt ``-p name:=...``), and on ``destroy_node`` calls the subclass's :meth:`GolfNode.flush`
(publish what it holds back), publishes the final diagnostics, then destroys the node.

A node that finishes on its own (the bag player) exposes ``done`` (an ``rclpy.task.Future``) and
optionally ``exit_code``; :func:`run_node` then spins until it completes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from types import FrameType
from typing import Any, TypeVar, cast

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
from golf_tracking.core.config import Setting, settings_of

__all__ = ["EXECUTORS", "STRING_ARRAY", "Diagnostics", "GolfNode", "declare_param", "make_executor",
           "run_node"]

N = TypeVar("N", bound=Node)
C = TypeVar("C")

EXECUTORS = ("single", "events")
STRING_ARRAY = ParameterType.PARAMETER_STRING_ARRAY
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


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
                raise done.exception()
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
        self.invalid_frames = 0
        self._stamp_ns = 0
        self.cpu_s = 0.0
        self.cpu_frames = 0
        self._cpu0: float | None = None
        self._proc_first: float | None = None
        self._proc_last = 0.0
        self._t0 = time.monotonic()
        self._last_pub = self._t0

    def set(self, key: str, value: float | str) -> None:
        """Report ``value`` under ``key`` from now on."""
        self.values[key] = value

    def status(self, level: int, message: str) -> None:
        """Set the status level (0 ok, 1 warn, 2 error) and message."""
        self.level, self.message = level, message

    def invalid(self, stamp_ns: int, reason: str, level: int = 2) -> None:
        """Report that the frame stamped ``stamp_ns`` (ns) could not be processed and was published
        marked invalid (NaN / confidence 0 / empty mask): counted in ``invalid_frames``, the reason in
        the status message and ``last_invalid``, published at once so the reason travels with the frame.
        """
        self.invalid_frames += 1
        self.values["invalid_frames"] = self.invalid_frames
        self.values["last_invalid"] = reason
        self._stamp_ns = stamp_ns
        self.status(level, f"frame {stamp_ns} invalid: {reason}")
        self.publish()

    def start(self) -> None:
        """Mark the start of one frame's processing: the next :meth:`record` also counts the CPU time
        of this thread since then (``cpu_ms_mean``; wall time on a loaded machine is not CPU)."""
        self._cpu0 = time.thread_time()

    def record(self, seconds: float, stamp_ns: int) -> None:
        """Count one frame processed in ``seconds`` (wall) with header stamp ``stamp_ns`` (ns)."""
        if self._cpu0 is not None:
            self.cpu_s += time.thread_time() - self._cpu0
            self.cpu_frames += 1
            self._cpu0 = None
        self._proc_last = time.process_time()
        if self._proc_first is None:
            self._proc_first = self._proc_last
        self.count += 1
        self.total_s += seconds
        self.last_s = seconds
        self.max_s = max(self.max_s, seconds)
        self._stamp_ns = stamp_ns
        now = time.monotonic()
        if now - self._last_pub >= self.period_s:
            self.publish(now)

    def tick(self) -> None:
        """Publish now if ``period_s`` has passed since the last message (values changed without a
        frame being recorded, e.g. frames dropped)."""
        now = time.monotonic()
        if now - self._last_pub >= self.period_s:
            self.publish(now)

    def snapshot(self, now: float | None = None) -> dict[str, float | str]:
        """The values published now (``now``: time.monotonic(), s)."""
        elapsed = (now if now is not None else time.monotonic()) - self._t0
        vals: dict[str, float | str] = {
            "frames": self.count,
            "proc_ms_mean": 1e3 * self.total_s / self.count if self.count else 0.0,
            "proc_ms_max": 1e3 * self.max_s,
            "proc_ms_last": 1e3 * self.last_s,
            "rate_hz": self.count / elapsed if elapsed > 0 else 0.0,
        }
        if self.cpu_frames:
            vals["cpu_ms_mean"] = 1e3 * self.cpu_s / self.cpu_frames
        vals["pid"] = float(os.getpid())  # nodes sharing a process report the same process CPU
        if self._proc_first is not None and self.count > 1:
            # CPU of the whole process (every thread, transport included) per frame after the first
            vals["process_cpu_ms"] = 1e3 * (self._proc_last - self._proc_first) / (self.count - 1)
        vals.update(self.values)
        return vals

    def publish(self, now: float | None = None) -> None:
        """Publish the statistics now (nothing once the context is shut down)."""
        if not self._node.context.ok():
            return  # shutting down after the context went: nothing can be sent any more
        now = now if now is not None else time.monotonic()
        self._last_pub = now
        self._pub.publish(diagnostics_msg(self._stamp_ns, self._node.get_fully_qualified_name(),
                                          self.level, self.message, self.snapshot(now)))


_ARRAY_TYPES = (ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
                ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY)


def _array_type(default: Any) -> int | None:
    """The ParameterType of an array parameter whose elements are like ``default``'s (a non-empty tuple);
    None when that cannot be told."""
    if not isinstance(default, tuple) or not default:
        return None
    first = default[0]
    if isinstance(first, bool):
        return int(ParameterType.PARAMETER_BOOL_ARRAY)
    if isinstance(first, int):
        return int(ParameterType.PARAMETER_INTEGER_ARRAY)
    if isinstance(first, float):
        return int(ParameterType.PARAMETER_DOUBLE_ARRAY)
    if isinstance(first, str):
        return int(ParameterType.PARAMETER_STRING_ARRAY)
    return None


def _descriptor_for(s: Setting) -> dict[str, Any]:
    """declare_param keyword arguments for one config setting (ranges open where ``s`` is)."""
    kw: dict[str, Any] = {"read_only": s.read_only, "choices": s.choices}
    if isinstance(s.default, bool) or (s.lo is None and s.hi is None):
        pass
    elif isinstance(s.default, int):
        kw["int_range"] = (int(s.lo) if s.lo is not None else _INT64_MIN,
                           int(s.hi) if s.hi is not None else _INT64_MAX, 1)
    elif isinstance(s.default, float):
        kw["float_range"] = (float(s.lo) if s.lo is not None else -math.inf,
                             float(s.hi) if s.hi is not None else math.inf, 0.0)
    return kw


class _ReportsUnknownOverrides(type):
    """Metaclass of :class:`GolfNode`: once a node is fully constructed (every parameter declared),
    the overrides that no declaration used are reported."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        node = super().__call__(*args, **kwargs)
        node.report_unknown_overrides()
        return node


class GolfNode(Node, metaclass=_ReportsUnknownOverrides):
    """Base of every node of the suite (see the module docstring).

    ``diagnostics_period_s`` is the shortest wall time between two periodic diagnostics messages;
    None = the node publishes no diagnostics (bag player and recorder) and ``diag`` raises.
    """

    def __init__(self, name: str, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None,
                 diagnostics_period_s: float | None = 1.0) -> None:
        super().__init__(name, context=context, parameter_overrides=parameter_overrides)
        self._diag = Diagnostics(self, diagnostics_period_s) if diagnostics_period_s is not None else None

    @property
    def diag(self) -> Diagnostics:
        """The node's processing statistics on /diagnostics."""
        if self._diag is None:
            raise RuntimeError(f"node {self.get_name()!r} publishes no diagnostics")
        return self._diag

    def now_ns(self) -> int:
        """The node's clock (ROS time: sim time with use_sim_time), ns."""
        return int(self.get_clock().now().nanoseconds)

    def declare_settings(self, config_cls: type, *, defaults: Mapping[str, Any] | None = None,
                         types: Mapping[str, int] | None = None,
                         descriptions: Mapping[str, str] | None = None,
                         skip: Collection[str] = ()) -> dict[str, Any]:
        """Declare one parameter per :func:`~golf_tracking.core.config.settings_of` entry of the
        dataclass ``config_cls`` (its description, range, choices and read_only), except the fields in
        ``skip``, and return the values read by field name (tuple settings read back as tuples).

        ``defaults`` replaces a setting's default for this node (by field name), ``descriptions`` its
        description (what the setting means in this node); ``types`` gives the ``ParameterType`` of a
        setting whose default is None. An empty tuple default takes its array type
        from the config's own (non-empty) default. A value outside a setting's range or choices raises
        ValueError naming the parameter and the node.
        """
        defaults = defaults or {}
        types = types or {}
        descriptions = descriptions or {}
        names = {s.name for s in settings_of(config_cls)}
        unknown = sorted((set(defaults) | set(types) | set(descriptions)) - names)
        if unknown:
            raise TypeError(f"declare_settings({config_cls.__name__}): no settings {unknown}")
        values: dict[str, Any] = {}
        for s in settings_of(config_cls):
            if s.name in skip:
                continue
            default = defaults.get(s.name, s.default)
            param_type = types.get(s.name)
            if param_type is None and isinstance(default, tuple) and not default:
                param_type = _array_type(s.default)
                if param_type is None:
                    raise TypeError(f"{config_cls.__name__}.{s.name}: an empty tuple default has no "
                                    "parameter type")
            is_array = isinstance(default, tuple) or param_type in _ARRAY_TYPES
            given = list(default) if isinstance(default, tuple) else default
            value = declare_param(self, s.param_name, given, descriptions.get(s.name, s.description),
                                  param_type=param_type, **_descriptor_for(s))
            if is_array:
                value = tuple(value)
            try:
                s.check(value)
            except ValueError as exc:
                raise ValueError(f"parameter of node {self.get_name()!r}: {exc}") from None
            values[s.name] = value
        return values

    def declare_config(self, config_cls: type[C], *, base: C | None = None,
                       defaults: Mapping[str, Any] | None = None,
                       descriptions: Mapping[str, str] | None = None, **fixed: Any) -> C:
        """Declare the settings of the frozen dataclass ``config_cls`` (:meth:`declare_settings`), except
        the fields given in ``fixed``, and return the config built from the values read and ``fixed``.

        ``base`` (an instance of ``config_cls``) gives the parameters' defaults and the values of the
        fields that are not settings (a config nested in another with defaults of its own, e.g.
        ``FitConfig().solver``); without it they are the class's. ``defaults`` and ``descriptions``
        replace single defaults and descriptions (:meth:`declare_settings`). A value the config
        rejects raises ValueError naming the node.
        """
        fields = {f.name for f in dataclasses.fields(cast(Any, config_cls))}
        unknown = sorted(set(fixed) - fields)
        if unknown:
            raise TypeError(f"declare_config({config_cls.__name__}): no fields {unknown}")
        node_defaults = dict(defaults or {})
        if base is not None:
            for s in settings_of(config_cls):
                node_defaults.setdefault(s.name, getattr(base, s.name))
        values = self.declare_settings(config_cls, defaults=node_defaults, descriptions=descriptions,
                                       skip=set(fixed))
        try:
            if base is not None:
                return cast(C, dataclasses.replace(cast(Any, base), **values, **fixed))
            return config_cls(**values, **fixed)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"parameters of node {self.get_name()!r}: {exc}") from None

    def unknown_overrides(self) -> list[str]:
        """Names of the parameter overrides (``-p name:=value``, ``parameter_overrides``) that no
        declaration used, sorted."""
        return sorted(n for n in self._parameter_overrides if not self.has_parameter(n))

    def report_unknown_overrides(self) -> list[str]:
        """Log an error naming the node and each unknown override (called once the node is built);
        returns the names."""
        unknown = self.unknown_overrides()
        if unknown:
            declared = ", ".join(sorted(self._parameters))
            self.get_logger().error(f"node {self.get_name()!r}: unknown parameter(s) {', '.join(unknown)} "
                                    f"ignored (misspelt?); it declares: {declared}")
        return unknown

    def flush(self) -> None:
        """Publish whatever the node holds back (end of stream, shutdown). Subclasses override."""

    def destroy_node(self) -> None:
        """Flush, publish the final diagnostics, destroy. Nothing computed is lost, and a context that
        is already shut down (nothing can be sent any more) does not stop the destruction."""
        try:
            self.flush()
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass
        if self._diag is not None:
            try:
                self._diag.publish()
            except Exception:  # noqa: BLE001 - idem
                pass
        super().destroy_node()
