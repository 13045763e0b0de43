"""3-D pose accuracy of the motion optimizer: /golf/joints_3d against /ground_truth/joints_3d.

Every frame with a true pose is a frame to score; one without a finite fitted pose (no message, NaN, or
another joint count) is a missing frame, counted, never dropped silently:

* ``pose3d_coverage``: frames scored / frames with a true pose (1.0 = every frame fitted);
* ``pose3d_missing_frames``: frames with a true pose but no finite fitted one.

The error metrics below average over the scored frames only, so read them with the coverage
(``golf-swing eval --min-coverage`` fails a run whose coverage is lower); all skeleton joints:

* ``mpjpe_mm``: mean per-joint position error after root (pelvis) alignment, camera frame, mm;
* ``pa_mpjpe_mm``: the same after a per-frame similarity (Procrustes) alignment;
* ``reproj_err_px_median``: median distance between the fitted joints projected with the camera the
  tracker used (CameraInfo, focal as fitted in /golf/model_state when present) and the true 2-D joints;
* ``wrist_depth_err_mm_top``: mean absolute error of the wrists' depth (camera z) relative to the pelvis
  at the true top of the backswing, mm -- the motion perpendicular to the image plane;
* ``fps``: frames processed per wall-clock second by the whole graph, from the motion_optimizer's own
  diagnostics (``frames_done``, ``wall_span_s``; the player paces the graph on its output, so its rate is
  the graph's).
"""

from __future__ import annotations

import numpy as np

from golf_msgs_py import contract
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.metrics import pose3d as m3
from golf_tracking.core.metrics.errors import MetricsError
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES
from golf_tracking.evaluation.data import RunData, TruthData

NODE_NAME = "motion_optimizer"
WRISTS = (JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"])


def graph_fps(run: RunData) -> float:
    """Frames per wall-clock second from the motion_optimizer's last diagnostics message (NaN if none)."""
    if not run.has(contract.DIAGNOSTICS.name):
        return float("nan")
    best = float("nan")
    for _, msg in run.reader.read(contract.DIAGNOSTICS.name):
        for st in msg.status:
            if NODE_NAME not in st.name:
                continue
            vals = {kv.key: kv.value for kv in st.values}
            try:
                n, span = float(vals["frames_done"]), float(vals["wall_span_s"])
            except (KeyError, ValueError):
                continue
            if n >= 2 and span > 0:
                best = (n - 1) / span
    return best


def _camera(run: RunData, truth: TruthData) -> PinholeCamera | None:
    k = run.intrinsics() or truth.intrinsics()
    if k is None:
        return None
    return PinholeCamera(k.fx, k.fy, k.cx, k.cy, k.width, k.height)


def evaluate(run: RunData, truth: TruthData) -> dict[str, float]:
    """Pose metrics of a run; {} when the truth has no 3-D joints (a run without any is coverage 0)."""
    if not truth.has(contract.GT_JOINTS_3D.name):
        return {}
    est = run.topic(contract.JOINTS_3D.name) if run.has(contract.JOINTS_3D.name) else {}
    gt = truth.topic(contract.GT_JOINTS_3D.name)
    shapes = {gt[s].positions.shape for s in gt}
    if len(shapes) != 1:
        raise MetricsError(f"true 3-D poses of different shapes {sorted(shapes)}")
    all_true = np.array([gt[s].positions for s in sorted(gt)])
    all_pred = np.full_like(all_true, np.nan)
    for i, s in enumerate(sorted(gt)):
        if s in est and est[s].positions.shape == all_true.shape[1:]:
            all_pred[i] = est[s].positions
    scored = m3.scored_frames(all_pred, all_true)
    n_scored, n_truth = m3.frame_coverage(all_pred, all_true)
    stamps = [s for s, ok in zip(sorted(gt), scored, strict=True) if ok]
    pred, true = all_pred[scored], all_true[scored]
    out = {
        "pose3d_coverage": n_scored / n_truth if n_truth else 0.0,
        "pose3d_missing_frames": float(n_truth - n_scored),
        "mpjpe_mm": 1000.0 * m3.mpjpe(pred, true) if stamps else float("nan"),
        "pa_mpjpe_mm": 1000.0 * m3.pa_mpjpe(pred, true) if stamps else float("nan"),
    }
    cam = _camera(run, truth)
    if cam is not None and truth.has(contract.GT_JOINTS_2D.name):
        gt2 = truth.topic(contract.GT_JOINTS_2D.name)
        state = run.topic(contract.MODEL_STATE.name) if run.has(contract.MODEL_STATE.name) else {}
        errs = []
        for i, s in enumerate(stamps):
            if s not in gt2:
                continue
            c = cam
            focal = state[s].as_dict().get("focal_px") if s in state else None
            if focal is not None and np.isfinite(focal) and focal > 0:
                c = cam.scaled_focal(float(focal) / cam.fx)
            g = gt2[s]
            uv_true = np.full((len(JOINT_NAMES), 2), np.nan)
            for k, name in enumerate(g.names):
                if name in JOINT_INDEX and g.confidence[k] > 0:
                    uv_true[JOINT_INDEX[name]] = g.uv[k]
            if uv_true.shape[0] != pred.shape[1]:
                continue
            errs.append(m3.reprojection_errors(c.project(pred[i]), uv_true)[0])
        if errs:
            e = np.concatenate(errs)
            out["reproj_err_px_median"] = float(np.nanmedian(e)) if np.isfinite(e).any() else float("nan")
    top = truth.phases().get("top")
    if top is not None and top in stamps:
        out["wrist_depth_err_mm_top"] = 1000.0 * m3.wrist_depth_error(
            est[top].positions[None], gt[top].positions[None], WRISTS
        )
    out["fps"] = graph_fps(run)
    return out
