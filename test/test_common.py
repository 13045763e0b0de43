"""nodes/common.py: parameter declaration and validation, diagnostics, run_node exit codes."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import stamp_to_ns
from golf_tracking.nodes.common import (
    STRING_ARRAY,
    Diagnostics,
    declare_param,
    make_executor,
)

pytestmark = pytest.mark.dds


@pytest.fixture
def ctx() -> Iterator[Context]:
    c = Context()
    rclpy.init(context=c, domain_id=16)
    yield c
    rclpy.try_shutdown(context=c)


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
