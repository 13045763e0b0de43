"""Swing metrics of a run against the same metrics computed from the ground truth.

The truth side is :func:`golf_tracking.core.metrics.swing.compute_metrics` on the truth bag's
/ground_truth/joints_3d and /ground_truth/phases, with the true ``up`` direction from
/ground_truth/camera_pose when the bag has it (the run assumes a level camera, as the fitter does); the
run side is the last /golf/swing_metrics message (what swing.json reports). Keys: ``<metric>_err`` =
|run - truth| for every swing-level metric (``tempo_ratio_err``, ``backswing_s_err``,
``hand_speed_peak_mps_err``, ``x_factor_top_deg_err``, ...); NaN where either side lacks it;
``swing_metrics_coverage`` (metrics the run gives among those the truth gives) and
``swing_metrics_missing`` count the metrics the run lacks.
"""

from __future__ import annotations

import numpy as np

from golf_msgs_py import contract
from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.so3 import quaternion_to_matrix
from golf_tracking.core.metrics.kinematics import CAMERA_UP
from golf_tracking.core.metrics.swing import METRIC_NAMES, compute_metrics
from golf_tracking.evaluation.data import RunData, TruthData

# The latest frame's speed is not a property of the swing.
SWING_LEVEL = tuple(n for n in METRIC_NAMES if n != "hand_speed_mps")


def true_up(truth: TruthData) -> FloatArray:
    """(3,) the golfer frame's +z in the camera optical frame (camera_pose rotation @ z), else
    :data:`CAMERA_UP` when the bag has no camera pose."""
    if not truth.has(contract.GT_CAMERA_POSE.name):
        return np.array(CAMERA_UP, dtype=np.float64)
    pose = next(iter(truth.topic(contract.GT_CAMERA_POSE.name).values()))
    return np.asarray(quaternion_to_matrix(pose.quaternion_xyzw)[:, 2], dtype=np.float64)


def truth_metrics(truth: TruthData, handedness: str = "right") -> dict[str, float]:
    """The metrics of the true swing ({} when the truth bag has no 3-D joints)."""
    if not truth.has(contract.GT_JOINTS_3D.name):
        return {}
    gt = truth.topic(contract.GT_JOINTS_3D.name)
    stamps = np.array(sorted(gt), dtype=np.int64)
    return compute_metrics(stamps, np.array([gt[s].positions for s in stamps]), truth.phases(),
                           handedness=handedness, up=true_up(truth))


def evaluate(run: RunData, truth: TruthData) -> dict[str, float]:
    """``<metric>_err`` keys; {} when the truth has no 3-D joints (a run without metrics: coverage 0)."""
    true = truth_metrics(truth)
    if not true:
        return {}
    msgs = run.topic(contract.METRICS.name) if run.has(contract.METRICS.name) else {}
    last = msgs[max(msgs)].as_dict() if msgs else {}
    out = {f"{n}_err": abs(float(last.get(n, np.nan)) - true[n]) for n in SWING_LEVEL}
    with_truth = [n for n in SWING_LEVEL if np.isfinite(true[n])]
    missing = sum(1 for n in with_truth if not np.isfinite(out[f"{n}_err"]))
    if with_truth:
        out["swing_metrics_coverage"] = 1.0 - missing / len(with_truth)
        out["swing_metrics_missing"] = float(missing)
    return out
