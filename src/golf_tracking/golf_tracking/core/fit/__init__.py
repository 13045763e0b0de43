"""The motion fit: a PCA motion model fitted to each frame over a sliding window of frames.

Modules, in the order the data flows: :mod:`.observations` (frame in -> what the objective observes),
:mod:`.poser` (the body model posed by the state), :mod:`.window` (state layout, observations, history),
:mod:`.terms` and :mod:`.priors` (one class per data term, the linear priors) composed by
:mod:`.objective`, :mod:`.solver` (damped least squares; the minimiser is injectable), :mod:`.initialise`
(where the track starts), :mod:`.hypotheses` (mu_t hypotheses at the downswing), :mod:`.fitter` (the
sequential fitter), with :mod:`.config`, :mod:`.weights`, :mod:`.rays`, :mod:`.correspondences` and
:mod:`.errors` (:class:`FitError`, the package's one error type).
"""

from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.correspondences import MatchConfig, match_points
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.fitter import FrameResult, MotionFitter
from golf_tracking.core.fit.hypotheses import TimeHypotheses
from golf_tracking.core.fit.objective import DATA_TERMS, TERMS, WindowFit, WindowObjective
from golf_tracking.core.fit.observations import FrameInput, ObservationBuilder
from golf_tracking.core.fit.poser import (
    OBSERVATIONS,
    BodyBatch,
    ModelPoser,
    ObservationTable,
    Poser,
    default_poser,
    default_table,
)
from golf_tracking.core.fit.priors import PRIOR_TERMS, LinearPriors, PriorContext
from golf_tracking.core.fit.solver import (
    LeastSquaresProblem,
    Minimiser,
    SolverConfig,
    SolveResult,
    solve,
)
from golf_tracking.core.fit.terms import Term
from golf_tracking.core.fit.weights import ObjectiveWeights
from golf_tracking.core.fit.window import (
    FrameEstimate,
    FrameObservation,
    History,
    StateLayout,
)

__all__ = [
    "DATA_TERMS",
    "OBSERVATIONS",
    "PRIOR_TERMS",
    "TERMS",
    "BodyBatch",
    "FitConfig",
    "FitError",
    "FrameEstimate",
    "FrameInput",
    "FrameObservation",
    "FrameResult",
    "History",
    "LeastSquaresProblem",
    "LinearPriors",
    "MatchConfig",
    "Minimiser",
    "ModelPoser",
    "MotionFitter",
    "ObjectiveWeights",
    "ObservationBuilder",
    "ObservationTable",
    "Poser",
    "PriorContext",
    "SolveResult",
    "SolverConfig",
    "StateLayout",
    "Term",
    "TimeHypotheses",
    "WindowFit",
    "WindowObjective",
    "default_poser",
    "default_table",
    "match_points",
    "solve",
]
