"""Synthetic swings from any camera placement: height, tilt and framing follow the settings."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from golf_tracking.commands import synth as cmd
from golf_tracking.core.geometry.camera import placement_of
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

SWING_FILE = data_path("cmu_golf", "64_08.bvh")


def small(**kw: object) -> SynthConfig:
    base: dict[str, object] = dict(width=160, height=120, noise=0.0, distractors=False, frames_range=(0, 60))
    base.update(kw)
    return SynthConfig(**base)  # type: ignore[arg-type]  # SynthConfig checks its fields


def test_height_and_tilt_place_the_camera() -> None:
    syn = Synthesizer(SWING_FILE, small(view=135.0, camera_height=1.6, tilt=-10.0, distance=5.0))
    assert placement_of(syn.pose) == pytest.approx((135.0, 1.6, -10.0, 5.0), abs=1e-9)
    frame = next(syn.frames())
    # the ground truth follows the camera: the joints in the camera frame are the world joints moved
    np.testing.assert_allclose(syn.pose.camera_to_world(frame.joints_cam)[:, 2].min(), 0.0, atol=0.15)
    assert np.isfinite(frame.joints_px).all()


def test_framing_margin_tells_when_the_golfer_leaves_the_image() -> None:
    near = Synthesizer(SWING_FILE, small(camera_height=1.6, tilt=10.0, distance=3.0))
    far = Synthesizer(SWING_FILE, small(camera_height=1.6, tilt=-10.0, distance=5.0))
    assert near.framing_margin() < 0.0 < far.framing_margin()
    pts = far.camera.project(far.pose.world_to_camera(far.world_points()))
    assert pts.shape[0] == far.num_frames and pts.shape[2] == 2
    assert far.framing_margin() == pytest.approx(
        min(pts[..., 0].min(), pts[..., 1].min(), 159 - pts[..., 0].max(), 119 - pts[..., 1].max())
    )


@pytest.mark.parametrize(
    ("kw", "msg"),
    [({"camera_height": 0.0}, "camera height"), ({"camera_height": float("nan")}, "camera height"),
     ({"tilt": 60.0}, "camera tilt"), ({"tilt": float("inf")}, "camera tilt")],
)
def test_bad_placements_are_refused(kw: dict[str, float], msg: str) -> None:
    with pytest.raises(SynthError, match=msg):
        SynthConfig(**kw)  # type: ignore[arg-type]  # the bad values are the point


def test_cli_takes_height_and_tilt(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    base = ["--mocap", str(SWING_FILE), "--out", str(tmp_path / "b")]
    cfg = cmd.config_from_args(parser.parse_args(base + ["--azimuth", "45", "--camera-height", "1.6",
                                                         "--tilt", "-10"]))
    assert (cfg.view, cfg.camera_height, cfg.tilt) == (45.0, 1.6, -10.0)
    assert cmd.config_from_args(parser.parse_args(base)).tilt is None
    assert cmd.run(parser.parse_args(base + ["--tilt", "80"])) == 2
    assert "camera tilt must be in [-45, 45]" in capsys.readouterr().err
    assert cmd.run(parser.parse_args(base + ["--camera-height", "-1"])) == 2
    assert "camera height" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
