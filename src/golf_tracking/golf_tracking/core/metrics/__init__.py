"""Evaluation metrics: 3-D pose errors (``pose3d``: MPJPE after root alignment, Procrustes-aligned MPJPE,
reprojection and depth errors; metres in, the unit kept out) and the swing metrics of a recovered 3-D
swing (``swing``: phase durations s, tempo, hand speeds m/s, shoulder and hip turns and X-factor at the
top, deg). Input the metrics cannot be computed from raises :class:`MetricsError`.
"""

from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.metrics.pose3d import (
    depth_errors,
    joint_errors,
    median_reprojection_error,
    mpjpe,
    pa_mpjpe,
    procrustes_align,
    reprojection_errors,
    root_align,
    wrist_depth_error,
)
from golf_tracking.core.metrics.swing import (
    METRIC_NAMES,
    SPEED_MEDIAN_S,
    compute_metrics,
    grip_speeds,
    running_median,
)

__all__ = [
    "METRIC_NAMES",
    "SPEED_MEDIAN_S",
    "MetricsError",
    "compute_metrics",
    "depth_errors",
    "grip_speeds",
    "joint_errors",
    "median_reprojection_error",
    "mpjpe",
    "pa_mpjpe",
    "procrustes_align",
    "reprojection_errors",
    "root_align",
    "running_median",
    "wrist_depth_error",
]
