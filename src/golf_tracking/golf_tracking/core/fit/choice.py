"""Which motion model explains the images: stroke (full swing or putt) and handedness.

Each candidate of the library (the full-swing and putt models, each as captured and mirrored,
``MotionModel.mirrored``) is fitted by the sequential fitter to a few frames from each known key
posture (address, top), starting at the model's own key time there; the candidate of lowest cost wins,
the cost being the geometric mean over the postures of the mean per-frame cost (each posture counts
alike: at the top, where the club is hard to see, costs run ten times the address's), a left-handed
model's taken :data:`LEFT_PRIOR` times (left-handed golfers are the few).

What tells the handedness apart: a left-handed golfer seen from azimuth a and a right-handed one seen
from a + 180 deg cast nearly the same silhouette, with left and right joints on opposite sides, so
face-on the 2-D joints' labels (from the address fit, :mod:`golf_tracking.core.joints.handed_init`) make
the wrong model cost several times the right one; down the line (where the synthetic left-hander is
filmed from the target side and both golfers' silhouettes agree) only perspective does: the club and
the arms move toward the camera for one and away for the other, which the address posture shows best.

The stroke cue of the club track (:class:`golf_tracking.core.club.stroke.StrokeCue`, the hands' rise in
shaft lengths) decides the kind when it is clear: above ``PuttConfig.swing_rise`` only the full-swing
models are tried, below :data:`PUTT_RISE` once the top is known (or the stream has ended: a full swing
always lifts the hands) only the putt models, else both.

``model_costs(posers, inputs, starts, camera, config)`` -> {candidate: cost}; ``choose(costs)`` ->
:class:`ModelChoice`; :class:`ModelChooser` holds the frames of a stream until the key postures are
known; ``candidate_name(kind, handedness)`` and :data:`CANDIDATES` name the candidates
("full_swing/right", ...).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.club.stroke import PuttConfig, StrokeCue
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.fitter import MotionFitter
from golf_tracking.core.fit.observations import FrameInput
from golf_tracking.core.fit.poser import ModelPoser, ObservationTable, default_table
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.model.motion_model import MotionModel, load_default_model

__all__ = ["CANDIDATES", "HANDEDNESS", "KEY_FRAMES", "LEFT_PRIOR", "PUTT_RISE", "STROKES", "ModelChoice",
           "ModelChooser", "candidate_name", "choose", "model_costs"]

#: Stroke kinds (swing.json ``stroke``) and the motion-model kind of each.
STROKES: dict[str, str] = {"swing": "full_swing", "putt": "putt"}
#: Handedness values.
HANDEDNESS: tuple[str, ...] = ("right", "left")
#: Every candidate of the library as (model kind, handedness).
CANDIDATES: tuple[tuple[str, str], ...] = tuple((k, h) for k in STROKES.values() for h in HANDEDNESS)
#: Frames fitted from each key posture on.
KEY_FRAMES = 3
#: Hands' rise (shaft lengths) under which only the putt models are tried.
PUTT_RISE = 0.1
#: Factor by which a left-handed model's cost must beat the right-handed one's, by model kind: about
#: one golfer in ten is left-handed, and down the line (perspective the only cue) the right-handed
#: golfers' cost with the mirrored model came down to 0.92x their own model's, the left-handed golfers'
#: to 1.41x (48 full swings of bench_strokes.py); a putt, whose stance is nearly symmetric, to 0.74x
#: and 1.6x (6 putts down the line). The factors are set between those, on those cases.
LEFT_PRIOR: dict[str, float] = {"full_swing": 1.25, "putt": 1.5}


def candidate_name(kind: str, handedness: str) -> str:
    """The name of a candidate, e.g. ``"full_swing/left"``."""
    return f"{kind}/{handedness}"


@dataclass(frozen=True)
class ModelChoice:
    """The chosen model: stroke ('swing' | 'putt'), kind (the model kind), handedness ('right' |
    'left'), and the evidence: costs {candidate name: mean fitted cost at the key postures,
    dimensionless} (the candidates tried only)."""

    stroke: str
    kind: str
    handedness: str
    costs: dict[str, float]


def model_costs(
    posers: Mapping[str, ModelPoser],
    inputs: Sequence[FrameInput],
    starts: Mapping[int, str],
    camera: PinholeCamera,
    config: FitConfig,
    *,
    frames: int = KEY_FRAMES,
    table_of: Callable[[ModelPoser], ObservationTable] = default_table,
) -> dict[str, float]:
    """Mean cost of each candidate over short fits at the key postures.

    posers: {candidate name: poser}; inputs: the frames in stamp order (their ``joint_uv`` in the order
    of ``table_of(poser)``, the same for every candidate); starts: {index into inputs: key posture
    name ('address' | 'top' | 'impact' | 'finish')}: a fit of ``frames`` frames starts at each, with
    mu_init at the model's own key time of that posture. Returns {name: cost}: the geometric mean over
    the key postures of the mean per-frame cost there (0.5 |r|^2 of each window, as the fitter reports
    it), so that each posture counts alike however large its costs (the top, where the club is hard to
    see, has costs ten times the address's). Raises FitError without inputs or key postures.
    """
    if not inputs or not starts:
        raise FitError("model_costs: needs frames and at least one key posture")
    if frames < 1:
        raise FitError(f"model_costs: frames must be >= 1, got {frames}")
    out: dict[str, float] = {}
    for name, poser in posers.items():
        key_times = dict(zip(("address", "top", "impact", "finish"), poser.model.key_times))
        logs: list[float] = []
        for start, phase in sorted(starts.items()):
            if not 0 <= start < len(inputs):
                raise FitError(f"model_costs: key posture index {start} outside 0..{len(inputs) - 1}")
            mu = float(key_times[phase])
            fitter = MotionFitter(poser, camera, table_of(poser), config)
            costs = [fitter.process(replace(fin, mu_init=mu)).cost for fin in inputs[start: start + frames]]
            logs.append(float(np.log(max(float(np.mean(costs)), 1e-12))))
        out[name] = float(np.exp(np.mean(logs)))
    return out


def choose(costs: Mapping[str, float], left_prior: Mapping[str, float] | None = None) -> ModelChoice:
    """The candidate of lowest cost, a left-handed one's multiplied by ``left_prior[kind]`` (default
    :data:`LEFT_PRIOR`; a non-finite cost never wins; ties go to the first name given). Raises FitError
    when no candidate has a finite cost or a prior is not positive."""
    prior = LEFT_PRIOR if left_prior is None else left_prior
    if not all(np.isfinite(v) and v > 0 for v in prior.values()):
        raise FitError(f"choose: left_prior must be positive, got {dict(prior)}")
    finite = {k: v * (prior.get(k.split("/")[0], 1.0) if k.endswith("/left") else 1.0)
              for k, v in costs.items() if np.isfinite(v)}
    if not finite:
        raise FitError("choose: no candidate has a finite cost")
    best = min(finite, key=lambda k: finite[k])
    kind, handedness = best.split("/")
    stroke = next(s for s, k in STROKES.items() if k == kind)
    return ModelChoice(stroke, kind, handedness, {k: float(v) for k, v in costs.items()})


class ModelChooser:
    """The motion optimizer's model choice as frames stream in (rclpy-free).

    handedness: 'auto' | 'right' | 'left'; stroke: 'auto' | 'swing' | 'putt'; decision_frames: most
    frames held back. With neither 'auto' nothing is held and :attr:`poser` is the fixed model from the
    start. Otherwise :meth:`hold` keeps every frame (anything with ``stamp_ns``) until :meth:`ready`:
    address and top known (:meth:`phase`) with ``KEY_FRAMES`` frames from the top held, or
    ``decision_frames`` held, or the stream's last image held (:meth:`end_of_stream`); then
    :meth:`take_held` and :meth:`decide` (the frames as FrameInputs) set :attr:`choice` and :attr:`poser`.
    model_of(kind, handedness) gives each candidate's motion model (default: the shipped ones).
    """

    def __init__(self, handedness: str = "auto", stroke: str = "auto", decision_frames: int = 90, *,
                 model_of: Callable[[str, str], MotionModel] = load_default_model) -> None:
        if handedness not in ("auto", *HANDEDNESS):
            raise FitError(f"handedness must be auto, right or left, got {handedness!r}")
        if stroke not in ("auto", *STROKES):
            raise FitError(f"stroke must be auto, swing or putt, got {stroke!r}")
        if decision_frames < 1:
            raise FitError(f"decision_frames must be >= 1, got {decision_frames}")
        self.handedness, self.stroke, self.decision_frames = handedness, stroke, int(decision_frames)
        self.auto = "auto" in (handedness, stroke)
        self._posers: dict[str, ModelPoser] = {}
        self._model_of = model_of
        self.poser = self._poser(STROKES["swing" if stroke == "auto" else stroke],
                                 "right" if handedness == "auto" else handedness)
        self.choice: ModelChoice | None = None if self.auto else ModelChoice(
            stroke, STROKES[stroke], handedness, {})
        self.hand_rise = float("nan")
        self._held: list[Any] = []
        self._phases: dict[str, int] = {}
        self._last_stamp: int | None = None
        self._final = False  # the choice is made at the end of the stream (or forced)

    def _poser(self, kind: str, handedness: str) -> ModelPoser:
        name = candidate_name(kind, handedness)
        if name not in self._posers:
            self._posers[name] = ModelPoser(self._model_of(kind, handedness))
        return self._posers[name]

    @property
    def pending(self) -> bool:
        """True while frames are to be held (auto and not decided yet)."""
        return self.choice is None

    def hold(self, frame: Any) -> bool:
        """Keep ``frame`` back while the choice is pending; False (fit it now) otherwise."""
        if not self.pending:
            return False
        self._held.append(frame)
        return True

    def phase(self, name: str, stamp_ns: int) -> None:
        """A key posture detected in the image stamped ``stamp_ns`` (the first of each phase counts)."""
        self._phases.setdefault(name, int(stamp_ns))

    def end_of_stream(self, last_stamp_ns: int) -> None:
        """The stream's last image stamp: once it is held the choice is made."""
        self._last_stamp = int(last_stamp_ns)

    def ready(self, force: bool = False) -> bool:
        """Whether the choice can be made now (``force``: whenever frames are held)."""
        if not self.pending or not self._held:
            return False
        if force:
            self._final = True
            return True
        if len(self._held) >= self.decision_frames:
            return True
        stamps = [f.stamp_ns for f in self._held]
        if self._last_stamp is not None and stamps[-1] >= self._last_stamp:
            self._final = True
            return True
        top = self._phases.get("top")
        return "address" in self._phases and top is not None and sum(s >= top for s in stamps) >= KEY_FRAMES

    def take_held(self) -> list[Any]:
        """The frames held back, oldest first (the chooser forgets them)."""
        out, self._held = self._held, []
        return out

    def decide(self, inputs: Sequence[FrameInput], camera: PinholeCamera | None, config: FitConfig,
               table: ObservationTable) -> ModelChoice:
        """Choose among the candidates on ``inputs`` (the held frames); without a camera or frames the
        default (right-handed full swing, or what the parameters fix) is taken."""
        del table  # every candidate has the default table (same skeleton)
        hands = [h for h in HANDEDNESS if self.handedness in ("auto", h)]
        strokes = [s for s in STROKES if self.stroke in ("auto", s)]
        cue = StrokeCue()
        for fin in inputs:
            if fin.club_px is not None:
                cue.update(fin.club_px[0], fin.club_px[1])
        self.hand_rise = cue.rise
        if len(strokes) > 1 and np.isfinite(cue.rise):  # a clear cue decides the kind
            if cue.rise >= PuttConfig().swing_rise:
                strokes = ["swing"]
            elif cue.rise < PUTT_RISE and ("top" in self._phases or self._final):
                strokes = ["putt"]  # the stroke is over (or the stream), and the hands stayed low
        names = {candidate_name(STROKES[s], h): (STROKES[s], h) for s in strokes for h in hands}
        starts: dict[int, str] = {}
        stamps = [fin.stamp_ns for fin in inputs]
        for phase in ("address", "top"):
            if phase in self._phases and self._phases[phase] in stamps:
                starts[stamps.index(self._phases[phase])] = phase
        if not starts and inputs:
            starts = {0: "address"}
        costs: dict[str, float] = {n: float("nan") for n in names}
        if camera is not None and starts and len(names) > 1:
            posers = {n: self._poser(*kh) for n, kh in names.items()}
            costs = model_costs(posers, inputs, starts, camera, config)
        try:
            choice = choose(costs)
        except FitError:
            first = next(iter(names))
            kind, handedness = names[first]
            choice = ModelChoice(next(s for s, k in STROKES.items() if k == kind), kind, handedness, costs)
        self.choice = choice
        self.poser = self._poser(choice.kind, choice.handedness)
        return choice

    def evidence(self) -> tuple[tuple[str, ...], FloatArray]:
        """The decision as named scalars (the /golf/stroke contract): names and (n,) float64 values."""
        assert self.choice is not None
        c = self.choice
        names = ("putt", "left_handed", "hand_rise", "forced") + tuple(f"cost/{k}" for k in c.costs)
        values = [float(c.stroke == "putt"), float(c.handedness == "left"), self.hand_rise,
                  float(not self.auto)] + list(c.costs.values())
        return names, np.array(values, dtype=np.float64)

    def costs_text(self) -> str:
        """The evidence as text, for the log."""
        assert self.choice is not None
        return ", ".join(f"{k} {v:.2f}" for k, v in self.choice.costs.items()) or "none tried"
