"""Hypotheses on the swing's time (mu_t) at a window, and how the images decide between them.

The club tracker's mu_init can lag by many frames (it holds at a key posture until the next one is
detected), run ahead (a phase detected early) or jump on a wrong detection, and the images alone do not
always tell (the downswing passes near the backswing's poses). So beside the window fitted from the pace
prediction, the fitter may fit the window with its mu -- and the pre-window history's -- shifted: toward
a mu_init beyond ``mu_init_tol`` (the hypothesis that the track's time is off), or ahead when the fit has
stalled (its hands stand still while the observed ones move on). Candidate shifts are first judged on
the images in one batched evaluation (:func:`image_costs`); the fits are compared by :func:`pick`.
A window that ends far worse than the recent ones is re-anchored by :meth:`TimeHypotheses.mu_search`.
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.objective import WindowFit, WindowObjective
from golf_tracking.core.fit.poser import ObservationTable

__all__ = ["TimeHypotheses", "image_costs", "pick"]


def image_costs(objective: WindowObjective, xs: FloatArray) -> FloatArray:
    """(B,) squared data residuals of states xs (B, n) without the correspondences, which are matched
    on the previous fit's body and so favour that fit's time."""
    f = objective.data_residuals(xs)
    keep = np.ones(f.shape[1], dtype=bool)
    keep[objective.term_rows["correspondences"]] = False
    return np.asarray((f[:, keep] ** 2).sum(axis=1), dtype=np.float64)


def pick(fits: list[WindowFit]) -> int:
    """Index of the window fit that explains the images best: its cost without the mu prior -- whose
    mu_init rows differ between the starts (each gates mu_init against its own warm start) and whose pace
    rows favour the start that keeps a stalled pace, the very things being judged -- and without the
    correspondences (see :func:`image_costs`)."""
    best, best_e = 0, np.inf
    for i, (_, obj, _, r, _) in enumerate(fits):
        pm = obj.prior_rows["prior_mu"]
        mu_rows = r[obj.n_data + pm.start : obj.n_data + pm.stop]
        corr = r[obj.term_rows["correspondences"]]
        e = float(r @ r - mu_rows @ mu_rows - corr @ corr)
        if e < best_e:
            best, best_e = i, e
    return best


class TimeHypotheses:
    """The time shifts worth fitting at a window (see the module docstring); ``config`` supplies
    ``mu_init_tol``, ``mu_init_fractions``, ``mu_search_steps``, ``stall_px`` and ``mu_search_gain``."""

    def __init__(self, config: FitConfig, table: ObservationTable) -> None:
        self.config = config
        self.table = table

    def shifts(self, fit: WindowFit, d: float) -> tuple[list[float], bool]:
        """Shifts of the track's time (normalised time, ascending, 0 excluded) to fit besides the window
        ``fit`` from the pace prediction, whose newest mu_init is ``d`` ahead of the prediction (0 =
        none), and whether the images were judged (one batched evaluation of the data terms).

        The images judge the fit's window shifted by each candidate (and unshifted); the best shift is
        fitted, and so is mu_init's own unless the images prefer no shift of a fit that has not stalled
        (most frames: a merely lagging or early mu_init costs one batched evaluation)."""
        c = self.config
        shifts = np.zeros(0)
        stalled = self.stalled(fit.objective, fit.x)
        if abs(d) > c.mu_init_tol:
            shifts = d * np.asarray((0.0,) + c.mu_init_fractions, dtype=np.float64)
        elif stalled:
            shifts = np.asarray((0.0,) + c.mu_search_steps, dtype=np.float64)
        if not shifts.size:
            return [], False
        x1, obj1 = fit.x, fit.objective
        cand = np.repeat(x1[None], shifts.size, axis=0)
        cand[:, obj1.layout.mu] = np.clip(cand[:, obj1.layout.mu] + shifts[:, None], 0.0, 1.0)
        best = float(shifts[int(np.argmin(image_costs(obj1, cand)))])
        tried = {best} - {0.0}
        if abs(d) > c.mu_init_tol and (best or stalled):
            tried.add(d)
        return sorted(tried), True

    def stalled(self, objective: WindowObjective, x: FloatArray) -> bool:
        """Whether a window fit has lost the swing's pace: the model's hands are ``stall_px`` or more
        from the observed ones in the newest frame, and moved less than half as far as them across the
        window while they moved at least half that (the observed hands move through a swing; a stalled
        fit's stay put)."""
        if "hands" not in self.table.names or len(objective.frames) < 2:
            return False
        q = self.table.names.index("hands")
        first, newest = objective.frames[0], objective.frames[-1]
        if first.joint_conf[q] <= 0 or newest.joint_conf[q] <= 0:
            return False
        body, focal = objective.body(x[None])
        grip = body.joints[0][[0, -1]][:, list(self.table.joint_sets[q])].mean(axis=1)
        uv = objective.project(grip[None], focal)[0]
        seen = float(np.linalg.norm(newest.joint_uv[q] - first.joint_uv[q]))
        off = float(np.linalg.norm(uv[1] - newest.joint_uv[q]))
        moved = float(np.linalg.norm(uv[1] - uv[0]))
        return off >= self.config.stall_px and seen >= 0.5 * self.config.stall_px and moved < 0.5 * seen

    def mu_search(self, objective: WindowObjective, x: FloatArray, mu_hi: FloatArray) -> FloatArray:
        """Re-anchor a window that lost the swing's pace: the window's mu (state x (n,)) shifted ahead by
        each of ``mu_search_steps`` (time only runs forward, up to ``mu_hi`` (f,)), judged on the data
        terms alone in one batched evaluation; the best shift is kept if it explains the images better.
        The back- and downswing look alike in 2-D, so a fit that stalled at the top is otherwise stuck
        there."""
        steps = np.asarray(self.config.mu_search_steps, dtype=np.float64)
        if steps.size == 0:
            return x
        lay = objective.layout
        cand = np.repeat(x[None], steps.size + 1, axis=0)
        cand[1:, lay.mu] = np.minimum(cand[1:, lay.mu] + steps[:, None], mu_hi)
        f = objective.data_residuals(cand)
        e = (f * f).sum(axis=1)
        best = int(np.argmin(e))
        return cand[best] if e[best] < self.config.mu_search_gain * e[0] else x
