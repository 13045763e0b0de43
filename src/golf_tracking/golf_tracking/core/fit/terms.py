"""The data terms of the window objective, one class per term behind the :class:`Term` protocol.

Each term holds one window's observations, laid out padded to its largest frame ((f, n) entries, padding
with zero weight, residual 0) so that one batched evaluation covers the whole window, and turns posed
bodies (:class:`~golf_tracking.core.fit.poser.BodyBatch`, leading (B, f), camera frame, m) into its
residual rows ``(B, f * size)`` float64, dimensionless (error / sigma * sqrt(weight)). Frame t's rows
depend on alpha, mu_t, G_t and the globals only; the window objective
(:mod:`golf_tracking.core.fit.objective`) concatenates the terms in :data:`DATA_TERMS` order and the solver
differentiates them all together (grouped forward differences, one batched evaluation per Jacobian), so a
data term has no Jacobian of its own. See the objective's module docstring for what each term measures.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.poser import BodyBatch, ObservationTable
from golf_tracking.core.fit.rays import bilinear, ellipsoid_quadrics, nearest_gap, ray_gap, ray_products
from golf_tracking.core.fit.weights import ObjectiveWeights
from golf_tracking.core.fit.window import FrameObservation
from golf_tracking.core.geometry.camera import PinholeCamera

__all__ = [
    "DATA_TERMS",
    "OUTSIDE_OFFSETS",
    "CorrespondenceTerm",
    "JointTerm",
    "OutsideTerm",
    "SilhouetteTerm",
    "Term",
    "project",
]

#: The data terms, in the order their rows are concatenated.
DATA_TERMS: tuple[str, ...] = ("silhouette", "outside", "joints", "correspondences")

#: Points per ellipsoid used by the ``outside`` term, in the unit-sphere frame along the longest axis.
OUTSIDE_OFFSETS = np.array([-0.6, 0.0, 0.6])


class Term(Protocol):
    """One data term of a window: ``size`` residual rows per frame (0 = the term is off)."""

    name: str
    size: int

    def residuals(self, body: BodyBatch, focal: FloatArray) -> FloatArray:
        """(B, f * size) residuals, frame-major, for posed bodies (leading (B, f)) and focal factors
        (B,)."""
        ...


def project(camera: PinholeCamera, pts: FloatArray, focal: FloatArray) -> FloatArray:
    """Camera points (B, ..., 3) m -> px (B, ..., 2) with per-batch focal factors (B,)."""
    c = camera
    z = np.maximum(pts[..., 2], 1e-3)
    fac = focal.reshape((-1,) + (1,) * (pts.ndim - 2))
    out = np.empty(pts.shape[:-1] + (2,))
    out[..., 0] = c.fx * fac * pts[..., 0] / z + c.cx
    out[..., 1] = c.fy * fac * pts[..., 1] / z + c.cy
    return out


def _bound_2d(res: FloatArray, c: float) -> FloatArray:
    """Bound 2-D residuals (..., 2) smoothly in length (``n -> c atan(n / c)``), keeping their direction;
    c = 0: unchanged."""
    if c > 0:
        n = np.sqrt((res * res).sum(axis=-1, keepdims=True))
        res = res * np.where(n > 1e-9, c * np.arctan(n / c) / np.maximum(n, 1e-9), 1.0)
    return res


class SilhouetteTerm:
    """Foreground samples' lines of sight vs the body: the smooth distance (m) from each to its nearest
    candidate ellipsoid (0 on a hit), over ``silhouette_sigma_m``, bounded by ``silhouette_robust``."""

    name = "silhouette"

    def __init__(
        self, frames: list[FrameObservation], camera: PinholeCamera, weights: ObjectiveWeights, n_parts: int
    ) -> None:
        f = len(frames)
        cam = camera
        s_max = max((fr.sil_px.shape[0] for fr in frames), default=0) if weights.silhouette > 0 else 0
        self.size = s_max
        self._robust = weights.silhouette_robust
        self._fidx = np.arange(f)
        #: (f, S, 2) normalised image coordinates of the samples (z = 1 plane)
        self._base = np.zeros((f, s_max, 2))
        self._scale = np.zeros((f, s_max))
        for t, fr in enumerate(frames):
            n = fr.sil_px.shape[0] if s_max else 0
            if n:
                self._base[t, :n, 0] = (fr.sil_px[:, 0] - cam.cx) / cam.fx
                self._base[t, :n, 1] = (fr.sil_px[:, 1] - cam.cy) / cam.fy
                self._scale[t, :n] = np.sqrt(weights.silhouette) / weights.silhouette_sigma_m
        self._ray_cache: tuple[float, FloatArray] | None = None
        # (kk, f, S) candidate ellipsoids per sample: the sample axis innermost keeps numpy's loops long
        self._cand = self._all_parts(n_parts)

    def _all_parts(self, k: int) -> NDArray[np.intp]:
        f, s = self._scale.shape
        return np.broadcast_to(np.arange(k)[:, None, None], (k, f, s)).copy()

    def select_candidates(self, body: BodyBatch, focal: FloatArray, kk: int) -> None:
        """Compare each sample with its ``kk`` nearest ellipsoids of ``body`` (leading (1, f)) from now
        on: the nearest part does not change within one window's few iterations, and it is K/kk times
        cheaper."""
        self._cand = self._all_parts(kk)
        if not self.size:
            return
        quad = ellipsoid_quadrics(body.centers[0], body.rotations[0], body.radii[0])[..., None]
        gap, z = ray_gap(self.rays(focal)[:, 0, 0, :, None], quad)  # (f, K, S)
        d = np.where(z > 0, gap, 1e3)
        self._cand = np.moveaxis(np.argpartition(d, kk - 1, axis=-2)[:, :kk], 1, 0)

    def rays(self, focal: FloatArray) -> FloatArray:
        """Products (see :func:`~golf_tracking.core.fit.rays.ray_products`) of the unit lines of sight of
        the samples at focal factors (B,): (10, B or 1, 1, f, S), broadcasting against the batch and the
        candidates."""
        if focal.shape[0] and np.all(focal == focal[0]):
            # Focal is usually fixed: one set of rays per window, shared by every batch row.
            f0 = float(focal[0])
            if self._ray_cache is None or self._ray_cache[0] != f0:
                self._ray_cache = (f0, self._rays_at(np.array([f0])))
            return self._ray_cache[1]
        return self._rays_at(focal)

    def _rays_at(self, focal: FloatArray) -> FloatArray:
        base = self._base
        d = np.empty((3, focal.shape[0]) + base.shape[:2])
        d[:2] = np.moveaxis(base, -1, 0)[:, None] / focal[:, None, None]
        d[2] = 1.0
        return ray_products(d / np.sqrt((d * d).sum(axis=0)))[:, :, None]

    def residuals(self, body: BodyBatch, focal: FloatArray) -> FloatArray:
        bsz = body.centers.shape[0]
        fi = self._fidx
        quad = ellipsoid_quadrics(body.centers, body.rotations, body.radii)  # (14, B, f, K)
        dist = nearest_gap(self.rays(focal), quad[:, :, fi[:, None], self._cand], axis=1)
        e = dist * self._scale
        c = self._robust
        return np.asarray((c * np.arctan(e / c) if c > 0 else e).reshape(bsz, -1))


class OutsideTerm:
    """Points along each ellipsoid's longest axis, projected: their distance (px) to the nearest
    foreground pixel, read bilinearly from each frame's distance map, over ``outside_sigma_px``."""

    name = "outside"

    def __init__(
        self, frames: list[FrameObservation], camera: PinholeCamera, weights: ObjectiveWeights, n_parts: int
    ) -> None:
        f = len(frames)
        self.camera = camera
        self._fidx = np.arange(f)
        has_out = [fr.outside is not None for fr in frames]
        n_out = n_parts * len(OUTSIDE_OFFSETS) if any(has_out) and weights.outside > 0 else 0
        self.size = n_out
        self._maps: NDArray[np.float32] | None = None
        self._step = 1
        self._scale = np.zeros((f, n_out))
        if n_out:
            ref = next(fr for fr in frames if fr.outside is not None)
            assert ref.outside is not None
            self._step = ref.outside_step
            maps = np.zeros((f,) + ref.outside.shape, dtype=np.float32)
            for t, fr in enumerate(frames):
                if fr.outside is not None:
                    if fr.outside.shape != ref.outside.shape or fr.outside_step != ref.outside_step:
                        raise FitError("WindowObjective: the frames' distance maps differ in size or step")
                    maps[t] = fr.outside
                    self._scale[t] = np.sqrt(weights.outside) / weights.outside_sigma_px * fr.outside_step
            self._maps = maps

    def residuals(self, body: BodyBatch, focal: FloatArray) -> FloatArray:
        assert self._maps is not None
        cen, rot, rad = body.centers, body.rotations, body.radii  # (B, f, K, ...)
        bsz, fi = cen.shape[0], self._fidx
        # points along each ellipsoid's longest axis should fall inside the silhouette
        longest = np.arange(3) == np.argmax(rad, axis=-1)[..., None]  # (B, f, K, 3) one-hot
        half_axis = (rot * np.where(longest, rad, 0.0)[..., None, :]).sum(axis=-1)  # (B, f, K, 3) m
        pts = cen[..., None, :] + OUTSIDE_OFFSETS[:, None] * half_axis[..., None, :]
        uv = project(self.camera, pts.reshape(bsz, len(fi), -1, 3), focal) / self._step
        val = bilinear(self._maps, uv, fi[:, None])
        return np.asarray((val * self._scale).reshape(bsz, -1))


