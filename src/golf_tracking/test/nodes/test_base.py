"""nodes/base.py: the node base (config parameters, unknown overrides, flush on destroy), parameter
declaration and validation, diagnostics, run_node exit codes."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import private_context
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import stamp_to_ns
from golf_tracking.core.config import setting
from golf_tracking.nodes.base import (
    STRING_ARRAY,
    Diagnostics,
    GolfNode,
    declare_param,
    make_executor,
)

pytestmark = pytest.mark.dds


@pytest.fixture
def ctx() -> Iterator[Context]:
    with private_context(16) as c:
        yield c


def _node(ctx: Context, **overrides: Any) -> Node:
    return Node("t", context=ctx,
                parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_declare_defaults_and_descriptor(ctx: Context) -> None:
    n = _node(ctx)
    assert declare_param(n, "gain", 0.5, "a gain", float_range=(0.0, 1.0, 0.0)) == 0.5
    assert declare_param(n, "names", [], "names", param_type=STRING_ARRAY) == []
    assert declare_param(n, "mode", "a", "mode", choices=("a", "b"), read_only=True) == "a"
    d = n.describe_parameter("gain")
    assert d.description == "a gain" and d.floating_point_range[0].to_value == 1.0
    assert n.describe_parameter("mode").read_only
    n.destroy_node()


def test_overrides_validated(ctx: Context) -> None:
    n = _node(ctx, gain=2, k=7, names=["x", "y"])
    assert declare_param(n, "gain", 0.5, "g", float_range=(0.0, 5.0, 0.0)) == 2.0  # int -> float
    assert declare_param(n, "names", [], "n", param_type=STRING_ARRAY) == ["x", "y"]
    with pytest.raises(ValueError, match=r"parameter 'k' of node 't': invalid value 7 "
                                         r"\(allowed: \[0, 5\]\)"):
        declare_param(n, "k", 1, "k", int_range=(0, 5, 1))
    n.destroy_node()
    n = _node(ctx, gain=9.0, mode="z", flag="yes")
    with pytest.raises(ValueError, match=r"'gain'.*9.0.*allowed: \[0.0, 1.0\]"):
        declare_param(n, "gain", 0.5, "g", float_range=(0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match=r"'mode' of node 't': 'z' is not one of \('a', 'b'\)"):
        declare_param(n, "mode", "a", "m", choices=("a", "b"))
    with pytest.raises(ValueError, match="'flag'"):
        declare_param(n, "flag", False, "f")
    n.destroy_node()


def test_diagnostics(ctx: Context) -> None:
    n = _node(ctx)
    got: list[DiagnosticArray] = []
    n.create_subscription(DiagnosticArray, contract.DIAGNOSTICS.name, got.append, 10)
    diag = Diagnostics(n, period_s=3600.0)
    for i, s in enumerate((0.010, 0.030, 0.020)):
        diag.record(s, 1000 + i)
    diag.set("detections", 2.0)
    diag.status(1, "club lost")
    snap = diag.snapshot()
    assert snap["frames"] == 3 and snap["proc_ms_mean"] == pytest.approx(20.0)
    assert snap["proc_ms_max"] == pytest.approx(30.0) and snap["proc_ms_last"] == pytest.approx(20.0)
    diag.publish()
    ex = make_executor(ctx)
    ex.add_node(n)
    for _ in range(50):
        if got:
            break
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    assert len(got) == 1  # the long period suppressed the per-record publishes
    st = got[0].status[0]
    assert stamp_to_ns(got[0].header.stamp) == 1002 and st.message == "club lost"
    assert {kv.key: kv.value for kv in st.values}["detections"] == "2"
    n.destroy_node()


def test_run_node_bad_parameter_exit_code() -> None:
    code = ("import sys; from golf_tracking.nodes.bag_recorder import main; sys.exit(main())")
    p = subprocess.run([sys.executable, "-c", code, "--ros-args", "-p", "queue_depth:=0"],
                       capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, ROS_DOMAIN_ID="16"))
    assert p.returncode == 1
    assert "error: parameter 'queue_depth' of node 'bag_recorder': invalid value 0" in p.stderr


@dataclass(frozen=True)
class _Config:
    gain: float = setting(0.5, "A gain", lo=0.0, hi=2.0)
    count: int = setting(3, "A count, frames", lo=1)
    mode: str = setting("a", "A mode", choices=("a", "b"), read_only=False)
    flag: bool = setting(True, "A flag")
    sizes: tuple[float, ...] = setting((1.0, 2.0), "Sizes, px", param="size_list")
    internal: int = 7  # not exposed

    def __post_init__(self) -> None:
        if self.count > 100 and self.gain > 1.0:
            raise ValueError("count > 100 needs gain <= 1")


class _Node(GolfNode):
    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("t_base", context=context, parameter_overrides=parameter_overrides)
        self.config = self.declare_config(_Config, flag=False)
        self.flushed = 0

    def flush(self) -> None:
        self.flushed += 1
        self.diag.set("flushed", float(self.flushed))


def _base_node(ctx: Context, **overrides: Any) -> _Node:
    return _Node(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_declare_config_descriptors_and_values(ctx: Context) -> None:
    n = _base_node(ctx, gain=2, size_list=[3.0])
    assert n.config == _Config(gain=2.0, count=3, mode="a", flag=False, sizes=(3.0,))
    assert not n.has_parameter("flag") and not n.has_parameter("internal")  # fixed / not a setting
    gain = n.describe_parameter("gain")
    assert gain.description == "A gain" and gain.read_only
    assert (gain.floating_point_range[0].from_value, gain.floating_point_range[0].to_value) == (0.0, 2.0)
    count = n.describe_parameter("count").integer_range[0]
    assert count.from_value == 1 and count.to_value == 2**63 - 1 and count.step == 1
    mode = n.describe_parameter("mode")
    assert not mode.read_only and "one of: a, b" in mode.additional_constraints
    assert n.describe_parameter("size_list").description == "Sizes, px"
    n.destroy_node()


@pytest.mark.parametrize(("overrides", "pattern"), [
    ({"gain": 2.5}, r"parameter 'gain' of node 't_base': invalid value 2.5 \(allowed: \[0.0, 2.0\]\)"),
    ({"count": 0}, r"parameter 'count' of node 't_base': invalid value 0"),
    ({"mode": "c"}, r"parameter 'mode' of node 't_base': 'c' is not one of \('a', 'b'\)"),
    ({"count": 200, "gain": 1.5}, r"node 't_base'.*count > 100 needs gain <= 1"),
])
def test_declare_config_bad_values_raise_naming_the_parameter(ctx: Context, overrides: dict[str, Any],
                                                              pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        _base_node(ctx, **overrides)


def test_declare_config_rejects_unknown_fixed_fields(ctx: Context) -> None:
    n = GolfNode("t_fixed", context=ctx)
    with pytest.raises(TypeError, match=r"no fields \['gian'\]"):
        n.declare_config(_Config, gian=1.0)
    n.destroy_node()


@dataclass(frozen=True)
class _Outer:
    inner: _Config = _Config(gain=1.5, internal=9)  # a nested config with defaults of its own
    root: tuple[float, ...] | None = setting(None, "A pose (empty = automatic)")


def test_declare_config_from_a_base_instance(ctx: Context) -> None:
    n = GolfNode("t_nested", context=ctx, parameter_overrides=[Parameter("count", value=5)])
    inner = n.declare_config(_Config, base=_Outer().inner, descriptions={"gain": "The inner gain"})
    assert inner == _Config(gain=1.5, count=5, internal=9)  # defaults and non-settings from base
    assert n.get_parameter("gain").value == 1.5
    assert n.describe_parameter("gain").description == "The inner gain"
    n.destroy_node()


def test_declare_settings_node_defaults_and_types(ctx: Context) -> None:
    n = GolfNode("t_settings", context=ctx, parameter_overrides=[Parameter("mode", value="b")])
    values = n.declare_settings(_Config, defaults={"sizes": ()}, skip={"flag"})
    assert values == {"gain": 0.5, "count": 3, "mode": "b", "sizes": ()}
    assert n.describe_parameter("size_list").type == ParameterType.PARAMETER_DOUBLE_ARRAY  # from (1.0, 2.0)
    root = n.declare_settings(_Outer, defaults={"root": ()},
                              types={"root": ParameterType.PARAMETER_DOUBLE_ARRAY})
    assert root == {"root": ()}
    with pytest.raises(TypeError, match=r"no settings \['gian'\]"):
        n.declare_settings(_Config, defaults={"gian": 1.0})
    n.destroy_node()


def test_unknown_override_is_reported(ctx: Context) -> None:
    n = _base_node(ctx, gian=1.0, count=4)
    assert n.unknown_overrides() == ["gian"]
    assert n.report_unknown_overrides() == ["gian"]
    n.destroy_node()
    clean = _base_node(ctx, count=4)
    assert clean.unknown_overrides() == []
    clean.destroy_node()


def test_misspelt_parameter_named_on_stderr() -> None:
    code = ("import sys; from golf_tracking.nodes.swing_metrics import SwingMetricsNode; "
            "from golf_tracking.nodes.base import run_node; import rclpy; "
            "rclpy.init(args=sys.argv); n = SwingMetricsNode(); n.destroy_node(); rclpy.shutdown()")
    p = subprocess.run([sys.executable, "-c", code, "--ros-args", "-p", "max_frame:=10"],
                       capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, ROS_DOMAIN_ID="16"))
    assert p.returncode == 0, p.stderr
    assert "node 'swing_metrics': unknown parameter(s) max_frame ignored" in p.stderr


def test_destroy_flushes_then_publishes_final_diagnostics(ctx: Context) -> None:
    n = _base_node(ctx)
    io = _node(ctx)
    got: list[DiagnosticArray] = []
    io.create_subscription(DiagnosticArray, contract.DIAGNOSTICS.name, got.append, 10)
    ex = make_executor(ctx)
    ex.add_node(io)
    ex.add_node(n)
    ex.spin_once(timeout_sec=0.1)
    ex.remove_node(n)
    n.destroy_node()
    assert n.flushed == 1
    for _ in range(50):
        if got:
            break
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    (status,) = got[-1].status
    assert status.name.endswith("t_base")
    assert {kv.key: kv.value for kv in status.values}["flushed"] == "1"
    io.destroy_node()


def test_node_without_diagnostics(ctx: Context) -> None:
    n = GolfNode("t_quiet", context=ctx, diagnostics_period_s=None)
    with pytest.raises(RuntimeError, match="publishes no diagnostics"):
        _ = n.diag
    assert isinstance(n.now_ns(), int)
    n.destroy_node()
