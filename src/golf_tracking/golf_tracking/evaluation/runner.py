"""Call every evaluator in golf_tracking.evaluation.EVALUATORS and merge their flat metric dicts; check
their coverages (every ``<group>_coverage`` key: the fraction of truth frames, joints or events the run
has an estimate for) against a floor."""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence

from golf_tracking.evaluation import EVALUATORS
from golf_tracking.evaluation.data import RunData, TruthData

#: Default floor of ``golf-swing eval --min-coverage``. Every bundled bag scores 1.0 on every coverage
#: (an estimate in every truth frame, all four phases, every swing metric); the issue's club target is
#: "an estimate in > 95 % of the frames", and a fit or tracker that loses a tenth of the frames fails.
MIN_COVERAGE = 0.95


class EvaluationError(RuntimeError):
    """An evaluator failed or returned something that is not a flat {str: float} dict."""


def evaluate(run: RunData, truth: TruthData,
             evaluators: Sequence[str] | None = None) -> dict[str, float | None]:
    """Merged metrics of all evaluators; NaN / inf become None (JSON null). Keys must not collide."""
    merged: dict[str, float | None] = {}
    reported_by: dict[str, str] = {}
    for name in (EVALUATORS if evaluators is None else evaluators):
        mod = importlib.import_module(f"golf_tracking.evaluation.{name}")
        try:
            out = mod.evaluate(run, truth)
        except Exception as exc:
            raise EvaluationError(f"evaluator {name} failed: {type(exc).__name__}: {exc}") from exc
        if not isinstance(out, dict):
            raise EvaluationError(f"evaluator {name} returned {type(out).__name__}, not a dict")
        for k, v in out.items():
            if k in reported_by:
                raise EvaluationError(f"metric {k!r} reported by both {reported_by[k]} and {name}")
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise EvaluationError(f"evaluator {name}: metric {k!r} = {v!r} is not a "
                                      "number") from None
            merged[k] = f if math.isfinite(f) else None
            reported_by[k] = name
    return merged


def low_coverage(metrics: dict[str, float | None], min_coverage: float) -> dict[str, float | None]:
    """The ``*_coverage`` metrics below ``min_coverage`` (a coverage that is None, i.e. NaN, is low)."""
    return {k: v for k, v in sorted(metrics.items())
            if k.endswith("_coverage") and (v is None or v < min_coverage)}


def parse_bound(text: str) -> tuple[str, str, float]:
    """``"KEY<=VALUE"`` or ``"KEY>=VALUE"`` -> (key, operator, value); ValueError otherwise."""
    for op in ("<=", ">="):
        key, sep, value = text.partition(op)
        if sep and key.strip():
            return key.strip(), op, float(value)
    raise ValueError(f"a bound is KEY<=VALUE or KEY>=VALUE, got {text!r}")


def bound_failures(metrics: dict[str, float | None],
                   bounds: list[tuple[str, str, float]]) -> list[str]:
    """The bounds a run misses, as "key = value (bound op limit)"; a metric that is absent or None
    (NaN) misses its bound."""
    out = []
    for key, op, limit in bounds:
        v = metrics.get(key)
        if v is None or not (v <= limit if op == "<=" else v >= limit):
            out.append(f"{key} = {v} (bound {op} {limit:g})")
    return out
