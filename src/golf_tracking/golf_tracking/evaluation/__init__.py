"""Evaluation of a run against ground truth (``golf-swing eval``).

``EVALUATORS`` lists module names under this package; each exposes
``evaluate(run: RunData, truth: TruthData) -> dict[str, float]`` returning flat metric keys.
"""

EVALUATORS: list[str] = [
    "masks_club",
    "joints2d",
    "pose3d",
    "swing_metrics",
]
