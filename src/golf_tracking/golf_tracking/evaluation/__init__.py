"""Evaluation of a run against ground truth (``golf-swing eval``).

``EVALUATORS`` lists module names under this package; each exposes
``evaluate(run: RunData, truth: TruthData) -> dict[str, float]`` returning flat metric keys, every group
with its ``<group>_coverage`` (see ``runner.low_coverage``).
"""

__all__ = ["EVALUATORS"]

EVALUATORS: list[str] = [
    "masks_club",
    "joints2d",
    "pose3d",
    "swing_metrics",
]
