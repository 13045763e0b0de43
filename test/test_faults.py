"""Fault injection: bad inputs, bad options, interruptions and node exits (docs/RELIABILITY.md).

Every input here is a short cut of a bundled bag (test/faultbags.py) written in tmp_path; signals go
to this suite's own child processes, by pid. Each case is bounded in time.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import faultbags as fb
import pytest
from bagfixtures import make_bag

from golf_msgs_py import contract
from golf_tracking.bagio import BagError, BagReader, BagWriter
from golf_tracking.cli import main
from golf_tracking.graph import GraphNode
from golf_tracking.inputcheck import InputError, check_input
from golf_tracking.pipeline import PipelineError, run_graph

pytestmark = pytest.mark.dds
HERE = Path(__file__).parent
FAKE = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name)]


def _track(src: Path, out: Path, *extra: str) -> tuple[int, str, float]:
    """``golf-swing track`` in a child process: (exit code, stderr, seconds)."""
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "golf_tracking.cli", "track", str(src), "--out", str(out),
                        "--no-progress", *extra], capture_output=True, text=True, timeout=240)
    return p.returncode, p.stderr, time.monotonic() - t0


# -- input faults: the check that runs before the graph ------------------------------------------------
@pytest.mark.parametrize("edit, match", [
    (fb.focal(0.0), "focal lengths must be > 0"),
    (fb.focal(math.nan), "must be finite"),
    (fb.no_topic(contract.CAMERA_INFO.name), "has no /camera/camera_info"),
    (fb.no_topic(contract.BACKGROUND.name), "has no /camera/background plate"),
    (fb.encoding("yuv422", first_bad=0), "no usable image"),
])
def test_inputs_the_graph_cannot_run_on_are_rejected_at_start(tmp_path: Path, edit: fb.Edit,
                                                              match: str) -> None:
    src = fb.derive(tmp_path / "in", edit, frames=4)
    with pytest.raises(InputError, match=match):
        check_input(src)


@pytest.mark.parametrize("enc", ["yuv422", "16UC1"])
def test_unsupported_encodings_are_skipped_frames(tmp_path: Path, enc: str) -> None:
    report = check_input(fb.derive(tmp_path / "in", fb.encoding(enc, first_bad=2), frames=4))
    assert [s.frame for s in report.skipped] == [2, 3] and enc in report.skipped[0].reason
    assert not report.needs_repair and report.faults()["skipped_frames"][0]["frame"] == 2


def test_image_size_other_than_the_plate_is_a_skipped_frame(tmp_path: Path) -> None:
    report = check_input(fb.derive(tmp_path / "in", fb.shrink_images(first_bad=3), frames=5))
    assert [s.frame for s in report.skipped] == [3, 4] and "160x240" in report.skipped[0].reason


def test_out_of_order_and_duplicate_stamps_are_repaired(tmp_path: Path) -> None:
    swapped = check_input(fb.derive(tmp_path / "swap", fb.swap_stamps(1, 3), frames=5))
    assert swapped.needs_repair and swapped.order == [0, 3, 2, 1, 4] and "order" in swapped.repairs[0]
    dup = check_input(fb.derive(tmp_path / "dup", fb.duplicate_stamp(2), frames=5))
    assert dup.frames == 4 and dup.order == [0, 1, 3, 4] and "repeats stamp" in dup.repairs[0]


def test_clean_input_has_no_faults(tmp_path: Path) -> None:
    report = check_input(fb.derive(tmp_path / "in", frames=4))
    assert report.frames == 4 and report.faults() == {} and report.warnings() == []


# -- the CLI: options, exit codes, nothing lost ----------------------------------------------------------
@pytest.mark.parametrize("args, match", [
    (["--scale", "0.5"], "--scale applies to a video input only"),
    (["--max-frames", "-5", "--t0", "2"], "--max-frames, --t0 apply to a video input only"),
    (["--timeout", "0"], "--timeout must be a positive"),
    (["--idle-timeout", "nan"], "--idle-timeout must be a positive"),
])
def test_bad_or_inapplicable_options_are_refused(tmp_path: Path, args: list[str], match: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    src = make_bag(tmp_path / "in", n=2)
    assert main(["track", str(src), "--out", str(tmp_path / "out"), *args]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, match", [
    (["--max-frames", "-5"], "--max-frames must be >= 0"),
    (["--t0", "-1"], "--t0 must be a stamp >= 0"),
])
def test_bad_video_options_are_refused(tmp_path: Path, args: list[str], match: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "v.avi"
    video.write_bytes(b"not a video")
    assert main(["ingest", str(video), "--out", str(tmp_path / "bag"), *args]) == 1
    assert match in capsys.readouterr().err


def test_out_naming_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = make_bag(tmp_path / "in", n=2)
    (tmp_path / "file").write_text("x")
    assert main(["track", str(src), "--out", str(tmp_path / "file")]) == 2
    assert "is a file" in capsys.readouterr().err


def test_output_directory_that_cannot_be_made_is_a_clear_error(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=2)
    (tmp_path / "file").write_text("x")
    with pytest.raises(PipelineError, match="cannot create the output directory"):
        run_graph(src, tmp_path / "file" / "out", nodes=[], progress=False)
    with pytest.raises(BagError, match="cannot create"):  # what bag_recorder reports, no traceback
        BagWriter(tmp_path / "file" / "bag")


def test_failed_rerun_keeps_the_good_result(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=8)
    out = tmp_path / "out"
    good = run_graph(src, out, nodes=FAKE, progress=False)
    before = sorted(p.name for p in good.result_bag.iterdir())
    lossy = [GraphNode("fake_nodes", "FakeLossyNode", contract.FOREGROUND_MASK.name)]
    with pytest.raises(PipelineError, match="lost frames") as e:
        run_graph(src, out, nodes=lossy, progress=False, idle_timeout_s=1.0)
    assert e.value.result_bag == out / "result.partial"
    with BagReader(out / "result") as r:  # the good result is untouched
        assert r.topics()[contract.FOREGROUND_MASK.name][1] == 8
    assert sorted(p.name for p in (out / "result").iterdir()) == before
    assert not list(out.glob(".golf-swing-run-*"))
    run_graph(src, out, nodes=FAKE, progress=False)  # a good run clears the partial one
    assert not (out / "result.partial").exists()


def test_run_left_by_a_kill_is_cleared_by_the_next(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=4)
    out = tmp_path / "out"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    stale = out / f".golf-swing-run-{dead}" / "result"
    stale.mkdir(parents=True)
    (stale / "result_0.mcap").write_bytes(b"\x89MCAP0\r\n")  # what a SIGKILL leaves: no metadata
    (out / "result").mkdir()
    (out / "result" / "result_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    res = run_graph(src, out, nodes=FAKE, progress=False)
    assert not stale.parent.exists()
    with BagReader(res.result_bag) as r:
        assert r.topics()[contract.FOREGROUND_MASK.name][1] == 4


def test_bad_frames_are_skipped_and_counted_in_swing_json(tmp_path: Path) -> None:
    src = fb.derive(tmp_path / "in", fb.encoding("yuv422", first_bad=3), frames=6)
    code, err, seconds = _track(src, tmp_path / "out")
    assert code == 0, err
    assert "frame 3 (stamp" in err and "skipped" in err
    data = json.loads((tmp_path / "out" / "swing.json").read_text())
    assert [f["frame"] for f in data["faults"]["skipped_frames"]] == [3, 4, 5]
    assert "partial" not in data and data["frames"] == 6
    invalid = data["faults"]["invalid_frames"]  # every node answered the skipped frames invalid
    assert {"foreground_masking", "club_tracker", "joint_tracker"} <= set(invalid)
    for row in invalid.values():
        assert set(row["frames"]) <= {3, 4, 5} and row["count"] == len(row["frames"])
        assert sum(row["reasons"].values()) == row["count"]
    assert list(invalid["club_tracker"]["reasons"]) == [  # one reason, not one per stamp
        "cannot convert 'yuv422' image to BGR (need bgr8, rgb8 or mono8)"]
    assert seconds < 120  # no pacing wait per bad frame


def test_rejected_input_ends_at_once_with_the_cause(tmp_path: Path) -> None:
    src = fb.derive(tmp_path / "in", fb.focal(0.0), frames=4)
    code, err, _ = _track(src, tmp_path / "out")
    assert code == 1 and "camera_info is unusable: focal lengths must be > 0" in err
    assert not (tmp_path / "out" / "swing.json").exists()


@pytest.mark.parametrize("sig, mode", [(signal.SIGINT, ""), (signal.SIGTERM, ""),
                                       (signal.SIGTERM, "--processes")])
def test_interrupted_run_keeps_a_partial_swing_json(tmp_path: Path, sig: int, mode: str) -> None:
    src = make_bag(tmp_path / "in", n=400)
    out = tmp_path / "out"
    extra = f", {mode!r}" if mode else ""
    slow = "[GraphNode('fake_slow_nodes', 'FakeSlowNode', '/golf/foreground_mask')]"
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); from golf_tracking import pipeline; "
            "from golf_tracking.graph import GraphNode; from golf_tracking.cli import main; "
            f"pipeline.GRAPH_NODES = {slow}; "
            f"sys.exit(main(['track', {str(src)!r}, '--out', {str(out)!r}{extra}]))")
    env = dict(os.environ, PYTHONPATH=str(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True)
    stderr = p.stderr
    assert stderr is not None
    seen: list[str] = []
    reader = threading.Thread(target=lambda: seen.extend(iter(lambda: stderr.read(1), "")), daemon=True)
    reader.start()
    try:
        end = time.monotonic() + 120
        # the recorder's progress line: signal once a few frames are in
        while not re.search(r"\[bag_recorder\] ([5-9]|\d\d+)/400", "".join(seen)) and time.monotonic() < end:
            time.sleep(0.1)
        p.send_signal(sig)
        p.wait(timeout=60)
        reader.join(timeout=10)
        err = "".join(seen)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, err
    assert "interrupted after" in err
    data = json.loads((out / "swing.json").read_text())
    assert data["partial"].startswith("interrupted after") and data["frames"] == 400
    with BagReader(out / "result") as r:
        assert 0 < r.topics()[contract.FOREGROUND_MASK.name][1] < 400


def test_node_that_exits_cleanly_ends_a_processes_run(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PYTHONPATH", str(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    src = make_bag(tmp_path / "in", n=30)
    quitter = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name,
                         params=(("exit_after", 5),))]
    t0 = time.monotonic()
    with pytest.raises(PipelineError, match=r"node process exited .*FakeMaskNode \(exit code 0\)"):
        run_graph(src, tmp_path / "out", processes=True, nodes=quitter, progress=False, timeout_s=120)
    assert time.monotonic() - t0 < 90


def test_unknown_node_parameter_is_reported(tmp_path: Path) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from golf_tracking.nodes.swing_metrics import SwingMetricsNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=71)
    try:
        node = SwingMetricsNode(context=ctx, parameter_overrides=[Parameter("max_frame", value=5)])
        assert node.unknown_overrides() == ["max_frame"]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_reliability_table_names_existing_tests() -> None:
    import re

    root = HERE.parent
    text = (root / "docs" / "RELIABILITY.md").read_text()
    refs = re.findall(r"`((?:src/[\w/]+/)?test_\w+\.py)(?:::(test_\w+))?`", text)
    assert len(refs) > 20
    for path, name in refs:
        f = root / path if path.startswith("src/") else HERE / path
        assert f.is_file(), path
        if name:
            assert f"def {name}(" in f.read_text(), f"{path}::{name}"


def test_silent_graph_makes_the_player_give_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("golf_tracking.pipeline.PACE_ABORT_S", 1.0)
    src = make_bag(tmp_path / "in", n=20)
    mute = [GraphNode("fake_nodes", "FakeMaskNode", contract.FOREGROUND_MASK.name,
                      params=(("drop_every", 1),))]  # publishes nothing
    t0 = time.monotonic()
    with pytest.raises(PipelineError, match="stopped answering: nothing on /golf/foreground_mask"):
        run_graph(src, tmp_path / "out", nodes=mute, progress=False, idle_timeout_s=120.0)
    assert time.monotonic() - t0 < 60  # not the recorder's idle timeout


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_node_processes_die_with_a_killed_parent(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=400)
    slow = "[GraphNode('fake_slow_nodes', 'FakeSlowNode', '/golf/foreground_mask')]"
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); from golf_tracking import pipeline; "
            "from golf_tracking.graph import GraphNode; from golf_tracking.cli import main; "
            f"pipeline.GRAPH_NODES = {slow}; "
            f"sys.exit(main(['track', {str(src)!r}, '--out', {str(tmp_path / 'out')!r}, '--processes', "
            "'--no-progress']))")
    env = dict(os.environ, PYTHONPATH=str(HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 120
        while len(_children(p.pid)) < 2 and time.monotonic() < end:
            time.sleep(0.2)
        nodes = _children(p.pid)
        assert len(nodes) == 2  # recorder + player (node_group.PROCESS_GROUPS), the fake node
        p.kill()
        p.wait(timeout=10)
        end = time.monotonic() + 30
        while any(_alive(n) for n in nodes) and time.monotonic() < end:
            time.sleep(0.2)
        assert not any(_alive(n) for n in nodes)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_failed_rerun_keeps_the_good_swing_json(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    src = make_bag(tmp_path / "in", n=8)
    out = tmp_path / "out"
    monkeypatch.setattr("golf_tracking.pipeline.GRAPH_NODES", FAKE)
    assert main(["track", str(src), "--out", str(out), "--no-progress"]) == 0
    good = (out / "swing.json").read_bytes()
    lossy = [GraphNode("fake_nodes", "FakeLossyNode", contract.FOREGROUND_MASK.name)]
    monkeypatch.setattr("golf_tracking.pipeline.GRAPH_NODES", lossy)
    assert main(["track", str(src), "--out", str(out), "--no-progress", "--idle-timeout", "1"]) == 1
    assert (out / "swing.json").read_bytes() == good
    partial = json.loads((out / "swing.partial.json").read_text())
    assert partial["partial"].startswith("lost frames") and "result.partial" in partial["partial"]
    monkeypatch.setattr("golf_tracking.pipeline.GRAPH_NODES", FAKE)
    assert main(["track", str(src), "--out", str(out), "--no-progress"]) == 0
    assert not (out / "swing.partial.json").exists() and not (out / "result.partial").exists()


def test_dropped_frame_ends_the_run_without_waiting_for_silence(tmp_path: Path) -> None:
    # The 4th of 7 frames is never answered; the node answers the last one, so once the stream has
    # ended every topic is past the last image and the recorder finishes at once: with a 10-minute
    # idle timeout the run could only end this way (or by the end-of-stream silence, named otherwise).
    src = make_bag(tmp_path / "in", n=7)
    lossy = [GraphNode("fake_nodes", "FakeLossyNode", contract.FOREGROUND_MASK.name)]
    with pytest.raises(PipelineError, match=r"got \{'/golf/foreground_mask': 6\} \(every node answered "
                                            r"past the last image: the missing frames were dropped\)"):
        run_graph(src, tmp_path / "out", nodes=lossy, progress=False, idle_timeout_s=600.0)


def test_dropped_last_frame_ends_the_run_once_the_stream_ended(tmp_path: Path) -> None:
    src = make_bag(tmp_path / "in", n=8)  # frames 4 and 8 (the last) never answered
    lossy = [GraphNode("fake_nodes", "FakeLossyNode", contract.FOREGROUND_MASK.name)]
    with pytest.raises(PipelineError, match=r"got \{'/golf/foreground_mask': 6\} \(the stream ended and "
                                            r"the graph fell silent\)"):
        run_graph(src, tmp_path / "out", nodes=lossy, progress=False, idle_timeout_s=600.0)
