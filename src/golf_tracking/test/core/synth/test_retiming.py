"""Synthetic swings re-timed between their key postures (tour speed): the poses are the source's, their
timing, the ground truth and the motion blur follow the requested tempo and downswing."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
from synth_configs import quiet

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_phase, msg_to_scalars
from golf_tracking.bagio import BagReader
from golf_tracking.commands import synth as cmd
from golf_tracking.core.mocap.keyposes import KEY_POSTURES, hands_midpoint
from golf_tracking.core.mocap.swings import Swing, load_swing
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, synthesize

SWING_FILE = data_path("cmu_golf") / "variant_rig" / "64_04.bvh"
TOUR: dict[str, float] = dict(tempo=3.0, downswing_s=0.28)


@pytest.fixture(scope="module")
def swing() -> Swing:
    return load_swing(SWING_FILE)



def key_video_times(syn: Synthesizer) -> np.ndarray:
    """(4,) s: video times of the key postures (address after the margin, then the phase durations)."""
    t = syn.timing
    start = syn.swing.keys.address / syn.swing.clip.frame_rate - syn.t_start
    return start + np.concatenate([[0.0], np.cumsum([t.backswing, t.downswing, t.follow])])


@pytest.mark.parametrize("fps", [30.0, 60.0])
def test_retimed_clip_hits_the_requested_timing_at_the_key_postures(swing: Swing, fps: float) -> None:
    native = Synthesizer(swing, quiet(fps=fps))
    syn = Synthesizer(swing, quiet(fps=fps, **TOUR))
    assert native.source_timing.tempo < 2.0 and native.source_timing.downswing > 0.4  # practice speed
    assert syn.timing.tempo == pytest.approx(3.0) and syn.timing.downswing == pytest.approx(0.28)
    kt = key_video_times(syn)
    src_keys = swing.keys.as_array() / swing.clip.frame_rate
    np.testing.assert_allclose(syn.source_time(kt), src_keys, atol=1e-12)
    # truth key frames: the nearest video frame of each key posture; 0.28 s is 8-9 frames at 30 fps
    assert syn.phase_frames == {k: int(round(t * fps)) for k, t in zip(KEY_POSTURES, kt, strict=True)}
    down = syn.phase_frames["impact"] - syn.phase_frames["top"]
    assert abs(down - 0.28 * fps) <= 1
    # mu at the key postures is exactly the model's key time
    np.testing.assert_allclose(syn.mu_at(kt), syn.key_times, atol=1e-12)
    # the poses at the key postures are the source's
    nkt = src_keys - native.t_start
    for a, b in zip(kt, nkt, strict=True):
        np.testing.assert_allclose(
            syn.geometry(float(a)).joints_world, native.geometry(float(b)).joints_world, atol=1e-9
        )


def test_retimed_clip_is_monotonic_smooth_and_seeded(swing: Swing) -> None:
    syn = Synthesizer(swing, quiet(**TOUR))
    src = syn.source_time(syn.times)
    assert np.all(np.diff(src) > 0.0)
    # bounded second differences per video frame: the source advances smoothly (no speed jump
    # between frames larger than the downswing's own acceleration allows)
    rate = np.diff(src) * syn.config.fps  # source s per video s, frame to frame
    assert rate.max() < 2.5 and rate.min() > 0.5
    assert np.max(np.abs(np.diff(rate))) < 0.25
    a = synthesize(swing, quiet(width=64, height=48, seed=4, noise=2.0, **TOUR))
    b = synthesize(swing, quiet(width=64, height=48, seed=4, noise=2.0, **TOUR))
    assert len(a.frames) == syn.num_frames
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a.frames, b.frames, strict=True))
    assert a.phase_frames == syn.phase_frames


def test_hand_speed_and_motion_blur_follow_the_new_speed(swing: Swing) -> None:
    native = Synthesizer(swing, quiet())
    syn = Synthesizer(swing, quiet(**TOUR))
    impact = float(key_video_times(syn)[2])
    native_impact = swing.keys.impact / swing.clip.frame_rate - native.t_start
    h = 1e-3

    def hand_velocity(s: Synthesizer, t: float) -> np.ndarray:
        p = [s.geometry(t + d).joints_world for d in (-h, h)]
        return np.asarray((hands_midpoint(p[1]) - hands_midpoint(p[0])) / (2 * h))

    # chain rule: the hands' velocity at impact is the source's times the warp's rate there
    rate = float(syn.warp.rate(impact)) if syn.warp is not None else 1.0
    assert rate > 1.2
    np.testing.assert_allclose(hand_velocity(syn, impact), rate * hand_velocity(native, native_impact),
                               rtol=1e-3, atol=1e-3)
    # the club head's sweep over the 1/250 s shutter grows by the same factor (more blur sub-frames)
    def sweep(s: Synthesizer, t: float) -> float:
        c = s.geometry(t).club
        return float(np.linalg.norm(c.head[-1] - c.head[0]))

    assert sweep(syn, impact) == pytest.approx(rate * sweep(native, native_impact), rel=0.02)
    long = Synthesizer(swing, quiet(exposure=1 / 60, **TOUR))
    assert sweep(long, impact) > 3.0 * sweep(syn, impact)
    # peak hand speed over the rendered frames: faster than the practice swing's
    def peak(s: Synthesizer) -> float:
        p = np.array([hands_midpoint(s.geometry(float(t)).joints_world) for t in s.times])
        return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) * s.config.fps)

    assert peak(syn) > 1.3 * peak(native)


def test_retiming_errors() -> None:
    with pytest.raises(SynthError, match="frames_range"):
        SynthConfig(tempo=3.0, frames_range=(10, 100))
    with pytest.raises(SynthError, match="tempo must be"):
        SynthConfig(tempo=0.0)
    with pytest.raises(SynthError, match="downswing_s must be"):
        SynthConfig(downswing_s=float("nan"))


def test_cli_writes_retimed_truth(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    out = tmp_path / "bag"
    argv = ["--mocap", str(SWING_FILE), "--out", str(out), "--size", "64x48", "--tempo", "3",
            "--downswing-s", "0.28", "--shutter-s", "0.008", "--fps", "60"]
    args = parser.parse_args(argv)
    cfg = cmd.config_from_args(args)
    assert (cfg.tempo, cfg.downswing_s, cfg.follow_s, cfg.exposure) == (3.0, 0.28, None, 0.008)
    assert cmd.run(args) == 0
    assert "tempo 3.00, downswing 0.280 s" in capsys.readouterr().out
    syn = Synthesizer(SWING_FILE, cfg)
    with BagReader(out) as bag:
        synth = msg_to_scalars(bag.read(cmd.GT_SYNTH)[0][1])
        values = dict(zip(synth.names, synth.values, strict=True))
        assert values["tempo"] == pytest.approx(3.0) and values["downswing_s"] == pytest.approx(0.28)
        assert values["exposure_s"] == pytest.approx(0.008) and values["fps"] == 60.0
        events = [msg_to_phase(m) for _, m in bag.read(contract.GT_PHASES.name)]
        assert {e.phase: e.event_stamp_ns for e in events} == syn.phase_stamps_ns
        mus = [float(msg_to_scalars(m).values[0]) for _, m in bag.read(cmd.GT_MODEL_STATE)]
        np.testing.assert_allclose(mus, syn.mu_at(syn.times), atol=1e-12)
        assert len(mus) == syn.num_frames
