"""The model choice: each candidate's cost at the key postures tells a left-handed golfer from a
right-handed one (rendered swings, observations from the ground truth), the chooser's hold-back rules,
and bad input."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest

from golf_tracking.core.fit import FitConfig, FitError, FrameInput, ModelPoser, default_table
from golf_tracking.core.fit.choice import KEY_FRAMES, ModelChooser, candidate_name, choose, model_costs
from golf_tracking.core.mocap.skeleton import JOINT_INDEX
from golf_tracking.core.model.motion_model import load_default_model
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

POSERS = {candidate_name("full_swing", h): ModelPoser(load_default_model("full_swing", h))
          for h in ("right", "left")}
TABLE = default_table(POSERS["full_swing/right"])


@cache
def _video(handedness: str, view: str) -> tuple[Synthesizer, list[FrameInput], int]:
    """Frames address - 1 .. address + 3 of a rendered 64_08 (320x240) as the fit's inputs from the
    ground truth, and the position of the address frame among them."""
    syn = Synthesizer(data_path("cmu_golf", "64_08.bvh"),
                      SynthConfig(view=view, width=320, height=240, seed=1, handedness=handedness))
    a = syn.phase_frames["address"]
    inputs = []
    for f in syn.frames():
        if f.index < a - 1:
            continue
        if f.index > a + KEY_FRAMES:
            break
        uv = np.full((len(TABLE.names), 2), np.nan)
        for i, name in enumerate(TABLE.names):
            uv[i] = f.joints_px[JOINT_INDEX[name]] if name in JOINT_INDEX else f.club_px[
                0 if name == "hands" else 1]
        inputs.append(FrameInput(f.stamp_ns, f.image, f.mask, uv, np.ones(len(uv)), f.club_px, f.mu))
    return syn, inputs, 1


@pytest.mark.parametrize("view", ["face-on", "down-the-line"])
@pytest.mark.parametrize("handedness", ["right", "left"])
def test_the_golfers_own_handedness_costs_least(handedness: str, view: str) -> None:
    syn, inputs, address = _video(handedness, view)
    costs = model_costs(POSERS, inputs, {address: "address"}, syn.nominal_camera, FitConfig())
    other = "left" if handedness == "right" else "right"
    # measured: face-on 23-55x (the joints' labels), down the line 3-5.5x (perspective)
    assert costs[f"full_swing/{other}"] > 2 * costs[f"full_swing/{handedness}"], costs
    choice = choose(costs)
    assert (choice.stroke, choice.kind, choice.handedness) == ("swing", "full_swing", handedness)


def test_choose_takes_the_least_finite_cost() -> None:
    c = choose({"putt/right": float("nan"), "full_swing/left": 2.0, "full_swing/right": 3.0})
    assert (c.stroke, c.handedness) == ("swing", "left") and np.isnan(c.costs["putt/right"])
    assert choose({"putt/left": 1.0, "putt/right": 1.0}, left_prior={}).handedness == "left"  # a tie: first
    assert choose({"full_swing/left": 1.0, "full_swing/right": 1.2}).handedness == "right"  # within 1.25
    assert choose({"full_swing/left": 1.0, "full_swing/right": 1.3}).handedness == "left"
    assert choose({"putt/left": 1.0, "putt/right": 1.4}).handedness == "right"  # within 1.5
    with pytest.raises(FitError, match="left_prior"):
        choose({"putt/left": 1.0}, left_prior={"putt": 0.0})
    with pytest.raises(FitError, match="finite"):
        choose({"full_swing/right": float("inf")})
    syn, inputs, _ = _video("right", "face-on")
    with pytest.raises(FitError, match="key posture"):
        model_costs(POSERS, inputs, {}, syn.nominal_camera, FitConfig())
    with pytest.raises(FitError, match="outside"):
        model_costs(POSERS, inputs, {len(inputs): "top"}, syn.nominal_camera, FitConfig())


@dataclass
class _Frame:
    stamp_ns: int


def test_the_chooser_holds_frames_until_address_and_top_are_known() -> None:
    fixed = ModelChooser("left", "putt")
    assert not fixed.pending and not fixed.hold(_Frame(0))
    assert fixed.poser.model.kind == "putt" and fixed.poser.model.handedness == "left"
    assert fixed.evidence()[1][:2].tolist() == [1.0, 1.0]  # putt, left-handed
    ch = ModelChooser(decision_frames=50)
    for k in range(10):
        assert ch.hold(_Frame(k))
    ch.phase("address", 2)
    ch.phase("top", 8)
    assert not ch.ready()  # two frames from the top held, KEY_FRAMES needed
    ch.hold(_Frame(10))
    assert ch.ready()
    assert [f.stamp_ns for f in ch.take_held()] == list(range(11))
    cap = ModelChooser(decision_frames=3)
    for k in range(3):
        cap.hold(_Frame(k))
    assert cap.ready()
    eos = ModelChooser()
    eos.end_of_stream(1)
    eos.hold(_Frame(0))
    assert not eos.ready() and eos.ready(force=True)
    eos.hold(_Frame(1))
    assert eos.ready()
    got = eos.decide([], None, FitConfig(), TABLE)  # nothing to judge by: the default model
    assert (got.kind, got.handedness) == ("full_swing", "right") and not eos.pending


def test_bad_chooser_settings_are_refused() -> None:
    with pytest.raises(FitError, match="handedness"):
        ModelChooser("both")
    with pytest.raises(FitError, match="stroke"):
        ModelChooser(stroke="chip")
    with pytest.raises(FitError, match="decision_frames"):
        ModelChooser(decision_frames=0)