class JointTerm:
    """Projected model points (the table's joint averages) minus their 2-D observations, over the
    table's sigma_px, weighted by the observations' confidence, bounded in length by ``joints_robust``."""

    name = "joints"

    def __init__(
        self,
        frames: list[FrameObservation],
        camera: PinholeCamera,
        weights: ObjectiveWeights,
        table: ObservationTable,
        mixing: FloatArray,
    ) -> None:
        f = len(frames)
        self.camera = camera
        self._mix = mixing
        self._robust = weights.joints_robust
        q = len(table.names)
        self._obs = np.zeros((f, q, 2))
        self._scale = np.zeros((f, q))
        sig = np.asarray(table.sigma_px)
        for t, fr in enumerate(frames):
            if fr.joint_uv.shape[0] != q:
                raise FitError(
                    f"WindowObjective: frame {t} has {fr.joint_uv.shape[0]} joint rows, the table {q}"
                )
            self._obs[t] = fr.joint_uv
            self._scale[t] = np.sqrt(weights.joints * fr.joint_conf) / sig
        if weights.joints == 0 or not self._scale.any():
            q = 0
            self._obs, self._scale = self._obs[:, :0], self._scale[:, :0]
        self.size = 2 * q

    def residuals(self, body: BodyBatch, focal: FloatArray) -> FloatArray:
        bsz = body.joints.shape[0]
        model = np.matmul(self._mix, body.joints)
        res = (project(self.camera, model, focal) - self._obs) * self._scale[..., None]
        return np.asarray(_bound_2d(res, self._robust).reshape(bsz, -1))


