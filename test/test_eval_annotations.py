"""golf-swing eval --annotations: a run's swing.json against hand annotations of a real clip."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from golf_tracking.cli import main
from golf_tracking.core.video import FRAME_MAP_FILE, FrameMap
from golf_tracking.evaluation.annotations import (
    AnnotationError,
    PhaseAnnotation,
    evaluate_annotations,
    load_frame_map,
    load_phases,
    load_points,
)

PHASES = {"fps": 30.0, "frames": 40, "note": "by eye",
          "address": {"frame": 4, "tol": 3}, "top": {"frame": 20, "tol": 2},
          "impact": {"frame": 27, "tol": 1}, "finish": {"frame": 35, "tol": 4}}
POINTS = {"note": "px of the original frame", "tol_px": 20,
          "frames": {"4": {"head": [100, 50], "hands": [110, 150]},
                     "20": {"head": [104, 52], "hands": [60, 40]}}}


def swing(phases: dict[str, int], rows: dict[int, dict[str, Any]], n: int = 40) -> dict[str, Any]:
    """A minimal swing.json: every frame, estimates where ``rows`` gives them."""
    per_frame = []
    for i in range(n):
        r = rows.get(i, {})
        per_frame.append({"frame": i, "stamp_ns": 1_000_000_000 + i, "hands_px": r.get("hands"),
                          "club_px": None, "joints_px": {"head": r["head"]} if "head" in r else {},
                          "joints_3d": None})
    return {"source": "clip.mp4", "frames": n, "fps": 30.0,
            "phases": {k: {"frame": v, "stamp_ns": 0} for k, v in phases.items()},
            "per_frame": per_frame, "metrics": {}}


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    (tmp_path / "clip.phases.json").write_text(json.dumps(PHASES))
    (tmp_path / "clip.points.json").write_text(json.dumps(POINTS))
    return tmp_path / "clip.phases.json", tmp_path / "clip.points.json"


def test_metrics(files: tuple[Path, Path]) -> None:
    phases, points = load_phases(files[0]), load_points(files[1])
    assert phases["top"] == PhaseAnnotation(20, 2) and points.tol_px == 20.0
    run = swing({"address": 6, "top": 23, "impact": 27},  # finish not detected
                {4: {"head": [103.0, 54.0], "hands": [110.0, 150.0]}, 20: {"hands": [60.0, 100.0]}})
    m = evaluate_annotations(run, phases, points)
    assert m["phase_err_frames_address"] == 2 and m["phase_err_frames_top"] == 3
    assert m["phase_err_frames_impact"] == 0 and math.isnan(m["phase_err_frames_finish"])
    assert m["phases_within_tol"] == 0.5  # address and impact; top is 3 > 2 off, finish missing
    assert m["head_err_px_4"] == pytest.approx(5.0) and m["hands_err_px_4"] == 0.0
    assert math.isnan(m["head_err_px_20"]) and m["hands_err_px_20"] == pytest.approx(60.0)
    assert m["points_within_tol"] == 0.5
    assert set(m) == {f"phase_err_frames_{e}" for e in ("address", "top", "impact", "finish")} | {
        "phases_within_tol", "head_err_px_4", "hands_err_px_4", "head_err_px_20", "hands_err_px_20",
        "points_within_tol"}
    assert set(evaluate_annotations(run, phases)) == {k for k in m if "phase" in k}


def test_points_mapped_back_through_the_frame_map(files: tuple[Path, Path]) -> None:
    # the run saw a crop (y from 20) scaled by 0.5 of the original frame
    fmap = FrameMap(200, 240, (0, 20, 200, 200), 0.5)
    head = fmap.to_processed(np.array([100.0, 50.0]))
    run = swing({}, {4: {"head": head.tolist()}})
    m = evaluate_annotations(run, load_phases(files[0]), load_points(files[1]), fmap)
    assert m["head_err_px_4"] == pytest.approx(0.0, abs=1e-9)
    assert m["phases_within_tol"] == 0.0
    unmapped = evaluate_annotations(run, load_phases(files[0]), load_points(files[1]))
    assert unmapped["head_err_px_4"] > 10


def test_cli(tmp_path: Path, files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "swing.json").write_text(json.dumps(swing({"top": 20}, {20: {"head": [104.0, 52.0]}})))
    assert main(["eval", str(run_dir), "--annotations", str(files[0]), "--points", str(files[1]),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["phase_err_frames_top"] == 0 and out["phase_err_frames_address"] is None
    assert out["phases_within_tol"] == 0.25 and out["head_err_px_20"] == 0.0
    assert out["points_within_tol"] == 0.25
    # a frame map next to swing.json (as an ingested bag holds it) is applied
    bag = tmp_path / "bag"
    bag.mkdir()
    sidecar = {"frame_map": FrameMap(200, 240, (0, 2, 200, 236)).to_json()}
    (bag / FRAME_MAP_FILE).write_text(json.dumps(sidecar))
    assert load_frame_map(bag) == FrameMap(200, 240, (0, 2, 200, 236))
    assert load_frame_map(run_dir) is None
    assert main(["eval", str(run_dir), "--annotations", str(files[0]), "--points", str(files[1]),
                 "--frame-map", str(bag), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["head_err_px_20"] == pytest.approx(2.0)
    assert main(["eval", str(run_dir), "--annotations", str(files[0])]) == 0
    assert "phases_within_tol: 0.25" in capsys.readouterr().out


def test_errors(tmp_path: Path, files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", str(tmp_path), "--annotations", str(files[0])]) == 1
    assert "holds no swing.json" in capsys.readouterr().err
    (tmp_path / "swing.json").write_text(json.dumps(swing({}, {})))
    assert main(["eval", str(tmp_path), "--annotations", str(tmp_path / "nope.json")]) == 1
    assert "nope.json does not exist" in capsys.readouterr().err
    assert main(["eval", str(tmp_path), "--annotations", str(files[0]), "--frame-map",
                 str(tmp_path)]) == 1
    assert "holds no frame_map.json" in capsys.readouterr().err
    assert main(["eval", str(tmp_path), "--truth", str(tmp_path), "--points", str(files[1])]) == 1
    assert "go with --annotations" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["eval", str(tmp_path), "--truth", str(tmp_path), "--annotations", str(files[0])])
    bad = tmp_path / "bad.json"
    for text in ('{"top": {"frame": -1, "tol": 1}}', '{"fps": 30}', "not json"):
        bad.write_text(text)
        with pytest.raises(AnnotationError):
            load_phases(bad)
    for text in ('{"tol_px": 5, "frames": {"3": {"head": [1]}}}', '{"tol_px": 0, "frames": {}}'):
        bad.write_text(text)
        with pytest.raises(AnnotationError):
            load_points(bad)
