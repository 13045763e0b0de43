"""Window objective of the motion fit: the data terms and the priors of one window, composed.

All residuals are dimensionless: each is an error divided by its expected size (``sigma``) and multiplied
by the square root of its term weight, so the terms are commensurate (a residual of 1 is "one sigma") and
the weights in :class:`ObjectiveWeights` say how much each observation type is trusted relative to the
others. Geometry is in the ``camera_optical`` frame (m) and pixels (pixel-centre origin).

Terms, per frame t of the window (data terms depend only on alpha, mu_t, G_t and the globals):

* ``silhouette`` (foreground side): for each sampled foreground pixel, the line of sight from the camera
  centre; 0 if it meets one of the body's ellipsoids, else a smooth distance (m) from the ray to the
  nearest ellipsoid: the ray's closest approach to the ellipsoid in the ellipsoid's normalised (unit
  sphere) space, minus 1, scaled back to metres by the ellipsoid's radius in that direction;
* ``outside`` (background side): points on each ellipsoid's axis projected into the image; the distance
  (px) from each to the nearest foreground pixel (0 inside the mask), read bilinearly from a distance map;
* ``joints``: projected model joints (head, knees, ankles, the wrists' midpoint for the hands) minus
  their 2-D observations, weighted by the observation's confidence;
* ``correspondences``: model surface points of frame t-1 (attached to their ellipsoid) reprojected in
  frame t minus where image matching found them;
* ``priors`` (linear in the state, exact Jacobian): G_t near G_{t-1} (G is the pose of the model's world
  frame in the camera, which moves only with the camera), mu at constant velocity (second differences over
  the previous fitted frames and the window), alpha (whitened: unit variance over the training swings)
  near the previous window's alpha and near 0, mu near the club tracker's mu_init, and the globals near
  their priors.

One class per data term (:mod:`golf_tracking.core.fit.terms`, the :class:`~golf_tracking.core.fit.terms.Term`
protocol), the priors as linear rows (:mod:`golf_tracking.core.fit.priors`); :class:`WindowObjective` poses
the body once per evaluation and concatenates the terms' rows in :data:`DATA_TERMS` order, then the priors.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.poser import BodyBatch, ObservationTable, Poser
from golf_tracking.core.fit.priors import PRIOR_TERMS, LinearPriors, PriorContext
from golf_tracking.core.fit.solver import LeastSquaresProblem
from golf_tracking.core.fit.terms import (
    DATA_TERMS,
    CorrespondenceTerm,
    JointTerm,
    OutsideTerm,
    SilhouetteTerm,
    Term,
    project,
)
from golf_tracking.core.fit.weights import ObjectiveWeights
from golf_tracking.core.fit.window import FrameObservation, StateLayout
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.so3 import exp_so3

__all__ = ["DATA_TERMS", "PRIOR_TERMS", "TERMS", "ObjectiveWeights", "WindowFit", "WindowObjective"]

#: Names of the per-term residual norms reported per frame: the data terms, then all priors together.
TERMS: tuple[str, ...] = DATA_TERMS + ("priors",)

_MIXING: dict[tuple[ObservationTable, int], FloatArray] = {}


def _mixing(table: ObservationTable, n_points: int) -> FloatArray:
    key = (table, n_points)
    if key not in _MIXING:
        _MIXING[key] = table.mixing(n_points)
    return _MIXING[key]


def _poser_sizes(poser: Poser) -> tuple[int, int]:
    """(number of ellipsoids K, number of model points P) of a poser (probed once, then cached on it)."""
    cached = getattr(poser, "_objective_sizes", None)
    if cached is None:
        probe = poser(
            np.zeros((1, poser.n_alpha)),
            np.array([0.5]),
            np.array([[0.0, 0.0, 3.0]]),
            np.eye(3)[None],
            np.ones(1),
        )
        cached = (int(probe.centers.shape[-2]), int(probe.joints.shape[-2]))
        try:
            poser._objective_sizes = cached  # type: ignore[attr-defined]  # a cache the Poser does not declare
        except AttributeError:
            pass
    return cached


class WindowObjective:
    """Residuals of one window; build once per window, evaluate many times (batched).

    poser: the body model; camera: the (guessed) intrinsics; table: what ``joint_uv`` rows measure;
    layout: the state layout; frames: the f observations of the window (oldest first); r_ref: (3, 3) the
    window's reference root rotation; priors: prior context; fixed_log_scale / fixed_log_focal: values
    of the globals when they are not part of the state; x0: (n,) the warm start, at which each silhouette
    sample picks its ``candidates`` nearest ellipsoids (all of them without x0).

    Rows: the data terms (``n_data`` rows, ``term_rows[name]`` each, frame-major within a term), then the
    priors (``lin_a`` x - ``lin_b``, ``prior_rows[name]`` each).
    """

    def __init__(
        self,
        poser: Poser,
        camera: PinholeCamera,
        table: ObservationTable,
        weights: ObjectiveWeights,
        layout: StateLayout,
        frames: list[FrameObservation],
        r_ref: FloatArray,
        priors: PriorContext,
        fixed_log_scale: float = 0.0,
        fixed_log_focal: float = 0.0,
        x0: FloatArray | None = None,
        candidates: int = 3,
    ) -> None:
        if len(frames) != layout.n_frames:
            raise FitError(f"WindowObjective: {len(frames)} frames for a layout of {layout.n_frames}")
        if layout.n_alpha != poser.n_alpha:
            raise FitError(f"WindowObjective: layout has {layout.n_alpha} alphas, model {poser.n_alpha}")
        self.poser = poser
        self.camera = camera
        self.table = table
        self.w = weights
        self.layout = layout
        self.frames = frames
        self.r_ref = np.asarray(r_ref, dtype=np.float64)
        self.priors = priors
        self.fixed_log_scale = float(fixed_log_scale)
        self.fixed_log_focal = float(fixed_log_focal)
        k, n_points = _poser_sizes(poser)
        f = len(frames)
        self._fidx = np.arange(f)
        sil = SilhouetteTerm(frames, camera, weights, k)
        #: the data terms in DATA_TERMS order (those of size 0 contribute no rows)
        self.terms: tuple[Term, ...] = (
            sil,
            OutsideTerm(frames, camera, weights, k),
            JointTerm(frames, camera, weights, table, _mixing(table, n_points)),
            CorrespondenceTerm(frames, camera, weights),
        )
        self.term_rows: dict[str, slice] = {}
        row_frame = []
        start = 0
        for term in self.terms:
            self.term_rows[term.name] = slice(start, start + f * term.size)
            start += f * term.size
            row_frame.append(np.repeat(self._fidx, term.size))
        self.n_data = start
        self.row_frame = np.concatenate(row_frame) if row_frame else np.zeros(0, np.int64)
        self.sparsity = np.zeros((self.n_data, layout.n), dtype=bool)
        for t in range(f):
            self.sparsity[np.ix_(np.flatnonzero(self.row_frame == t), layout.frame_columns(t))] = True
        self.linear_priors = LinearPriors.build(layout, weights, priors, frames)
        self.lin_a, self.lin_b, self.prior_rows = (
            self.linear_priors.a, self.linear_priors.b, self.linear_priors.rows
        )
        self._memo: list[tuple[bytes, tuple[BodyBatch, FloatArray]]] = []
        if x0 is not None and 0 < candidates < k and sil.size:
            body, focal = self.body(np.asarray(x0, dtype=np.float64)[None])
            sil.select_candidates(body, focal, candidates)

    # -- evaluation -------------------------------------------------------------------------------
    def root_rotations(self, g: FloatArray) -> FloatArray:
        """(..., 6) local root poses -> (..., 3, 3) camera-frame root rotations."""
        return np.asarray(exp_so3(g[..., 3:6]) @ self.r_ref)

    def body(self, x: FloatArray) -> tuple[BodyBatch, FloatArray]:
        """Posed bodies for states x (B, n): BodyBatch with leading (B, f), and focal factors (B,).

        Single states are remembered (the last few): the solver's first evaluation is the warm start
        already posed for the candidate selection, and the fitted state (evaluated last) is not posed
        again for the result. Callers must not modify the returned arrays."""
        if x.shape[0] == 1:
            key = x.tobytes()
            for k, hit in self._memo:
                if k == key:
                    return hit
            out = self._body(x)
            self._memo = [(key, out)] + self._memo[:3]
            return out
        return self._body(x)

    def _body(self, x: FloatArray) -> tuple[BodyBatch, FloatArray]:
        lay = self.layout
        alpha, mu, g, ls, lf = lay.unpack(x, self.fixed_log_scale, self.fixed_log_focal)
        b, f = mu.shape
        body = self.poser(
            np.repeat(alpha, f, axis=0),
            mu.reshape(-1),
            g[..., :3].reshape(-1, 3),
            self.root_rotations(g).reshape(-1, 3, 3),
            np.repeat(np.exp(ls), f),
        )

        def rs(a: FloatArray) -> FloatArray:
            return a.reshape((b, f) + a.shape[1:])

        frames = None if body.frames is None else rs(body.frames)
        return BodyBatch(
            rs(body.joints), rs(body.centers), rs(body.rotations), rs(body.radii), frames
        ), np.exp(lf)

    def project(self, pts: FloatArray, focal: FloatArray) -> FloatArray:
        """Camera points (B, ..., 3) m -> px (B, ..., 2) with per-batch focal factors (B,)."""
        return project(self.camera, pts, focal)

    def data_residuals(self, x: FloatArray) -> FloatArray:
        """Batched data residuals (B, n_data) for states x (B, n)."""
        x = np.atleast_2d(x)
        body, focal = self.body(x)
        parts = [term.residuals(body, focal) for term in self.terms if term.size]
        return np.concatenate(parts, axis=1) if parts else np.zeros((x.shape[0], 0))

    # -- solver glue ------------------------------------------------------------------------------
    def problem(
        self, x_scale: FloatArray, lower: FloatArray | None = None, upper: FloatArray | None = None
    ) -> LeastSquaresProblem:
        """The window as a least-squares problem: x_scale (n,) typical steps, optional bounds (n,)."""
        return LeastSquaresProblem(
            self.data_residuals,
            self.sparsity,
            x_scale,
            self.lin_a,
            self.lin_b,
            lower,
            upper,
            self.column_groups(),
        )

    def column_groups(self) -> list[NDArray[np.intp]]:
        """Jacobian column groups from the window's structure (no colouring needed): each shared column
        (alpha, globals) alone, and the same per-frame column (mu_t or one G_t entry) of every frame
        together, since frames' data rows are disjoint."""
        lay = self.layout
        groups = [np.array([i], dtype=np.intp) for i in range(lay.n_alpha)]
        groups += [np.array([i], dtype=np.intp) for i in (lay.scale_index, lay.focal_index) if i is not None]
        for j in range(7):
            cols = [lay.mu.start + t if j == 0 else lay.g(t).start + j - 1 for t in range(lay.n_frames)]
            groups.append(np.array(cols, dtype=np.intp))
        return groups

    def term_norms(self, r: FloatArray) -> dict[str, float]:
        """Weighted residual norm per term (and 'priors', 'total') from the full residual vector."""
        out: dict[str, float] = {}
        for name in DATA_TERMS:
            seg = r[self.term_rows[name]]
            out[name] = float(np.sqrt(seg @ seg))
        pr = r[self.n_data :]
        out["priors"] = float(np.sqrt(pr @ pr))
        out["total"] = float(np.sqrt(r @ r))
        return out


class WindowFit(NamedTuple):
    """One minimised window: the state x (n,), its objective, cost 0.5 |r|^2, residuals r (all rows)
    and the residual evaluations it took."""

    x: FloatArray
    objective: WindowObjective
    cost: float
    residuals: FloatArray
    nfev: int
