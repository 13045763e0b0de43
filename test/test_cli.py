"""golf-swing ingest / track / eval end to end, and every bad input giving a clear error and exit 1."""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import cv2
import numpy as np
import pytest
from bagfixtures import make_bag

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_intrinsics
from golf_msgs_py.image import image_to_array
from golf_tracking.bagio import BagReader
from golf_tracking.cli import COMMANDS, build_parser, main
from golf_tracking.commands.ingest import focal_guess
from golf_tracking.evaluation.data import RunData, TruthData
from golf_tracking.evaluation.runner import EvaluationError, evaluate

pytestmark = pytest.mark.dds


def _video(path: Path, n: int = 12, w: int = 80, h: int = 60, fps: float = 25.0) -> list[np.ndarray]:
    frames = []
    out = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), fps, (w, h))
    assert out.isOpened()
    for i in range(n):
        img = np.zeros((h, w, 3), np.uint8)
        img[:, : (i + 1) * w // n] = (40, 120, 200)
        out.write(img)
        frames.append(img)
    out.release()
    return frames


def test_parser_lists_every_command() -> None:
    parser, modules = build_parser()
    expected = ["ingest", "synth", "track", "eval", "model", "bench", "report", "compare"]
    assert list(modules) == expected == list(COMMANDS)
    for mod in modules.values():
        assert callable(mod.add_arguments) and callable(mod.run)
    assert "track" in parser.format_help()
    assert main([]) == 2


def test_ingest_video(tmp_path: Path) -> None:
    frames = _video(tmp_path / "v.avi")
    cv2.imwrite(str(tmp_path / "bg.png"), np.full((60, 80, 3), 7, np.uint8))
    assert main(["ingest", str(tmp_path / "v.avi"), "--out", str(tmp_path / "bag"),
                 "--background", str(tmp_path / "bg.png")]) == 0
    with BagReader(tmp_path / "bag") as r:
        images = r.read(contract.IMAGE.name)
        (_, info), = r.read(contract.CAMERA_INFO.name)
        (_, bg), = r.read(contract.BACKGROUND.name)
    assert len(images) == 12
    stamps = [s for s, _ in images]
    assert stamps[0] == 1_000_000_000 and stamps[1] - stamps[0] == 40_000_000  # 25 fps
    got = image_to_array(images[5][1])
    assert got.shape == (60, 80, 3) and np.abs(got.astype(int) - frames[5]).mean() < 4  # MJPG loss
    cam = msg_to_intrinsics(info)
    assert (cam.width, cam.height, cam.cx, cam.cy) == (80, 60, 39.5, 29.5)
    assert cam.fx == pytest.approx(focal_guess(80)) == pytest.approx(80 / (2 * np.tan(np.pi / 6)))
    assert (image_to_array(bg) == 7).all()


def test_ingest_options(tmp_path: Path) -> None:
    _video(tmp_path / "v.avi")
    assert main(["ingest", str(tmp_path / "v.avi"), "--out", str(tmp_path / "b"), "--fps", "50",
                 "--focal", "100", "--scale", "0.5", "--max-frames", "4"]) == 0
    with BagReader(tmp_path / "b") as r:
        images = r.read(contract.IMAGE.name)
        cam = msg_to_intrinsics(r.read(contract.CAMERA_INFO.name)[0][1])
    assert len(images) == 4 and images[1][0] - images[0][0] == 20_000_000
    assert (cam.width, cam.height, cam.fx) == (40, 30, 100.0)


def test_unreadable_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"\x00\x01 definitely not a video" * 10)
    assert main(["ingest", str(bad), "--out", str(tmp_path / "b")]) == 1
    assert f"cannot read video {bad}" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
    assert main(["ingest", str(tmp_path / "nope.mp4"), "--out", str(tmp_path / "b")]) == 1
    assert "nope.mp4 does not exist" in capsys.readouterr().err
    assert main(["track", str(bad), "--out", str(tmp_path / "o")]) == 1
    assert "cannot read video" in capsys.readouterr().err


