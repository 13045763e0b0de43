"""3-D accuracy on a swing the motion model has never seen: the model is rebuilt without one library
swing, that swing is rendered (320x240, 30 fps, a golfer 6 % larger and a CameraInfo focal 5 % longer
than the truth, neither told to the fit) and fitted over every frame, initialisation included.

The fit's observations are made from the rendering's ground truth (the silhouette, head / knees /
ankles and club points with 1 px Gaussian noise -- 2 px at 640x480 --, mu_init with a smooth bias),
i.e. what the fit does with good trackers; the suite's own trackers feed the fit in the node and bag
tests. ``benchmarks/bench_optimizer.py`` measures all six swings in both views at 640x480.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from golf_tracking.core.fit import FitConfig, FrameInput, ModelPoser, MotionFitter, default_table
from golf_tracking.core.metrics import pose3d as m3
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.mocap.swings import Swing
from golf_tracking.core.model.motion_model import MotionModel, build_model, load_training_swings
from golf_tracking.core.paths import LIBRARY
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, SynthFrame

#: docs/BENCHMARKS.md's 3-D target for held-out swings, size and focal not told: MPJPE <= 60 mm.
MPJPE_TARGET_MM = 60.0
#: Its reprojection target, median <= 5 px at 640x480, at this test's 320x240.
REPROJ_TARGET_PX = 5.0 * 240 / 480
NOISE_PX = 1.0
MU_BIAS = 0.03


@pytest.fixture(scope="module")
def library() -> list[Swing]:
    return load_training_swings("full_swing")


def _held_out_model(library: list[Swing], held: str) -> tuple[Swing, MotionModel]:
    files = LIBRARY["full_swing"]
    (index,) = [k for k, f in enumerate(files) if Path(f).stem == held]
    model = build_model([s for k, s in enumerate(library) if k != index], "full_swing")
    assert Path(files[index]).name not in model.sources and len(model.sources) == len(files) - 1
    return library[index], model


def _inputs(frames: list[SynthFrame], names: tuple[str, ...], seed: int) -> list[FrameInput]:
    """Observations from the truth: joint and club points with NOISE_PX noise, mu_init biased by up to
    MU_BIAS in the middle of the swing."""
    rng = np.random.default_rng(seed)
    out = []
    for k, f in enumerate(frames):
        uv = np.full((len(names), 2), np.nan)
        conf = np.zeros(len(names))
        for i, name in enumerate(names):
            p = f.joints_px[JOINT_INDEX[name]] if name in JOINT_INDEX else \
                {"hands": f.club_px[0], "club_head": f.club_px[1]}.get(name)
            if p is not None and np.isfinite(p).all():
                uv[i] = p + rng.normal(size=2) * NOISE_PX
                conf[i] = 1.0
        mu = float(np.clip(f.mu + MU_BIAS * np.sin(np.pi * k / (len(frames) - 1)), 0.0, 1.0))
        out.append(FrameInput(f.stamp_ns, f.image, f.mask, uv, conf, f.club_px, mu))
    return out


@pytest.mark.parametrize(("held", "view", "seed"), [("64_07", "face-on", 0), ("64_04", "down-the-line", 1)])
def test_a_held_out_swing_is_fitted_within_the_target(library: list[Swing], held: str, view: str,
                                                      seed: int) -> None:
    swing, model = _held_out_model(library, held)
    syn = Synthesizer(swing, SynthConfig(view=view, width=320, height=240, fps=30, seed=seed,
                                         body_scale=1.06))
    frames = list(syn.frames())
    assert len(frames) > 60  # the whole swing, address - 0.3 s .. finish + 0.3 s
    poser = ModelPoser(model)
    table = default_table(poser)
    fitter = MotionFitter(poser, syn.nominal_camera, table, FitConfig())
    pred = np.array([fitter.process(fin).joints for fin in _inputs(frames, table.names, seed)])
    truth = np.array([f.joints_cam for f in frames])
    assert m3.frame_coverage(pred, truth) == (len(frames), len(frames))  # every frame fitted
    mpjpe_mm = 1000 * m3.mpjpe(pred, truth)
    # target 60 mm; measured 32.3 (64_07 face-on) / 36.2 mm (64_04 down the line), 29-34 mm on other
    # swings, views and seeds: a margin of 1.7x (the model's mean swing alone is 66 mm from the swings)
    assert mpjpe_mm <= MPJPE_TARGET_MM, mpjpe_mm
    reproj = m3.median_reprojection_error(syn.camera.project(pred), np.array([f.joints_px for f in frames]))
    # target 2.5 px (5 px at 640x480), reprojected with the TRUE camera; measured 1.95 / 1.62 px
    assert reproj <= REPROJ_TARGET_PX, reproj
