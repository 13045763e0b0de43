"""bag_player -> bag_recorder over real DDS: in one process, across two processes, pacing, signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from bagfixtures import frame, image_stamp, make_bag
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_intrinsics, stamp_to_ns
from golf_msgs_py.image import image_to_array
from golf_tracking.bagio import BagReader
from golf_tracking.nodes.bag_player import BagPlayerNode
from golf_tracking.nodes.bag_recorder import BagRecorderNode
from golf_tracking.nodes.base import make_executor
from golf_tracking.pipeline import node_command

pytestmark = pytest.mark.dds
HERE = Path(__file__).parent


def _params(**kw: Any) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def _check_copy(src: Path, dst: Path, n: int) -> None:
    """Every image of src is in dst with the same header stamp and pixels."""
    with BagReader(dst) as r:
        images = r.read(contract.IMAGE.name)
        assert len(images) == n
        for i, (bag_t, msg) in enumerate(images):
            assert stamp_to_ns(msg.header.stamp) == image_stamp(i) == bag_t
            np.testing.assert_array_equal(image_to_array(msg), frame(i))
        (_, info), = r.read(contract.CAMERA_INFO.name)
        assert msg_to_intrinsics(info).width == 64
        with BagReader(src) as s:
            raw_in = [d for *_, d in s.messages([contract.IMAGE.name])]
        assert [d for *_, d in r.messages([contract.IMAGE.name])] == raw_in  # byte-identical CDR


#: Seconds a wait may take before the test calls it a hang; waits return as soon as their condition
#: holds, so only a hang reaches it (the runs below take 0.1-2 s on an idle machine).
HANG_S = 120.0


def _spin_pair(ctx: Context, player: BagPlayerNode, rec: BagRecorderNode, kind: str = "single",
               timeout: float = HANG_S) -> None:
    ex = make_executor(ctx, kind)
    ex.add_node(rec)
    ex.add_node(player)
    try:
        ex.spin_until_future_complete(player.done, timeout_sec=timeout)
        ex.spin_until_future_complete(rec.done, timeout_sec=timeout)
    finally:
        ex.shutdown()


@pytest.mark.parametrize("kind", ["single", "events"])
def test_in_process_lossless(tmp_path: Path, kind: str) -> None:
    src = make_bag(tmp_path / "in", n=40)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=11)
    try:
        rec = BagRecorderNode(context=ctx, parameter_overrides=_params(
            output=str(tmp_path / "out"), offline=True,
            topics=[contract.IMAGE.name, contract.CAMERA_INFO.name, contract.DIAGNOSTICS.name],
            expect_topics=[contract.IMAGE.name], expect_count=40))
        player = BagPlayerNode(context=ctx, parameter_overrides=_params(
            bag=str(src), rate=0.0, offline=True, wait_subscribers=1))
        _spin_pair(ctx, player, rec, kind)
        assert player.done.result()["published"][contract.IMAGE.name] == 40
        assert rec.done.done() and rec.counts[contract.IMAGE.name] == 40
        player.destroy_node()
        rec.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    _check_copy(src, tmp_path / "out", 40)
    with BagReader(tmp_path / "out") as r:
        (_, eos), = r.read(contract.DIAGNOSTICS.name)
    st = eos.status[0]
    assert st.name == contract.END_OF_STREAM and st.message == "end of stream"
    assert {kv.key: kv.value for kv in st.values} == {"images": "40",
                                                       "last_image_stamp_ns": str(image_stamp(39))}


def test_rate_topics_offset_clock(tmp_path: Path) -> None:
    """rate 1.0 takes real time; topic filter, start offset and /clock are honoured."""
    src = make_bag(tmp_path / "in", n=12)  # 12 frames at 30 fps = 0.37 s
    ctx = Context()
    rclpy.init(context=ctx, domain_id=11)
    try:
        rec = BagRecorderNode(context=ctx, parameter_overrides=_params(
            output=str(tmp_path / "out"), offline=True,
            topics=[contract.IMAGE.name, contract.CAMERA_INFO.name, contract.BACKGROUND.name],
            expect_topics=[contract.IMAGE.name], expect_count=9))
        player = BagPlayerNode(context=ctx, parameter_overrides=_params(
            bag=str(src), rate=1.0, offline=True, wait_subscribers=1,
            topics=[contract.IMAGE.name], start_offset=0.1, publish_clock=True))
        t = time.monotonic()
        _spin_pair(ctx, player, rec)
        ex = make_executor(ctx)
        ex.add_node(rec)
        end = time.monotonic() + HANG_S
        while rec.counts[contract.IMAGE.name] < 9 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        elapsed = time.monotonic() - t
        # frames 3..11 (stamps >= start + 0.1 s): 8 intervals of 1/30 s at real time
        assert rec.counts == {contract.IMAGE.name: 9, contract.CAMERA_INFO.name: 0,
                              contract.BACKGROUND.name: 0}
        assert elapsed >= 8 / 30
        assert player._last_clock == image_stamp(11)
        player.destroy_node()
        rec.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_loop_replays_until_stopped(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=4)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=11)
    try:
        player = BagPlayerNode(context=ctx, parameter_overrides=_params(
            bag=str(src), rate=0.0, loop=True, topics=[contract.IMAGE.name]))
        seen: list[int] = []
        orig = player._publish

        def spy(topic: str, stamp: int, data: bytes) -> None:
            seen.append(stamp)
            orig(topic, stamp, data)

        player._publish = spy  # type: ignore[method-assign]
        ex = make_executor(ctx)
        ex.add_node(player)
        end = time.monotonic() + HANG_S
        while len(seen) < 10 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        assert not player.done.done()  # a looping player never finishes by itself
        assert seen[:10] == [image_stamp(i % 4) for i in range(10)]
        player.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_pacing_bounds_the_lead(tmp_path: Path) -> None:
    """A slow node on the same executor: the player never runs more than max_lead images ahead."""
    sys.path.insert(0, str(HERE))
    from fake_nodes import FakeMaskNode

    src = make_bag(tmp_path / "in", n=15)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=11)
    try:
        slow = FakeMaskNode(context=ctx, parameter_overrides=_params(offline=True, delay_s=0.01))
        player = BagPlayerNode(context=ctx, parameter_overrides=_params(
            bag=str(src), rate=0.0, offline=True, wait_subscribers=1, max_lead=2,
            pace_topics=[contract.FOREGROUND_MASK.name]))
        leads: list[int] = []
        orig = player._publish

        def spy(topic: str, stamp: int, data: bytes) -> None:
            if topic == contract.IMAGE.name:
                leads.append(len(player.image_stamps) - player.pace_counts[
                    contract.FOREGROUND_MASK.name])
            orig(topic, stamp, data)

        player._publish = spy  # type: ignore[method-assign]
        ex = make_executor(ctx)
        ex.add_node(slow)
        ex.add_node(player)
        ex.spin_until_future_complete(player.done, timeout_sec=HANG_S)
        end = time.monotonic() + HANG_S
        while len(slow.received) < 15 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        assert player.done.result()["pace_timeouts"] == 0
        assert len(leads) == 15 and max(leads) <= 2
        assert slow.received == [image_stamp(i) for i in range(15)]
        slow.destroy_node()
        player.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


class _Output:
    """A process's merged stdout / stderr, read by a thread; ``wait_for`` polls it for a text."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self._chunks: list[bytes] = []
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        fd = proc.stdout.fileno()
        for chunk in iter(lambda: os.read(fd, 4096), b""):
            self._chunks.append(chunk)

    def text(self) -> str:
        return b"".join(self._chunks).decode(errors="replace")

    def wait_for(self, text: str, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while text not in self.text():
            if time.monotonic() > end:
                return False
            time.sleep(0.05)
        return True


def _node_proc(module: str, params: dict[str, Any], domain: int) -> subprocess.Popen[bytes]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen(node_command(module, params), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)


def test_two_processes(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=30)
    rec = _node_proc("golf_tracking.nodes.bag_recorder", {
        "output": str(tmp_path / "out"), "offline": True, "storage": "sqlite3",
        "topics": [contract.IMAGE.name, contract.CAMERA_INFO.name],
        "expect_topics": [contract.IMAGE.name], "expect_count": 30}, 12)
    player = _node_proc("golf_tracking.nodes.bag_player", {
        "bag": str(src), "rate": 0.0, "offline": True, "wait_subscribers": 1}, 12)
    try:
        assert player.wait(timeout=HANG_S) == 0, player.stdout.read().decode()  # type: ignore[union-attr]
        assert rec.wait(timeout=HANG_S) == 0, rec.stdout.read().decode()  # type: ignore[union-attr]
    finally:
        for p in (player, rec):
            if p.poll() is None:
                p.kill()
    _check_copy(src, tmp_path / "out", 30)
    with BagReader(tmp_path / "out") as r:
        assert r.storage == "sqlite3"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_recorder_flushes_on_signal(tmp_path: Path, sig: signal.Signals) -> None:
    src = make_bag(tmp_path / "in", n=10)
    # progress on: the recorder prints its image count, so the signal is sent once all 10 are in
    # (the player's exit only says the recorder's DDS reader has them, not that they were written)
    rec = _node_proc("golf_tracking.nodes.bag_recorder", {
        "output": str(tmp_path / "out"), "offline": True, "progress": True,
        "topics": [contract.IMAGE.name, contract.CAMERA_INFO.name],
        "expect_topics": [contract.IMAGE.name]}, 13)
    lines = _Output(rec)
    player = _node_proc("golf_tracking.nodes.bag_player", {
        "bag": str(src), "rate": 0.0, "offline": True, "wait_subscribers": 1}, 13)
    try:
        assert player.wait(timeout=HANG_S) == 0
        assert lines.wait_for("] 10 frames", HANG_S), lines.text()
        rec.send_signal(sig)
        assert rec.wait(timeout=HANG_S) == 0, lines.text()
    finally:
        for p in (player, rec):
            if p.poll() is None:
                p.kill()
    _check_copy(src, tmp_path / "out", 10)  # metadata.yaml written: the bag is complete


def test_bad_parameters_exit_nonzero(tmp_path: Path) -> None:
    p = _node_proc("golf_tracking.nodes.bag_player", {"bag": str(tmp_path / "missing")}, 14)
    out = p.communicate(timeout=HANG_S)[0].decode()
    assert p.returncode == 1 and "missing does not exist" in out
    src = make_bag(tmp_path / "in", n=1)
    p = _node_proc("golf_tracking.nodes.bag_player", {"bag": str(src), "topics": ["/nope"]}, 14)
    out = p.communicate(timeout=HANG_S)[0].decode()
    assert p.returncode == 1 and "no topic /nope" in out
    p = _node_proc("golf_tracking.nodes.bag_player", {"bag": str(src), "rate": -1.0}, 14)
    out = p.communicate(timeout=HANG_S)[0].decode()
    assert p.returncode == 1 and "parameter 'rate'" in out and "allowed: [0.0, 1000.0]" in out
    p = _node_proc("golf_tracking.nodes.bag_recorder", {"output": str(tmp_path / "o"),
                                                        "storage": "zip"}, 14)
    out = p.communicate(timeout=HANG_S)[0].decode()
    assert p.returncode == 1 and "'zip' is not one of ('mcap', 'sqlite3')" in out
