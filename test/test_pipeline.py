"""golf-swing track's engine: lossless, deterministic runs of a graph in one process and in several."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagfixtures import frame, image_stamp, make_bag

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_keypoints, stamp_to_ns
from golf_msgs_py.image import image_to_array
from golf_tracking import swing_json
from golf_tracking.bagio import BagError, BagReader
from golf_tracking.graph import GraphNode
from golf_tracking.pipeline import PipelineError, node_command, run_graph

pytestmark = pytest.mark.dds
HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
FAKE = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name)]
#: Seconds after which a wait is a hang (waits end as soon as their condition holds).
HANG_S = 300.0


def _check_fake_outputs(result: Path, n: int) -> None:
    from fake_nodes import expected_outputs

    with BagReader(result) as r:
        masks = r.read(contract.FOREGROUND_MASK.name)
        clubs = r.read(contract.CLUB.name)
        assert contract.IMAGE.name not in r.topics()  # inputs are not copied by default
    assert len(masks) == len(clubs) == n
    for i in range(n):
        mask, uv = expected_outputs(frame(i))
        assert stamp_to_ns(masks[i][1].header.stamp) == image_stamp(i)
        np.testing.assert_array_equal(image_to_array(masks[i][1]), mask)
        kp = msg_to_keypoints(clubs[i][1])
        assert kp.stamp_ns == image_stamp(i)
        np.testing.assert_array_equal(kp.uv, uv)


def test_in_process_graph_is_lossless_and_deterministic(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=25)
    outs = []
    for k in range(2):
        res = run_graph(src, tmp_path / f"out{k}", nodes=FAKE, progress=False,
                        executor=("single", "events")[k])
        assert res.frames == 25 and res.pace_timeouts == 0
        assert res.counts[contract.FOREGROUND_MASK.name] == 25
        _check_fake_outputs(res.result_bag, 25)
        outs.append(swing_json.write(res.result_bag, tmp_path / f"swing{k}.json", "in",
                                     swing_json.input_stamps(src)))
    assert (tmp_path / "swing0.json").read_bytes() == (tmp_path / "swing1.json").read_bytes()
    data = outs[0]
    assert data["frames"] == 25 and data["fps"] == 30.0
    from fake_nodes import expected_outputs

    _, uv = expected_outputs(frame(7))
    assert data["per_frame"][7]["hands_px"] == uv[0].tolist()
    assert data["per_frame"][7]["club_px"] == uv.tolist()


def test_processes_graph_is_lossless(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=20)
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = str(HERE) + (os.pathsep + old if old else "")
    try:
        res = run_graph(src, tmp_path / "out", processes=True, nodes=FAKE, progress=False,
                        domain_id=15)
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH")
        else:
            os.environ["PYTHONPATH"] = old
    assert res.mode == "processes" and res.frames == 20
    _check_fake_outputs(res.result_bag, 20)


def test_empty_graph_replays_images(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=10)
    res = run_graph(src, tmp_path / "out", nodes=[], progress=False)
    with BagReader(res.result_bag) as r:
        assert r.topics()[contract.IMAGE.name][1] == 10
    # rerun into the same directory replaces the old result bag
    res = run_graph(src, tmp_path / "out", nodes=[], progress=False)
    assert res.counts[contract.IMAGE.name] == 10


def test_refuses_to_replace_foreign_result(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=2)
    (tmp_path / "out" / "result").mkdir(parents=True)
    (tmp_path / "out" / "result" / "notes.txt").write_text("mine")
    with pytest.raises(PipelineError, match="not a result bag"):
        run_graph(src, tmp_path / "out", nodes=[], progress=False)
    assert (tmp_path / "out" / "result" / "notes.txt").read_text() == "mine"


def test_input_without_images(tmp_path: Path) -> None:
    from sensor_msgs.msg import JointState

    from golf_tracking.bagio import BagWriter

    with BagWriter(tmp_path / "in") as w:
        w.write(contract.CLUB.name, JointState(), 1)
    with pytest.raises(BagError, match="has no /camera/image_raw topic"):
        run_graph(tmp_path / "in", tmp_path / "out", nodes=[], progress=False)


def test_swing_json_from_all_topics(tmp_path: Path) -> None:
    """Every field of the schema, from a hand-made result bag."""
    from golf_msgs_py.convert import (
        keypoints_to_msg,
        phase_to_msg,
        points3d_to_msg,
        scalars_to_msg,
    )
    from golf_msgs_py.types import Keypoints, NamedScalars, PhaseEvent, Points3D
    from golf_tracking.bagio import BagWriter

    s = [image_stamp(i) for i in range(3)]
    cam = contract.CAMERA_FRAME
    with BagWriter(tmp_path / "r") as w:
        for i, st in enumerate(s):
            club = np.array([[10.0 + i, 20.0], [30.0, 40.123456]])
            conf = np.array([1.0, 0.0 if i == 2 else 0.8])
            w.write(contract.CLUB.name, keypoints_to_msg(
                Keypoints(st, cam, contract.CLUB_KEYPOINTS, club, conf)), st)
            j = np.array([[1.0, 2.0], [np.nan, np.nan]])
            w.write(contract.JOINTS_2D_TOPIC.name, keypoints_to_msg(
                Keypoints(st, cam, ("head", "left_knee"), j, np.array([0.9, 0.0]))), st)
        j3 = np.array([[0.1, 0.2, 3.0]])
        w.write(contract.JOINTS_3D.name, points3d_to_msg(Points3D(s[1], cam, j3)), s[1])
        w.write(contract.SWING_PHASE.name, phase_to_msg(PhaseEvent(s[2], "top", s[1] + 5)), s[2])
        w.write(contract.SWING_PHASE.name, phase_to_msg(PhaseEvent(s[2], "address", s[0])), s[2])
        w.write(contract.METRICS.name, scalars_to_msg(
            NamedScalars(s[2], contract.GOLFER_FRAME, ("tempo", "bad"), np.array([3.0, np.nan]))), s[2])
        w.write(contract.STROKE.name, scalars_to_msg(NamedScalars(
            s[2], cam, ("putt", "left_handed", "hand_rise", "forced", "cost/full_swing/right",
                        "cost/full_swing/left"), np.array([0.0, 1.0, 0.7123456, 0.0, 12.5, np.nan]))), s[2])
    data = swing_json.write(tmp_path / "r", tmp_path / "swing.json", "src")
    assert json.loads((tmp_path / "swing.json").read_text()) == data
    assert list(data) == list(swing_json.SCHEMA_KEYS)
    assert data["frames"] == 3 and data["fps"] == 30.0 and data["source"] == "src"
    assert data["phases"] == {"address": {"frame": 0, "stamp_ns": s[0]},
                              "top": {"frame": 1, "stamp_ns": s[1]}}
    f0, f1, f2 = data["per_frame"]
    assert list(f0) == list(swing_json.PER_FRAME_KEYS)
    assert f0["hands_px"] == [10.0, 20.0] and f0["club_px"] == [[10.0, 20.0], [30.0, 40.123]]
    assert f2["hands_px"] == [12.0, 20.0] and f2["club_px"] is None  # head not seen
    assert f0["joints_px"] == {"head": [1.0, 2.0]}  # the lost knee is left out
    assert f0["joints_3d"] is None and list(f1["joints_3d"].values()) == [[0.1, 0.2, 3.0]]
    assert data["metrics"] == {"tempo": 3.0, "bad": None}
    assert data["handedness"] == "left" and data["stroke"] == "swing"
    assert data["choice"] == {"costs": {"full_swing/right": 12.5, "full_swing/left": None},
                              "hand_rise": 0.712346, "forced": False}


class StallFreeClock:
    """``time`` for the recorder: real time, except that no step between two readings is longer than
    one of its 0.05 s ticks. Its idle timeout then counts the time it spent waiting, not the time a
    loaded machine kept the whole process off the CPU, so a stall cannot end a run early."""

    TICK_S = 0.05

    def __init__(self) -> None:
        self._real = time.monotonic()
        self._now = self._real

    def monotonic(self) -> float:
        real = time.monotonic()
        self._now += min(real - self._real, self.TICK_S)
        self._real = real
        return self._now

    def __getattr__(self, name: str) -> object:
        return getattr(time, name)


def test_lost_frames_are_reported_and_partial_result_kept(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from golf_tracking.cli import main

    # The recorder tells a lost frame from a late one by its idle timeout (1 s, ~15x the whole run
    # of 8 frames); its clock cannot jump over a stall of the process (StallFreeClock).
    monkeypatch.setattr("golf_tracking.nodes.bag_recorder.time", StallFreeClock())
    src = make_bag(tmp_path / "in", n=8)
    via_params = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name,
                            params=(("drop_every", 4),))]  # the row's params reach the node
    with pytest.raises(PipelineError, match=r"expected 8 .* got \{'/golf/foreground_mask': 6\}") as e:
        run_graph(src, tmp_path / "o1", nodes=via_params, progress=False, idle_timeout_s=1.0)
    assert e.value.result_bag is not None
    with BagReader(e.value.result_bag) as r:  # the 6 frames computed are kept
        assert r.topics()[contract.FOREGROUND_MASK.name][1] == 6
    lossy = [GraphNode("fake_nodes", "FakeLossyNode", contract.FOREGROUND_MASK.name)]
    monkeypatch.setattr("golf_tracking.pipeline.GRAPH_NODES", lossy)
    assert main(["track", str(src), "--out", str(tmp_path / "o2"), "--no-progress",
                 "--idle-timeout", "1"]) == 1
    assert "lost frames" in capsys.readouterr().err
    data = json.loads((tmp_path / "o2" / "swing.json").read_text())
    assert data["frames"] == 8
    assert sum(f["hands_px"] is not None for f in data["per_frame"]) == 6


def test_in_process_run_is_isolated_from_other_processes(tmp_path: Path) -> None:
    """Another player on the same domain (looping a different bag) must not leak into the run."""
    import subprocess

    other = make_bag(tmp_path / "other", n=5, h=16, w=16)
    env = dict(os.environ, ROS_DOMAIN_ID="18", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    intruder = subprocess.Popen(node_command("golf_tracking.nodes.bag_player", {
        "bag": str(other), "offline": True, "loop": True, "rate": 50.0}), env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = "18"
    try:
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node

        ctx = Context()  # a localhost observer: the intruder must be up and visible
        rclpy.init(context=ctx, domain_id=18)
        probe = Node("probe", context=ctx)
        end = time.monotonic() + HANG_S
        while probe.count_publishers(contract.IMAGE.name) < 1 and time.monotonic() < end:
            time.sleep(0.1)
        assert probe.count_publishers(contract.IMAGE.name) == 1, "intruder never came up"
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
        time.sleep(0.5)
        src = make_bag(tmp_path / "in", n=40)  # ~2 s of run: ample time to match an intruder
        slow = [GraphNode("fake_slow_nodes", "FakeSlowNode", contract.FOREGROUND_MASK.name)]
        res = run_graph(src, tmp_path / "out", nodes=slow, progress=False, record_images=True,
                        timeout_s=HANG_S)
    finally:
        intruder.terminate()
        intruder.wait(timeout=20)
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID")
        else:
            os.environ["ROS_DOMAIN_ID"] = old
    with BagReader(res.result_bag) as r:
        stamps = [s for s, _ in r.read(contract.IMAGE.name)]
    assert stamps == [image_stamp(i) for i in range(40)]
