"""Process groups of --processes (node_group.process_groups), the player's restamping and a
live replay: the camera is not paced, the run ends by itself and reports what it published."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bagfixtures import make_bag
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image

from golf_msgs_py import contract
from golf_msgs_py.image import array_to_image, bgr_from_image
from golf_tracking.bagio import BagReader, cdr_header_stamp
from golf_tracking.graph import GRAPH_NODES, GraphNode
from golf_tracking.node_group import PROCESS_GROUPS, group_command, parse_spec, process_groups
from golf_tracking.nodes.bag_player import PlayClock, with_header_stamp
from golf_tracking.pipeline import run_live
from golf_tracking.swing_json import dropped_frames

HERE = Path(__file__).resolve().parent
FAKE = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name)]


def _members(names: list[str]) -> list[tuple[str, str, str, dict[str, object]]]:
    return [(n, f"mod.{n}", n.title(), {}) for n in names]


def test_process_groups_split_the_graph_in_two_and_keep_strangers_apart() -> None:
    names = ["bag_recorder", "bag_player", *(row.executable for row in GRAPH_NODES), "body_landmarks"]
    groups = [[m[0] for m in g] for g in process_groups(_members(names))]
    assert groups == [["bag_recorder", "bag_player", "foreground_masking", "club_tracker"],
                      ["joint_tracker", "motion_optimizer", "swing_metrics"], ["body_landmarks"]]
    assert all(len(g) == len(set(g)) for g in PROCESS_GROUPS)
    live = [[m[0] for m in g] for g in process_groups(_members(names), alone=("bag_player",))]
    assert live[0] == ["bag_recorder", "foreground_masking", "club_tracker"] and ["bag_player"] in live
    # a graph without the grouped nodes: one process each, in order
    assert [[m[0] for m in g] for g in process_groups(_members(["fake_a", "fake_b"]))] == [["fake_a"],
                                                                                        ["fake_b"]]
    assert process_groups([]) == []


def test_group_spec_round_trip_and_bad_specs() -> None:
    cmd = group_command([("m.a", "A", {"x": 1}), ("m.b", "B", {})], ends=("B",))
    assert cmd[0] == sys.executable and parse_spec(cmd[-1]) == [("m.a", "A", {"x": 1}, False),
                                                                ("m.b", "B", {}, True)]
    for bad, why in (("{", "not JSON"), ("[]", "non-empty"), ('{"module": "m"}', "non-empty"),
                     ('[{"module": "m"}]', "'module', 'cls'"), ('[{"module": "m", "cls": "C", "params": 3}]',
                                                                 "'params'")):
        with pytest.raises(ValueError, match=why):
            parse_spec(bad)


def test_group_process_refuses_a_bad_argument() -> None:
    code = "import sys; from golf_tracking.node_group import main; sys.exit(main(sys.argv[1:]))"
    p = subprocess.run([sys.executable, "-c", code, "[1]"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "error: a node of the group needs" in p.stderr
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "one JSON argument" in p.stderr


def test_restamp_changes_the_stamp_only() -> None:
    img = np.arange(6 * 8 * 3, dtype=np.uint8).reshape(6, 8, 3)
    data = bytes(serialize_message(array_to_image(img, "bgr8", 1_700_000_000_123_456_789, "cam")))
    out = with_header_stamp(data, 1_800_000_001_000_000_002)
    assert len(out) == len(data) and cdr_header_stamp(out) == 1_800_000_001_000_000_002
    msg = deserialize_message(out, Image)
    assert msg.header.frame_id == "cam" and np.array_equal(bgr_from_image(msg), img)
    big = b"\x00\x00\x00\x00" + struct.pack(">iI", 5, 6) + b"rest"  # big-endian CDR
    assert cdr_header_stamp(with_header_stamp(big, 7_000_000_008)) == 7_000_000_008
    with pytest.raises(ValueError, match="at least 12 bytes"):
        with_header_stamp(b"\x00\x01\x00\x00", 1)


def test_play_clock_goes_on_in_time_over_passes() -> None:
    clock = PlayClock(2.0)  # twice real time
    t0 = 1_700_000_000_000_000_000
    assert clock.due(t0, 100.0) == (t0, 100.0)  # the first message starts the clock
    assert clock.due(t0 + 10**9, 100.2) == (t0 + 10**9, 100.5)
    assert clock.due(t0 + 10**9, 100.3) == (t0 + 10**9, 100.5)  # asked again: the same
    # the bag starts over: one step (1 s) after the last message, not back at t0
    assert clock.due(t0, 100.6) == (t0 + 2 * 10**9, 101.0)
    assert clock.due(t0 + 10**9, 101.0) == (t0 + 3 * 10**9, 101.5)


def test_swing_json_reports_the_frames_each_node_dropped() -> None:
    def diag(name: str, value: str) -> DiagnosticArray:
        return DiagnosticArray(status=[DiagnosticStatus(name=name, values=[KeyValue(key="dropped_frames",
                                                                                    value=value)])])

    msgs = [diag("/club_tracker", "2"), diag("/motion_optimizer", "0"), diag("/club_tracker", "5.0")]
    assert dropped_frames(msgs) == {"club_tracker": 5}
    assert dropped_frames([]) == {}


def test_live_replay_is_not_paced_and_ends_by_itself(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(HERE))
    src = make_bag(tmp_path / "in", n=12)
    res = run_live(src, tmp_path / "out", rate=2.0, repeat=2, nodes=FAKE, tail_s=1.0, timeout_s=120)
    assert res.extra["published"] == 24 and res.extra["latency_ms"] == []  # no optimizer in this graph
    with BagReader(res.result_bag) as r:
        stamps = [s for s, _ in r.read(contract.FOREGROUND_MASK.name)]
    assert 0 < len(stamps) <= 24 and stamps == sorted(set(stamps))  # the second pass goes on in time
    # restamped: the masks carry the due times, 1 / (rate x 30 fps) apart, not the bag's stamps
    with BagReader(src) as r:
        assert not set(stamps) & {s for s, _ in r.read(contract.IMAGE.name)}
    steps = np.diff(stamps) / 1e9
    assert np.median(steps) == pytest.approx(1 / 60, abs=0.002) and steps.max() < 0.5
