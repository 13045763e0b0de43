"""golf_tracking.report pieces on hand-made runs: phase labels, frame ranges, the key-posture alignment of
two runs, value formatting and the page's escaping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from golf_msgs_py import contract
from golf_msgs_py.types import CameraIntrinsics
from golf_tracking.core.metrics.swing import METRIC_NAMES
from golf_tracking.core.mocap.skeleton import JOINT_NAMES
from golf_tracking.report import RunView
from golf_tracking.report.compare import align, metric_differences
from golf_tracking.report.draw import draw_estimates, phase_label
from golf_tracking.report.html import fmt, metric_rows, page, table
from golf_tracking.report.swing_report import confidence_rows, ranges


def _view(frames: int, phases: dict[str, int], seed: int = 0) -> RunView:
    rng = np.random.default_rng(seed)
    t = frames
    k = len(contract.JOINTS_2D)
    joints = rng.normal(scale=0.3, size=(t, len(JOINT_NAMES), 3)) + np.array([0.0, 0.0, 4.0])
    conf = np.ones((t, k))
    conf[3, 1] = 0.0
    club_conf = np.full(t, 0.8)
    club_conf[5:8] = 0.0
    return RunView(
        run_dir=Path("."), source="synthetic", fps=30.0,
        stamps_ns=1_000_000_000 + np.arange(t, dtype=np.int64) * 33_333_333,
        camera=CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5, contract.CAMERA_FRAME),
        joints_3d=joints, hands_px=rng.uniform(10, 40, size=(t, 2)), club_head_px=rng.uniform(10, 40, (t, 2)),
        club_conf=club_conf, joint_names_2d=contract.JOINTS_2D, joints_px=rng.uniform(5, 40, (t, k, 2)),
        joints_conf=conf, mu=np.linspace(0, 1, t), mu_init=np.linspace(0, 1, t), focal_px=np.full(t, 60.0),
        residual=np.ones(t), phases=phases, metrics={"tempo_ratio": 3.0})


def test_phase_label() -> None:
    phases = {"address": 2, "top": 5, "impact": 7, "finish": 9}
    got = [phase_label(phases, f) for f in range(11)]
    assert got == ["set-up", "set-up", "address", "backswing", "backswing", "top", "downswing", "impact",
                   "follow-through", "finish", "finish"]
    assert phase_label({}, 3) == "set-up"


def test_ranges() -> None:
    assert ranges(np.array([], dtype=int)) == "none"
    assert ranges(np.array([3, 4, 5, 7, 9, 10])) == "3-5, 7, 9-10"


def test_alignment_maps_key_postures_onto_run_a() -> None:
    a = _view(40, {"address": 5, "top": 20, "impact": 28, "finish": 35})
    b = _view(60, {"address": 10, "top": 40, "impact": 50, "finish": 58})
    al = align(a, b)
    assert al.postures == contract.PHASES
    np.testing.assert_allclose(al.b_on_a[[10, 40, 50, 58]], [5, 20, 28, 35])
    assert al.b_on_a[25] == pytest.approx(12.5)  # halfway through B's backswing = halfway through A's
    assert al.b_on_a[0] == pytest.approx(5 - 10 * 15 / 30)  # extrapolated with the backswing's slope
    assert al.b_on_a[59] == pytest.approx(35 + 7 / 8)
    assert np.all(np.diff(al.b_on_a) > 0)
    lone = align(a, _view(30, {"top": 12}))
    assert lone.postures == ("top",) and lone.b_on_a.tolist() == list(range(30))


def test_metric_tables() -> None:
    rows = metric_differences({"tempo_ratio": 3.0, "x": 1.0}, {"tempo_ratio": 2.5})
    assert [r[0] for r in rows][: len(METRIC_NAMES)] == list(METRIC_NAMES) and rows[-1][0] == "x"
    tempo = next(r for r in rows if r[0] == "tempo_ratio")
    assert tempo[1:4] == ["3.00", "2.50", "-0.50"]
    assert fmt(float("nan")) == "-" and fmt(None) == "-" and fmt(12.345, "deg") == "12.3"
    assert fmt(-0.00001, "m") == "0.000" and fmt(-0.5) == "-0.50"
    assert [r[0] for r in metric_rows({})] == list(METRIC_NAMES)


def test_confidence_rows_name_the_unsure_frames() -> None:
    view = _view(12, {"address": 1, "top": 6})
    rows = {r[0]: r for r in confidence_rows(view)}
    assert rows["club shaft (club_tracker)"][1:] == ["9/12", "missed: 5-7"]
    assert rows[f"2-D {contract.JOINTS_2D[1]} (joint_tracker)"][2] == "lost: 3"
    assert rows["key postures (club_tracker)"][2] == "not detected: impact, finish"


def test_drawing_changes_only_where_estimates_are() -> None:
    view = _view(8, {"address": 1})
    blank = np.zeros((48, 64, 3), np.uint8)
    drawn = draw_estimates(view, 1, blank)
    assert drawn.shape == blank.shape and drawn.any() and not blank.any()


def test_page_escapes_text() -> None:
    html = page("<t>", "a & b", [table(["h"], [["<x>"]])])
    assert "&lt;t&gt;" in html and "a &amp; b" in html and "&lt;x&gt;" in html and "<x>" not in html


def test_metrics_for_a_left_handed_golfer_are_recomputed() -> None:
    view = _view(12, {"address": 1, "top": 6, "impact": 9})
    assert view.metrics_for("right") is view.metrics
    left = view.metrics_for("left")
    assert list(left) == list(METRIC_NAMES) and left["backswing_s"] == pytest.approx(5 * 0.033333333)
