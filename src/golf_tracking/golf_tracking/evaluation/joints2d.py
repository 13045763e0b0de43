"""2-D joint tracking accuracy: /golf/joints_2d against /ground_truth/joints_2d.

Metrics (px, over every tracked joint of ``contract.JOINTS_2D`` and every truth frame where the joint is
in front of the camera):

* ``joint_err_px_median``, ``joint_err_px_p90`` over all joints and frames with an estimate, and the
  same per joint (``joint_err_px_median_<name>``, ``joint_err_px_p90_<name>``);
* ``joint_losses``: joint-frames without an estimate (NaN, or no message for that image) after the
  joint's first estimate -- the frames before a tracker initialised itself are not losses;
* ``joint_lost_events``: transitions from tracked to not tracked;
* ``joint_coverage``: fraction of truth joint-frames that have an estimate, and
  ``joint_missing_frames`` the truth joint-frames without one (before the first estimate too): the
  errors above are over the estimates only, so they are read with these two;
* ``joint_err_px_median_visible``, ``joint_err_px_p90_visible``: the same error over the *confident*
  estimates only (confidence >= :data:`VISIBLE_CONFIDENCE`), the ones a consumer should believe;
* ``joint_occluded_frames``: joint-frames with a position but a confidence below that, i.e. reported
  as not seen (the WSL tracker gives 0 to a joint hidden behind another one, whose patch shows the
  other joint), and ``joint_err_px_p90_occluded`` their error (NaN when there are none).
  ``joint_err_px_median`` / ``_p90`` keep counting every estimate, occluded ones included.

The truth is the projection of the skeleton joint centre; the tracker follows a patch centred there at
initialisation, so any systematic offset between the two is part of the error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.types import Keypoints
from golf_tracking.evaluation.data import RunData, TruthData

#: Confidence at or above which an estimate counts as a confident (visible) observation.
VISIBLE_CONFIDENCE = 0.05


def joint_metrics(estimates: Mapping[int, Keypoints], truth: Mapping[int, Keypoints],
                  names: Sequence[str] = contract.JOINTS_2D) -> dict[str, float]:
    """Metrics of ``estimates`` {stamp ns: Keypoints} against ``truth`` {stamp ns: Keypoints}.

    Truth frames drive the evaluation; a truth keypoint with confidence 0 (behind the camera) or a
    name missing from the truth table is skipped. Returns {} when no truth frame has a tracked joint.
    """
    stamps = sorted(truth)
    n = len(names)
    err = np.full((len(stamps), n), np.nan)
    conf = np.zeros((len(stamps), n))
    has_truth = np.zeros((len(stamps), n), bool)
    for i, s in enumerate(stamps):
        gt = truth[s]
        gidx = {nm: k for k, nm in enumerate(gt.names)}
        est = estimates.get(s)
        eidx = {nm: k for k, nm in enumerate(est.names)} if est is not None else {}
        for j, nm in enumerate(names):
            g = gidx.get(nm)
            if g is None or gt.confidence[g] <= 0 or not np.all(np.isfinite(gt.uv[g])):
                continue
            has_truth[i, j] = True
            e = eidx.get(nm)
            if est is not None and e is not None and np.all(np.isfinite(est.uv[e])):
                err[i, j] = float(np.linalg.norm(est.uv[e] - gt.uv[g]))
                conf[i, j] = float(est.confidence[e])
    if not has_truth.any():
        return {}
    tracked = np.isfinite(err)
    out: dict[str, float] = {}
    all_err = err[tracked]
    out["joint_err_px_median"] = float(np.median(all_err)) if all_err.size else float("nan")
    out["joint_err_px_p90"] = float(np.percentile(all_err, 90)) if all_err.size else float("nan")
    losses = 0
    events = 0
    for j, nm in enumerate(names):
        e = err[tracked[:, j], j]
        out[f"joint_err_px_median_{nm}"] = float(np.median(e)) if e.size else float("nan")
        out[f"joint_err_px_p90_{nm}"] = float(np.percentile(e, 90)) if e.size else float("nan")
        first = np.flatnonzero(tracked[:, j])
        if first.size:
            after = slice(int(first[0]), None)
            losses += int(np.sum(has_truth[after, j] & ~tracked[after, j]))
            seq = tracked[after, j][has_truth[after, j]]
            events += int(np.sum(seq[:-1] & ~seq[1:]))
    out["joint_losses"] = float(losses)
    out["joint_lost_events"] = float(events)
    out["joint_coverage"] = float(tracked.sum() / has_truth.sum())
    out["joint_missing_frames"] = float(np.sum(has_truth & ~tracked))
    visible = tracked & (conf >= VISIBLE_CONFIDENCE)
    vis_err = err[visible]
    occ_err = err[tracked & ~visible]
    out["joint_err_px_median_visible"] = float(np.median(vis_err)) if vis_err.size else float("nan")
    out["joint_err_px_p90_visible"] = float(np.percentile(vis_err, 90)) if vis_err.size else float("nan")
    out["joint_occluded_frames"] = float(occ_err.size)
    out["joint_err_px_p90_occluded"] = float(np.percentile(occ_err, 90)) if occ_err.size else float("nan")
    return out


def evaluate(run: RunData, truth: TruthData) -> dict[str, float]:
    """Joint metrics of a run; {} when the truth has no 2-D joints (a run without any: coverage 0)."""
    if not truth.has(contract.GT_JOINTS_2D.name):
        return {}
    est = run.topic(contract.JOINTS_2D_TOPIC.name) if run.has(contract.JOINTS_2D_TOPIC.name) else {}
    return joint_metrics(est, truth.topic(contract.GT_JOINTS_2D.name))
