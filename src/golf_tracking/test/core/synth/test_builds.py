"""Golfers of other builds: standing height and per-segment proportions, in the skeleton and the renders."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
from synth_configs import quiet

from golf_tracking.commands import synth as cmd
from golf_tracking.core.mocap.errors import MocapError
from golf_tracking.core.mocap.proportions import (
    PROPORTION_SD,
    SEGMENTS,
    leg_length,
    parse_proportions,
    random_proportions,
    standing_height,
    with_proportions,
)
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, Skeleton
from golf_tracking.core.mocap.swings import Swing, load_swing
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

SWING_FILE = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def swing() -> Swing:
    return load_swing(SWING_FILE)



def test_standing_height_and_segment_factors() -> None:
    sk = Skeleton()
    h = standing_height(sk)
    assert 1.50 < h < 1.53  # CMU subject 64 with straight legs
    assert standing_height(sk.scaled(1.2)) == pytest.approx(1.2 * h)
    longer = with_proportions(sk, {"thigh": 1.1, "forearm": 0.9})
    thigh = np.linalg.norm(sk.offsets[JOINT_INDEX["left_knee"]])
    assert np.linalg.norm(longer.offsets[JOINT_INDEX["left_knee"]]) == pytest.approx(1.1 * thigh)
    assert np.linalg.norm(longer.offsets[JOINT_INDEX["right_wrist"]]) == pytest.approx(
        0.9 * np.linalg.norm(sk.offsets[JOINT_INDEX["right_wrist"]])
    )
    # 10 % longer thighs raise the pelvis (and the stature) by 10 % of the mean thigh
    knees = [JOINT_INDEX["left_knee"], JOINT_INDEX["right_knee"]]
    mean_thigh = np.mean(np.linalg.norm(sk.offsets[knees], axis=1))
    assert leg_length(longer) - leg_length(sk) == pytest.approx(0.1 * mean_thigh, rel=1e-6)
    assert standing_height(longer) - h == pytest.approx(0.1 * mean_thigh, rel=1e-6)
    untouched = [j for j in range(sk.num_joints) if sk.names[j] not in ("left_knee", "right_knee",
                                                                       "left_wrist", "right_wrist")]
    np.testing.assert_array_equal(longer.offsets[untouched], sk.offsets[untouched])


def test_random_builds_are_seeded_and_spread_a_few_percent() -> None:
    a, b = random_proportions(3), random_proportions(3)
    assert a == b and list(a) == list(SEGMENTS)
    assert random_proportions(4) != a
    logs = np.log([list(random_proportions(s).values()) for s in range(200)])
    assert np.std(logs) == pytest.approx(PROPORTION_SD, rel=0.15)
    assert np.abs(logs).max() <= 2.5 * PROPORTION_SD + 1e-12
    assert parse_proportions("random:3") == a


def test_parse_proportions_and_bad_specs() -> None:
    assert parse_proportions("forearm=1.1, thigh=0.95") == {"forearm": 1.1, "thigh": 0.95}
    assert parse_proportions("") == {}
    for spec, msg in (("neck=1.1", "unknown body segment 'neck'"), ("thigh=2", "must be in"),
                      ("thigh", "expected SEGMENT=FACTOR"), ("thigh=abc", "expected SEGMENT=FACTOR"),
                      ("thigh=1,thigh=1.1", "given twice"), ("random:x", "integer seed")):
        with pytest.raises(MocapError, match=msg):
            parse_proportions(spec)


def test_render_stands_at_the_requested_height_with_the_feet_on_the_ground(swing: Swing) -> None:
    build = (("thigh", 1.08), ("torso", 0.94), ("forearm", 1.1))
    syn = Synthesizer(swing, quiet(golfer_height=1.85, proportions=build))
    assert syn.golfer_height == pytest.approx(1.85)
    assert standing_height(syn.skeleton) == pytest.approx(1.85)
    # the ground truth follows the build: bone lengths of the rendered joints are the build's
    frame = next(iter(syn.frames()))
    p = syn.pose.camera_to_world(frame.joints_cam)
    k, a = JOINT_INDEX["left_knee"], JOINT_INDEX["left_ankle"]
    assert np.linalg.norm(p[k] - p[a]) == pytest.approx(np.linalg.norm(syn.skeleton.offsets[a]), rel=1e-9)
    w = JOINT_INDEX["left_wrist"]
    ratio = np.linalg.norm(syn.skeleton.offsets[w]) / np.linalg.norm(Skeleton().offsets[w])
    assert ratio == pytest.approx(1.1 * syn.body_scale)
    # at address the lowest toe tip is on the ground and the ankles straddle the origin
    addr = syn.phase_frames["address"]
    q = syn.pose.camera_to_world(list(syn.frames())[addr].joints_cam)
    toes = min(q[JOINT_INDEX["left_toe_tip"], 2], q[JOINT_INDEX["right_toe_tip"], 2])
    assert abs(toes) < 0.01
    mid = 0.5 * (q[JOINT_INDEX["left_ankle"]] + q[JOINT_INDEX["right_ankle"]])
    np.testing.assert_allclose(mid[:2], 0.0, atol=0.01)
    # without a build the performer is only scaled (the default renders are unchanged)
    plain = Synthesizer(swing, quiet(golfer_height=1.85))
    assert plain.body_scale == pytest.approx(1.85 / standing_height(Skeleton()))


def test_bad_build_settings_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SynthError, match="golfer height"):
        SynthConfig(golfer_height=0.4)
    with pytest.raises(SynthError, match="unknown body segment"):
        SynthConfig(proportions=(("tail", 1.0),))
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    out = tmp_path / "b"
    bad = ((["--height", "3"], "golfer height"), (["--proportions", "arm=1"], "unknown body segment"))
    for extra, msg in bad:
        assert cmd.run(parser.parse_args(["--mocap", str(SWING_FILE), "--out", str(out), *extra])) == 2
        assert msg in capsys.readouterr().err
    assert not out.exists()
    args = parser.parse_args(["--mocap", str(SWING_FILE), "--out", str(out), "--height", "1.7",
                              "--proportions", "random:2"])
    cfg = cmd.config_from_args(args)
    assert cfg.golfer_height == 1.7 and dict(cfg.proportions) == random_proportions(2)
