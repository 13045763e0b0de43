"""golf-swing track's real-video path: the graph follows the plate, --height, the frame map copied,
and swing.json's landmark summary (head, grip, phases, flags)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bagfixtures import make_bag

from golf_msgs_py.types import Keypoints
from golf_tracking.commands.real_video import MODEL_HEIGHT_M, check_height, copy_frame_map, graph_for
from golf_tracking.core.video import FRAME_MAP_FILE
from golf_tracking.graph import GRAPH_NODES, LANDMARKS_NODE, video_graph
from golf_tracking.swing_landmarks import apply_landmarks


def test_the_plate_decides_the_graph(tmp_path: Path) -> None:
    plate = make_bag(tmp_path / "plate", n=3)
    clip = make_bag(tmp_path / "clip", n=3, background=False)
    assert graph_for(plate, None)[0] is None  # the pipeline's default graph, unchanged
    rows, path = graph_for(clip, None)
    assert rows == video_graph() and "landmarks" in path
    assert rows is not None and [r.executable for r in rows][:2] == ["foreground_masking", "body_landmarks"]
    assert [r for r in rows if r != LANDMARKS_NODE] == GRAPH_NODES


def test_height_is_the_motion_optimizers_size_prior(tmp_path: Path) -> None:
    rows, _ = graph_for(make_bag(tmp_path / "plate", n=3), 1.87)
    assert rows is not None
    opt = next(r for r in rows if r.executable == "motion_optimizer")
    assert dict(opt.params)["height"] == pytest.approx(1.87)
    assert 1.50 < MODEL_HEIGHT_M < 1.53  # CMU subject 64 standing
    assert check_height(1.87) is None and "--height" in str(check_height(4.0))


def test_frame_map_copied_next_to_the_summary(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "clip", n=3, background=False)
    assert copy_frame_map(bag, tmp_path / "run") is None
    (bag / FRAME_MAP_FILE).write_text(json.dumps({"frame_map": {}}))
    assert copy_frame_map(bag, tmp_path / "run") == tmp_path / "run" / FRAME_MAP_FILE
    assert (tmp_path / "run" / FRAME_MAP_FILE).read_text() == (bag / FRAME_MAP_FILE).read_text()


def _kp(stamp: int, names: tuple[str, ...], uv: list[list[float]], conf: list[float]) -> Keypoints:
    return Keypoints(stamp, "camera_optical", names, np.array(uv, dtype=np.float64), np.array(conf))


def test_landmarks_give_head_grip_phases_and_flags() -> None:
    n = 40
    stamps = [1000 + k for k in range(n)]
    t = np.arange(n, dtype=np.float64)
    grip_y = np.interp(t, [0, 5, 15, 17, 22, 28, 39], [300, 300, 100, 100, 300, 140, 140])
    landmarks = {s: _kp(s, ("head", "hands"), [[50.0, 20.0], [60.0, float(grip_y[k])]], [0.9, 0.4])
                 for k, s in enumerate(stamps) if k != 3}
    landmarks[stamps[3]] = _kp(stamps[3], ("head", "hands"), [[np.nan] * 2] * 2, [0.0, 0.0])
    club = {s: _kp(s, ("hands", "club_head"), [[1.0, 1.0], [2.0, 2.0]], [0.5, 0.5]) for s in stamps[:10]}
    rows: list[dict[str, Any]] = [{"frame": k, "stamp_ns": s, "hands_px": [1.0, 1.0], "club_px": None,
             "joints_px": {"left_knee": [5.0, 5.0]}, "joints_3d": {"pelvis": [0.0, 0.0, 3.0]}}
            for k, s in enumerate(stamps)]
    data: dict[str, Any] = {"phases": {"top": {"frame": 30, "stamp_ns": stamps[30]}}, "per_frame": rows}
    apply_landmarks(data, stamps, landmarks, club, {})
    assert rows[0]["joints_px"] == {"left_knee": [5.0, 5.0], "head": [50.0, 20.0]}
    assert rows[0]["hands_px"] == [60.0, 300.0]
    assert rows[3]["hands_px"] == [1.0, 1.0] and "head" not in rows[3]["joints_px"]  # nothing seen
    assert rows[3]["flags"] == ["no_golfer", "joints_lost"] and rows[3]["joints_3d"] is None
    assert rows[20]["flags"] == ["club_lost", "joints_lost"] and rows[20]["joints_3d"] is not None
    assert 15 <= data["phases"]["top"]["frame"] <= 17 and abs(data["phases"]["impact"]["frame"] - 22) <= 1
    assert data["phase_source"]["top"] == "hands"
    assert list(data["phases"]) == [p for p in ("address", "top", "impact", "finish") if p in data["phases"]]


def test_no_foreground_node_no_landmarks_node() -> None:
    assert video_graph([]) == []
