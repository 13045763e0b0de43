"""Tests of the initial joint positions: explicit sources and the address-posture silhouette fit."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from golf_msgs_py.contract import JOINTS_2D
from golf_tracking.core.joints.address_init import (
    JointInitError,
    address_templates,
    body_silhouette,
    fit_address,
    from_mapping,
    hidden_at_address,
    load_yaml,
    parse_flat,
)
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth import synthesis as synth

MOCAP = data_path("cmu_golf", "64_08.bvh")


def test_parse_flat_and_mapping() -> None:
    uv = parse_flat(list(range(10)), JOINTS_2D)
    np.testing.assert_array_equal(uv[1], [2.0, 3.0])
    with pytest.raises(JointInitError, match="expected 10 numbers, got 3"):
        parse_flat([1, 2, 3], JOINTS_2D)
    m = from_mapping({"joints": {"head": [10, 20], "left_ankle": [1.5, 2.5]}}, JOINTS_2D)
    np.testing.assert_array_equal(m[0], [10, 20])
    np.testing.assert_array_equal(m[3], [1.5, 2.5])
    assert np.isnan(m[[1, 2, 4]]).all()
    with pytest.raises(JointInitError, match="unknown joint names"):
        from_mapping({"nose": [1, 2]}, JOINTS_2D)
    with pytest.raises(JointInitError, match="expected \\[u, v\\]"):
        from_mapping({"head": [1, 2, 3]}, JOINTS_2D)
    with pytest.raises(JointInitError, match="finite"):
        from_mapping({"head": [1, float("nan")]}, JOINTS_2D)


def test_load_yaml(tmp_path: Path) -> None:
    p = tmp_path / "init.yaml"
    p.write_text("joints:\n  head: [100, 50]\n  right_knee: [90.5, 200]\n")
    uv = load_yaml(p, JOINTS_2D)
    np.testing.assert_array_equal(uv[[0, 2]], [[100, 50], [90.5, 200]])
    p.write_text("joints: [1, 2\n")
    with pytest.raises(JointInitError, match="not valid YAML"):
        load_yaml(p, JOINTS_2D)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(JointInitError, match="must hold a mapping"):
        load_yaml(p, JOINTS_2D)
    with pytest.raises(JointInitError, match="not found"):
        load_yaml(tmp_path / "missing.yaml", JOINTS_2D)


def test_body_silhouette_drops_shaft_and_blobs() -> None:
    m = np.zeros((200, 200), np.uint8)
    cv2.ellipse(m, (100, 90), (25, 70), 0, 0, 360, 255, -1)  # body
    cv2.line(m, (110, 120), (170, 195), 255, 3)  # club shaft
    cv2.circle(m, (172, 196), 4, 255, -1)  # club head
    cv2.circle(m, (20, 20), 6, 255, -1)  # noise blob
    body = body_silhouette(m)
    ys, xs = np.nonzero(body)
    assert (ys.min(), ys.max()) == (20, 160) and 74 <= xs.min() <= 76 and 124 <= xs.max() <= 126
    assert not body_silhouette(np.zeros((50, 50), bool)).any()
    with pytest.raises(ValueError, match="mask must be"):
        body_silhouette(np.zeros((5, 5, 3)))


@pytest.fixture(scope="module")
def templates() -> list:
    return address_templates(JOINTS_2D, width=320, height=240)


def test_fit_recovers_a_scaled_shifted_template(templates: list) -> None:
    t = templates[2]  # 30 degrees
    s = 1.3
    sil = cv2.resize(t.silhouette.astype(np.uint8), None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
    mask = np.zeros((300, 300), np.uint8)
    mask[40:40 + sil.shape[0], 70:70 + sil.shape[1]] = sil * 255
    fit = fit_address(mask, templates)
    assert fit.azimuth_deg == t.azimuth_deg and fit.iou > 0.9
    truth = (t.joints + 0.5) * s - 0.5 + [70, 40]
    np.testing.assert_allclose(fit.uv, truth, atol=1.5)


def test_fit_on_a_synthetic_address_frame(templates: list) -> None:
    from golf_tracking.core.mocap.skeleton import JOINT_INDEX

    for view in ("face-on", "down-the-line"):
        cfg = synth.SynthConfig(width=320, height=240, view=view, seed=5)  # starts 0.3 s before address
        f = next(synth.Synthesizer(MOCAP, cfg).frames())
        fit = fit_address(f.mask, templates)
        truth = f.joints_px[[JOINT_INDEX[n] for n in JOINTS_2D]]
        err = np.linalg.norm(fit.uv - truth, axis=1)
        assert fit.iou > 0.8 and err.max() < 2.0, (view, err)


def test_hidden_at_address_down_the_line(templates: list) -> None:
    """Down the line the far (left) knee and ankle are behind the near leg at address: the fitted
    template's depths flag them when their patch overlaps the near joint's; face-on nothing is."""
    from golf_tracking.core.mocap.skeleton import JOINT_INDEX

    expected = {"face-on": [], "down-the-line": ["left_knee", "left_ankle"]}
    for view, names in expected.items():
        cfg = synth.SynthConfig(width=320, height=240, view=view, seed=5)
        f = next(synth.Synthesizer(MOCAP, cfg).frames())
        fit = fit_address(f.mask, templates)
        assert fit.depth.shape == (len(JOINTS_2D),)
        truth = f.joints_px[[JOINT_INDEX[n] for n in JOINTS_2D]]
        hidden = hidden_at_address(truth, fit.depth, 9.0)  # 1.5 patch radii at 320x240
        assert [n for n, h in zip(JOINTS_2D, hidden) if h] == names, (view, fit.depth)


def test_hidden_at_address_rule() -> None:
    uv = np.array([[0.0, 0.0], [5.0, 0.0], [30.0, 0.0], [np.nan, np.nan]])
    z = np.array([4.0, 4.3, 5.0, 1.0])
    # Only the joint 5 px behind a nearer one is hidden; far apart or without a position, nothing.
    assert hidden_at_address(uv, z, 10.0).tolist() == [False, True, False, False]
    assert not hidden_at_address(uv, z, 10.0, min_gap_m=0.5).any()  # 0.3 m is not enough in front
    with pytest.raises(ValueError, match="depth"):
        hidden_at_address(uv, z[:2], 10.0)


def test_fit_rejects_unusable_masks(templates: list) -> None:
    with pytest.raises(ValueError, match="no foreground"):
        fit_address(np.zeros((100, 100), bool), templates)
    tiny = np.zeros((100, 100), bool)
    tiny[40:60, 40:50] = True
    with pytest.raises(ValueError, match="px tall"):
        fit_address(tiny, templates)
    with pytest.raises(ValueError, match="at least one template"):
        fit_address(tiny, [])