class CorrespondenceTerm:
    """Surface points of frame t-1, attached to their ellipsoid, reprojected in frame t minus where image
    matching found them, over ``correspondence_sigma_px``, bounded by ``correspondences_robust`` (a wrong
    match -- occlusion, a neighbouring limb -- must not drag the fit)."""

    name = "correspondences"

    def __init__(
        self, frames: list[FrameObservation], camera: PinholeCamera, weights: ObjectiveWeights
    ) -> None:
        f = len(frames)
        self.camera = camera
        self._fidx = np.arange(f)
        self._robust = weights.correspondences_robust
        c_max = max(len(fr.corr) for fr in frames) if weights.correspondences > 0 else 0
        self.size = 2 * c_max
        self._part = np.zeros((f, c_max), np.int64)
        self._local = np.zeros((f, c_max, 3))
        self._target = np.zeros((f, c_max, 2))
        self._scale = np.zeros((f, c_max))
        for t, fr in enumerate(frames):
            n = len(fr.corr) if c_max else 0
            if n:
                self._part[t, :n] = fr.corr.part
                self._local[t, :n] = fr.corr.local
                self._target[t, :n] = fr.corr.target
                self._scale[t, :n] = (
                    np.sqrt(weights.correspondences * fr.corr.weight) / weights.correspondence_sigma_px
                )

    def residuals(self, body: BodyBatch, focal: FloatArray) -> FloatArray:
        cen, rot, rad = body.centers, body.rotations, body.radii
        bsz = cen.shape[0]
        ti = self._fidx[:, None]
        pi = self._part
        pts = cen[:, ti, pi] + np.matmul(rot[:, ti, pi], (rad[:, ti, pi] * self._local)[..., None])[..., 0]
        res = (project(self.camera, pts, focal) - self._target) * self._scale[..., None]
        return np.asarray(_bound_2d(res, self._robust).reshape(bsz, -1))