def test_background_size_mismatch(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _video(tmp_path / "v.avi")
    cv2.imwrite(str(tmp_path / "bg.png"), np.zeros((10, 10, 3), np.uint8))
    assert main(["ingest", str(tmp_path / "v.avi"), "--out", str(tmp_path / "b"),
                 "--background", str(tmp_path / "bg.png")]) == 1
    assert "is 10x10 after scaling, the video is 80x60" in capsys.readouterr().err


def test_track_video_and_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:
    # The CLI plumbing only: the real graph's nodes are tested on bags by their own tests.
    monkeypatch.setattr("golf_tracking.pipeline.GRAPH_NODES", [])
    monkeypatch.setattr("golf_tracking.commands.track.GRAPH_NODES", [])
    _video(tmp_path / "v.avi", n=8)
    assert main(["track", str(tmp_path / "v.avi"), "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 0
    data = json.loads((tmp_path / "o" / "swing.json").read_text())
    assert data["frames"] == 8 and data["fps"] == 25.0 and data["source"] == str(tmp_path / "v.avi")
    assert [f["frame"] for f in data["per_frame"]] == list(range(8))
    assert "tracked 8 frames" in capsys.readouterr().out
    truth = make_bag(tmp_path / "truth", n=8)
    # a bag without ground truth is not a truth bag: an error, not an empty result
    assert main(["eval", str(tmp_path / "o"), "--truth", str(truth), "--json"]) == 1
    assert "nothing to compare" in capsys.readouterr().err


def test_track_and_eval_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 1
    assert "missing does not exist" in capsys.readouterr().err
    (tmp_path / "dir").mkdir()
    assert main(["track", str(tmp_path / "dir"), "--out", str(tmp_path / "o")]) == 1
    assert "not a rosbag2 bag" in capsys.readouterr().err
    bag = make_bag(tmp_path / "bag", n=2)
    (bag / "metadata.yaml").write_text("{{{ broken")
    assert main(["track", str(bag), "--out", str(tmp_path / "o")]) == 1
    assert "cannot be read" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "o2"), "--truth", str(bag)]) == 1
    assert "o2 does not exist" in capsys.readouterr().err
    good = make_bag(tmp_path / "good", n=2)
    assert main(["eval", str(good), "--truth", str(tmp_path / "nope")]) == 1
    assert "truth bag" in capsys.readouterr().err
    for flag, bad in (("--handedness", "both"), ("--stroke", "chip")):
        with pytest.raises(SystemExit) as exc:
            main(["track", str(good), "--out", str(tmp_path / "o3"), flag, bad])
        assert exc.value.code == 2 and f"invalid choice: '{bad}'" in capsys.readouterr().err


def test_runner_merges_and_checks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = make_bag(tmp_path / "b", n=3)
    run, truth = RunData(bag), TruthData(bag)
    assert run.frame_stamps() == truth.frame_stamps() and len(run.frame_stamps()) == 3
    assert run.frame_index(run.frame_stamps()[2]) == 2
    intrinsics = run.intrinsics()
    assert intrinsics is not None and intrinsics.width == 64
    with pytest.raises(KeyError, match="no frame stamped 5"):
        run.frame_index(5)
    a = types.ModuleType("golf_tracking.evaluation.fake_a")
    a.evaluate = lambda r, t: {"frames": float(len(t.frame_stamps())), "nan": float("nan")}  # type: ignore[attr-defined]  # a module made here
    b = types.ModuleType("golf_tracking.evaluation.fake_b")
    b.evaluate = lambda r, t: {"frames": 1.0}  # type: ignore[attr-defined]  # a module made here
    monkeypatch.setitem(sys.modules, a.__name__, a)
    monkeypatch.setitem(sys.modules, b.__name__, b)
    assert evaluate(run, truth, ["fake_a"]) == {"frames": 3.0, "nan": None}
    with pytest.raises(EvaluationError, match="'frames' reported by both fake_a and fake_b"):
        evaluate(run, truth, ["fake_a", "fake_b"])


def test_console_script_installed() -> None:
    out = subprocess.run([Path(sys.executable).parent / "golf-swing", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and "track" in out.stdout
