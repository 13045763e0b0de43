"""Foreground masks, club and swing phases against ground truth (``golf-swing eval``).

Metrics:

* ``mask_iou_median``: median over truth frames of IoU(/golf/foreground_mask, /ground_truth/mask);
  a frame without a mask counts as IoU 0; ``mask_coverage`` (truth frames with a mask of the right
  size / truth frames) and ``mask_missing_frames`` count them.
* ``club_angle_err_deg_median``: median over truth frames with an estimate of the absolute difference
  between the estimated and true shaft *direction* (hands -> club head) angles, degrees in [0, 180]
  (a shaft with its ends swapped is a 180 degree error, not 0).
* ``hands_err_px_median``: median distance between estimated and true ``hands``, px.
* ``club_coverage``: fraction of truth frames with a club estimate (finite, confidence > 0), and
  ``club_missing_frames`` the truth frames without one; the two error medians are over the estimates.
* ``phase_err_frames_<phase>`` for address, top, impact, finish: |detected - true| in frames (frame
  indices by image stamp order); NaN when the phase was not detected (or has no truth), counted in
  ``phase_coverage`` (phases detected / phases with truth) and ``phase_missing``.
* ``mu_init_err_median`` / ``mu_init_err_max``: |/golf/mu_init 'mu' - /ground_truth/model_state 'mu'|
  over the truth frames (normalised swing time); a frame without a finite mu_init counts as error 1,
  and in ``mu_init_coverage`` / ``mu_init_missing_frames``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from golf_msgs_py import contract
from golf_msgs_py.types import Keypoints, NamedScalars
from golf_tracking.evaluation.data import RunData, TruthData


def mask_metrics(
    masks: Mapping[int, NDArray[np.generic]], truth: Mapping[int, NDArray[np.generic]]
) -> dict[str, float]:
    """``mask_iou_median`` of masks {stamp: (H, W)} against truth masks {stamp: (H, W)} (nonzero =
    foreground); {} when there is no truth."""
    if not truth:
        return {}
    ious = []
    missing = 0
    for s, gt in truth.items():
        m = masks.get(s)
        g = np.asarray(gt) > 0
        if m is None or np.shape(m) != g.shape:
            ious.append(0.0)
            missing += 1
            continue
        a = np.asarray(m) > 0
        union = np.count_nonzero(a | g)
        ious.append(1.0 if union == 0 else np.count_nonzero(a & g) / union)
    return {"mask_iou_median": float(np.median(ious)), "mask_coverage": 1.0 - missing / len(truth),
            "mask_missing_frames": float(missing)}


def _club_point(kp: Keypoints, name: str) -> NDArray[np.float64] | None:
    if name not in kp.names:
        return None
    uv, conf = kp.get(name)
    if conf <= 0 or not np.all(np.isfinite(uv)):
        return None
    return np.asarray(uv, dtype=np.float64)


def club_metrics(estimates: Mapping[int, Keypoints], truth: Mapping[int, Keypoints]) -> dict[str, float]:
    """Club metrics of estimates {stamp: Keypoints} against truth {stamp: Keypoints}; {} without truth."""
    if not truth:
        return {}
    ang_err: list[float] = []
    hand_err: list[float] = []
    n = 0
    for s, gt in truth.items():
        gh, gc = _club_point(gt, "hands"), _club_point(gt, "club_head")
        if gh is None or gc is None:
            continue
        n += 1
        est = estimates.get(s)
        if est is None:
            continue
        eh, ec = _club_point(est, "hands"), _club_point(est, "club_head")
        if eh is None or ec is None:
            continue
        ge, ee = gc - gh, ec - eh
        d = math.atan2(ee[1], ee[0]) - math.atan2(ge[1], ge[0])
        ang_err.append(abs(math.degrees((d + math.pi) % (2 * math.pi) - math.pi)))
        hand_err.append(float(np.linalg.norm(eh - gh)))
    if n == 0:
        return {}
    nan = float("nan")
    return {
        "club_angle_err_deg_median": float(np.median(ang_err)) if ang_err else nan,
        "hands_err_px_median": float(np.median(hand_err)) if hand_err else nan,
        "club_coverage": len(ang_err) / n,
        "club_missing_frames": float(n - len(ang_err)),
    }


def phase_metrics(
    detected: Mapping[str, int], truth: Mapping[str, int], frame_stamps: Sequence[int]
) -> dict[str, float]:
    """``phase_err_frames_<phase>`` from {phase: image stamp} dicts; stamps are mapped to frame indices
    through ``frame_stamps`` (sorted; nearest frame for a stamp that is not exactly one of them)."""
    st = np.asarray(sorted(frame_stamps), dtype=np.int64)

    def index(stamp: int) -> int:
        i = int(np.searchsorted(st, stamp))
        if i >= len(st):
            return len(st) - 1
        if i > 0 and abs(int(st[i - 1]) - stamp) <= abs(int(st[i]) - stamp):
            return i - 1
        return i

    out: dict[str, float] = {}
    for ph in contract.PHASES:
        if ph in detected and ph in truth and len(st):
            out[f"phase_err_frames_{ph}"] = float(abs(index(detected[ph]) - index(truth[ph])))
        else:
            out[f"phase_err_frames_{ph}"] = float("nan")
    with_truth = [ph for ph in contract.PHASES if ph in truth]
    missing = sum(1 for ph in with_truth if not math.isfinite(out[f"phase_err_frames_{ph}"]))
    if with_truth:
        out["phase_coverage"] = 1.0 - missing / len(with_truth)
        out["phase_missing"] = float(missing)
    return out


def mu_init_metrics(
    mu_init: Mapping[int, NamedScalars], truth: Mapping[int, NamedScalars]
) -> dict[str, float]:
    """``mu_init_err_median`` / ``_max`` of {stamp: NamedScalars with 'mu'} against the true 'mu' per
    stamp; {} when no truth frame has a 'mu'."""
    err: list[float] = []
    missing = 0
    for s, gt in truth.items():
        true = gt.as_dict().get("mu")
        if true is None or not math.isfinite(true):
            continue
        est = mu_init.get(s)
        mu = est.as_dict().get("mu", float("nan")) if est is not None else float("nan")
        err.append(abs(mu - true) if math.isfinite(mu) else 1.0)
        missing += not math.isfinite(mu)
    if not err:
        return {}
    return {"mu_init_err_median": float(np.median(err)), "mu_init_err_max": float(np.max(err)),
            "mu_init_coverage": 1.0 - missing / len(err), "mu_init_missing_frames": float(missing)}


def evaluate(run: RunData, truth: TruthData) -> dict[str, float]:
    """All metrics of this module for one run (keys absent when the truth lacks the topic)."""
    out: dict[str, float] = {}
    if truth.has(contract.GT_MASK.name):
        masks = run.topic(contract.FOREGROUND_MASK.name) if run.has(contract.FOREGROUND_MASK.name) else {}
        out.update(mask_metrics(masks, truth.topic(contract.GT_MASK.name)))
    if truth.has(contract.GT_CLUB.name):
        est = run.topic(contract.CLUB.name) if run.has(contract.CLUB.name) else {}
        out.update(club_metrics(est, truth.topic(contract.GT_CLUB.name)))
    if truth.has(contract.GT_PHASES.name):
        detected = run.phases() if run.has(contract.SWING_PHASE.name) else {}
        out.update(phase_metrics(detected, truth.phases(), truth.frame_stamps()))
    if truth.has(contract.GT_MODEL_STATE.name):
        mu = run.topic(contract.MU_INIT.name) if run.has(contract.MU_INIT.name) else {}
        out.update(mu_init_metrics(mu, truth.topic(contract.GT_MODEL_STATE.name)))
    return out
