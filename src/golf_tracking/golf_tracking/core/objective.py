"""Window objective of the motion fit: silhouette, joint projections, correspondences and priors.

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
* ``priors`` (linear in the state, exact Jacobian): constant-velocity on G and mu (second differences over
  the previous fitted frames and the window), alpha near the previous window's alpha and near 0, mu near
  the club tracker's mu_init, and the globals near their priors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.camera import PinholeCamera
from golf_tracking.core.solver import LeastSquaresProblem
from golf_tracking.core.window import FrameObservation, StateLayout, rotvec_to_matrix

Array = NDArray[np.float64]

DATA_TERMS: tuple[str, ...] = ("silhouette", "outside", "joints", "correspondences")
PRIOR_TERMS: tuple[str, ...] = ("prior_alpha", "prior_mu", "prior_root", "prior_global")
TERMS: tuple[str, ...] = DATA_TERMS + ("priors",)


@dataclass(frozen=True, eq=False)
class BodyBatch:
    """Posed bodies in the camera frame; leading dims ``L`` (e.g. (B, f)).

    joints: (*L, J, 3) m; centers: (*L, K, 3) m; rotations: (*L, K, 3, 3) (ellipsoid local -> camera);
    radii: (*L, K, 3) m.
    """

    joints: Array
    centers: Array
    rotations: Array
    radii: Array


class Poser(Protocol):
    """Motion model + skeleton + body: the body's geometry for given model parameters."""

    n_alpha: int

    def __call__(self, alpha: Array, mu: Array, root_position: Array, root_rotation: Array,
                 scale: Array) -> BodyBatch:
        """alpha (N, m), mu (N,), root_position (N, 3) m, root_rotation (N, 3, 3), scale (N,) -> BodyBatch
        with leading dim (N,), camera frame."""
        ...


@dataclass(frozen=True)
class ObservationTable:
    """Which model point each 2-D observation measures.

    names: observation names (the order of ``FrameObservation.joint_uv`` rows).
    joint_sets: skeleton joint indices averaged (in 3-D) to give each observation's model point.
    sigma_px: expected observation error of each, px.
    """

    names: tuple[str, ...]
    joint_sets: tuple[tuple[int, ...], ...]
    sigma_px: tuple[float, ...]

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.joint_sets) == len(self.sigma_px)):
            raise ValueError("ObservationTable: names, joint_sets and sigma_px differ in length")
        if any(len(s) == 0 for s in self.joint_sets) or any(not s > 0 for s in self.sigma_px):
            raise ValueError("ObservationTable: every observation needs >= 1 joint and sigma_px > 0")

    def mixing(self, num_joints: int) -> Array:
        """(Q, J) averaging matrix: model point q = sum_j mixing[q, j] * joint_j."""
        m = np.zeros((len(self.names), num_joints))
        for q, s in enumerate(self.joint_sets):
            m[q, list(s)] = 1.0 / len(s)
        return m


@dataclass(frozen=True)
class ObjectiveWeights:
    """Term weights and expected error sizes (sigmas); see the module docstring.

    A residual is ``sqrt(weight) * error / sigma``. Sigmas are in the term's unit (m, px, rad, or
    normalised time); weights are dimensionless.
    """

    silhouette: float = 1.0
    silhouette_sigma_m: float = 0.03
    outside: float = 1.0
    outside_sigma_px: float = 6.0
    joints: float = 1.0
    correspondences: float = 1.0
    correspondence_sigma_px: float = 3.0
    alpha_prev_sigma: float = 0.5
    alpha_zero_sigma: float = 3.0
    mu_accel_sigma: float = 0.01
    mu_init_sigma: float = 0.05
    root_accel_sigma_m: float = 0.02
    root_accel_sigma_rad: float = 0.05
    log_scale_sigma: float = 0.1
    log_focal_sigma: float = 0.2

    def __post_init__(self) -> None:
        for name, v in self.__dict__.items():
            ok = v >= 0 if name in ("silhouette", "outside", "joints", "correspondences") else v > 0
            if not (np.isfinite(v) and ok):
                raise ValueError(f"ObjectiveWeights.{name} must be {'>= 0' if 'sigma' not in name else '> 0'} "
                                 f"and finite, got {v}")


@dataclass(frozen=True, eq=False)
class PriorContext:
    """What the priors compare against.

    alpha_prev: (m,) previous window's alpha, or None for the first window.
    mu_hist: (H,) mu of the fitted frames just before the window (oldest first, H <= 2).
    g_hist: (H, 6) their root poses in this window's local parameterisation (translation m, rotvec rad
        relative to ``r_ref``).
    log_scale_prior, log_focal_prior: means of the global priors.
    """

    alpha_prev: Array | None
    mu_hist: Array
    g_hist: Array
    log_scale_prior: float = 0.0
    log_focal_prior: float = 0.0


def ray_ellipsoid_distances(rays: Array, centers: Array, rotations: Array, radii: Array) -> Array:
    """Smooth distance (m) from lines of sight through the camera centre to each ellipsoid.

    rays: (S, 3) unit directions (camera frame) or (*L, S, 3); centers (*L, K, 3), rotations
    (*L, K, 3, 3), radii (*L, K, 3). Returns (*L, K, S) float64, 0 where the ray meets the ellipsoid:
    the ray's closest approach to the ellipsoid in its unit-sphere frame, minus 1, times the ellipsoid's
    radius in the direction of that closest approach.
    """
    inv_r = 1.0 / radii
    # Ray z*d in the ellipsoid's unit-sphere frame is z*a - b.
    b = np.einsum("...kji,...kj->...ki", rotations, centers) * inv_r  # (*L, K, 3)
    if rays.ndim == 2:
        a = np.matmul(rays, rotations)  # (*L, K, S, 3): rows R^T d
    else:
        a = np.matmul(rays[..., None, :, :], rotations)
    a = a * inv_r[..., None, :]
    aa = np.einsum("...i,...i->...", a, a)
    ab = np.einsum("...i,...i->...", a, b[..., None, :])
    bb = np.einsum("...i,...i->...", b, b)[..., None]
    z = ab / aa
    q = z[..., None] * a - b[..., None, :]  # closest approach in unit-sphere space
    qn = np.sqrt(np.maximum(np.einsum("...i,...i->...", q, q), 1e-18))
    metric = np.linalg.norm(q * radii[..., None, :], axis=-1) / qn
    d = np.maximum(qn - 1.0, 0.0) * metric
    return np.asarray(np.where(z > 0, d, np.sqrt(np.maximum(bb, 0.0))))  # behind the camera: far


def ray_ellipsoid_distance(rays: Array, centers: Array, rotations: Array, radii: Array) -> Array:
    """Distance (m) from each line of sight to the nearest ellipsoid, (*L, S); see
    :func:`ray_ellipsoid_distances` for the shapes and the distance."""
    return np.asarray(ray_ellipsoid_distances(rays, centers, rotations, radii).min(axis=-2))


def ray_ellipsoid_distance_sel(rays: Array, centers: Array, rotations: Array, radii: Array) -> Array:
    """Like :func:`ray_ellipsoid_distance` with a different set of candidate ellipsoids per ray.

    rays: (*L, S, 3); centers (*L, S, k, 3), rotations (*L, S, k, 3, 3), radii (*L, S, k, 3).
    Returns (*L, S) m.
    """
    inv_r = 1.0 / radii
    b = np.einsum("...kji,...kj->...ki", rotations, centers) * inv_r
    a = np.einsum("...kji,...j->...ki", rotations, rays) * inv_r
    aa = np.einsum("...i,...i->...", a, a)
    ab = np.einsum("...i,...i->...", a, b)
    z = ab / aa
    q = z[..., None] * a - b
    qn = np.sqrt(np.maximum(np.einsum("...i,...i->...", q, q), 1e-18))
    metric = np.linalg.norm(q * radii, axis=-1) / qn
    d = np.maximum(qn - 1.0, 0.0) * metric
    d = np.where(z > 0, d, 1e3)
    return np.asarray(d.min(axis=-1))


def ray_ellipsoid_hits(rays: Array, centers: Array, rotations: Array, radii: Array) -> tuple[
        NDArray[np.int64], Array, Array]:
    """Nearest intersection of each ray (S, 3) with K ellipsoids (K, 3)/(K, 3, 3)/(K, 3).

    Returns part (S,) int64 (-1 = no hit), depth along the ray (S,) m (inf = no hit), and the hit point in
    that ellipsoid's unit-sphere frame (S, 3) (so the 3-D point is ``c + R diag(r) s``).
    """
    inv_r = 1.0 / radii
    b = np.einsum("kji,kj->ki", rotations, centers) * inv_r
    a = np.matmul(rays, rotations) * inv_r[:, None, :]  # (K, S, 3)
    aa = np.einsum("ksi,ksi->ks", a, a)
    ab = np.einsum("ksi,ki->ks", a, b)
    bb = np.einsum("ki,ki->k", b, b)[:, None]
    disc = ab * ab - aa * (bb - 1.0)
    z = np.where(disc >= 0, (ab - np.sqrt(np.maximum(disc, 0.0))) / aa, np.inf)
    z = np.where(z > 0, z, np.inf)
    k = np.argmin(z, axis=0)
    s_idx = np.arange(rays.shape[0])
    depth = z[k, s_idx]
    hit = np.isfinite(depth)
    local = np.where(hit[:, None], np.where(hit, depth, 0.0)[:, None] * a[k, s_idx] - b[k], 0.0)
    return np.where(hit, k, -1).astype(np.int64), depth, local


def bilinear(img: NDArray[np.float32], uv: Array) -> Array:
    """Sample a (H, W) map at pixels uv (..., 2) bilinearly; outside the image the border value plus the
    distance to the image (so a distance map keeps growing). NaN uv reads as the map's maximum."""
    h, w = img.shape
    u = uv[..., 0]
    v = uv[..., 1]
    bad = ~(np.isfinite(u) & np.isfinite(v))
    u = np.where(bad, 0.0, u)
    v = np.where(bad, 0.0, v)
    uc = np.clip(u, 0.0, w - 1.001)
    vc = np.clip(v, 0.0, h - 1.001)
    u0 = uc.astype(np.int64)
    v0 = vc.astype(np.int64)
    fu = uc - u0
    fv = vc - v0
    f00 = img[v0, u0]
    f01 = img[v0, u0 + 1]
    f10 = img[v0 + 1, u0]
    f11 = img[v0 + 1, u0 + 1]
    val = (f00 * (1 - fu) + f01 * fu) * (1 - fv) + (f10 * (1 - fu) + f11 * fu) * fv
    val = val + np.hypot(u - uc, v - vc)
    return np.asarray(np.where(bad, float(img.max()) if img.size else 0.0, val), dtype=np.float64)


#: Points per ellipsoid used by the ``outside`` term, in the unit-sphere frame along the longest axis.
_OUTSIDE_OFFSETS = np.array([-0.6, 0.0, 0.6])


class WindowObjective:
    """Residuals of one window; build once per window, evaluate many times (batched).

    poser: the body model; camera: the (guessed) intrinsics; table: what ``joint_uv`` rows measure;
    layout: the state layout; frames: the f observations of the window (oldest first); r_ref: (3, 3) the
    window's reference root rotation; priors: prior context; fixed_log_scale / fixed_log_focal: values
    of the globals when they are not part of the state.
    """

    def __init__(
        self,
        poser: Poser,
        camera: PinholeCamera,
        table: ObservationTable,
        weights: ObjectiveWeights,
        layout: StateLayout,
        frames: list[FrameObservation],
        r_ref: Array,
        priors: PriorContext,
        fixed_log_scale: float = 0.0,
        fixed_log_focal: float = 0.0,
        x0: Array | None = None,
        candidates: int = 3,
    ) -> None:
        if len(frames) != layout.n_frames:
            raise ValueError(f"WindowObjective: {len(frames)} frames for a layout of {layout.n_frames}")
        if layout.n_alpha != poser.n_alpha:
            raise ValueError(f"WindowObjective: layout has {layout.n_alpha} alphas, model {poser.n_alpha}")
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
        self._pix = [self._pixel_rays_base(fr.sil_px) for fr in frames]
        sig = np.asarray(table.sigma_px)
        self._joint_scale = [np.sqrt(weights.joints * fr.joint_conf) / sig for fr in frames]
        self._corr_scale = [np.sqrt(weights.correspondences * fr.corr.weight) / weights.correspondence_sigma_px
                            for fr in frames]
        probe = poser(np.zeros((1, layout.n_alpha)), np.array([0.5]), np.array([[0.0, 0.0, 3.0]]),
                      np.eye(3)[None], np.ones(1))
        self._k = int(probe.centers.shape[-2])
        self._mix = table.mixing(int(probe.joints.shape[-2]))
        # Row layout of the data residuals, frame by frame.
        self.rows: list[dict[str, slice]] = []
        start = 0
        for fr in frames:
            sizes = {
                "silhouette": fr.sil_px.shape[0] if weights.silhouette > 0 else 0,
                "outside": self._k * len(_OUTSIDE_OFFSETS) if fr.outside is not None and weights.outside > 0 else 0,
                "joints": 2 * fr.joint_uv.shape[0],
                "correspondences": 2 * len(fr.corr),
            }
            d: dict[str, slice] = {}
            for name in DATA_TERMS:
                d[name] = slice(start, start + sizes[name])
                start += sizes[name]
            self.rows.append(d)
        self.n_data = start
        self.sparsity = np.zeros((self.n_data, layout.n), dtype=bool)
        for t, d in enumerate(self.rows):
            lo = min(s.start for s in d.values())
            hi = max(s.stop for s in d.values())
            self.sparsity[np.ix_(np.arange(lo, hi), layout.frame_columns(t))] = True
        self.lin_a, self.lin_b, self.prior_rows = self._priors()
        # Each silhouette sample is compared with its few nearest ellipsoids at the warm start only:
        # the nearest part does not change within one window's few iterations, and it is K/k times cheaper.
        self._cand: list[NDArray[np.intp] | None] = [None] * len(frames)
        if x0 is not None and 0 < candidates < self._k:
            body, focal = self.body(np.asarray(x0, dtype=np.float64)[None])
            for t in range(len(frames)):
                if self._pix[t].shape[0]:
                    d = ray_ellipsoid_distances(self._rays(t, focal)[0], body.centers[0, t], body.rotations[0, t],
                                                body.radii[0, t])
                    self._cand[t] = np.argpartition(d, candidates - 1, axis=0)[:candidates].T  # (S, k)

    # -- helpers ---------------------------------------------------------------------------------
    def _pixel_rays_base(self, px: Array) -> Array:
        """(S, 2) normalised image coordinates at focal factor 1."""
        c = self.camera
        return np.stack([(px[:, 0] - c.cx) / c.fx, (px[:, 1] - c.cy) / c.fy], axis=-1) if px.size else np.zeros((0, 2))

    def _rays(self, t: int, focal: Array) -> Array:
        """(B, S, 3) unit lines of sight of frame t's silhouette samples at focal factors (B,)."""
        base = self._pix[t]
        d = np.empty((focal.shape[0], base.shape[0], 3))
        d[..., :2] = base[None] / focal[:, None, None]
        d[..., 2] = 1.0
        return np.asarray(d / np.linalg.norm(d, axis=-1, keepdims=True))

    # -- evaluation -------------------------------------------------------------------------------
    def root_rotations(self, g: Array) -> Array:
        """(..., 6) local root poses -> (..., 3, 3) camera-frame root rotations."""
        return np.asarray(rotvec_to_matrix(g[..., 3:6]) @ self.r_ref)

    def body(self, x: Array) -> tuple[BodyBatch, Array]:
        """Posed bodies for states x (B, n): BodyBatch with leading (B, f), and focal factors (B,)."""
        lay = self.layout
        alpha, mu, g, ls, lf = lay.unpack(x, self.fixed_log_scale, self.fixed_log_focal)
        b, f = mu.shape
        body = self.poser(
            np.repeat(alpha, f, axis=0), mu.reshape(-1), g[..., :3].reshape(-1, 3),
            self.root_rotations(g).reshape(-1, 3, 3), np.repeat(np.exp(ls), f),
        )
        def rs(a: Array) -> Array:
            return a.reshape((b, f) + a.shape[1:])
        return BodyBatch(rs(body.joints), rs(body.centers), rs(body.rotations), rs(body.radii)), np.exp(lf)

    def project(self, pts: Array, focal: Array) -> Array:
        """Camera points (B, ..., 3) -> px (B, ..., 2) with per-batch focal factors (B,)."""
        c = self.camera
        z = np.maximum(pts[..., 2], 1e-3)
        sh = (-1,) + (1,) * (pts.ndim - 2)
        fac = focal.reshape(sh)
        return np.stack([c.fx * fac * pts[..., 0] / z + c.cx, c.fy * fac * pts[..., 1] / z + c.cy], axis=-1)

    def data_residuals(self, x: Array) -> Array:
        """Batched data residuals (B, n_data) for states x (B, n)."""
        x = np.atleast_2d(x)
        body, focal = self.body(x)
        bsz = x.shape[0]
        out = np.zeros((bsz, self.n_data))
        k = self._k
        for t, fr in enumerate(self.frames):
            rows = self.rows[t]
            cen = body.centers[:, t]
            rot = body.rotations[:, t]
            rad = body.radii[:, t]
            if rows["silhouette"].stop > rows["silhouette"].start:
                d = self._rays(t, focal)
                cand = self._cand[t]
                if cand is None:
                    dist = ray_ellipsoid_distance(d, cen, rot, rad)
                else:
                    dist = ray_ellipsoid_distance_sel(d, cen[:, cand], rot[:, cand], rad[:, cand])
                out[:, rows["silhouette"]] = np.sqrt(self.w.silhouette) / self.w.silhouette_sigma_m * dist
            if rows["outside"].stop > rows["outside"].start and fr.outside is not None:
                # points along each ellipsoid's longest axis
                long_axis = np.argmax(rad, axis=-1)  # (B, K)
                axis_vec = np.take_along_axis(rot, long_axis[:, :, None, None].repeat(3, 2), axis=3)[..., 0]
                ext = np.take_along_axis(rad, long_axis[..., None], axis=-1)  # (B, K, 1)
                pts = cen[:, :, None, :] + (_OUTSIDE_OFFSETS[None, None, :, None] * ext[..., None]) * axis_vec[:, :, None, :]
                uv = self.project(pts.reshape(bsz, k * len(_OUTSIDE_OFFSETS), 3), focal)
                out[:, rows["outside"]] = (np.sqrt(self.w.outside) / self.w.outside_sigma_px
                                            * bilinear(fr.outside, uv / fr.outside_step) * fr.outside_step)
            if fr.joint_uv.shape[0]:
                model = np.einsum("qj,bjc->bqc", self._mix, body.joints[:, t])
                uv = self.project(model, focal)
                res = (uv - fr.joint_uv[None]) * self._joint_scale[t][None, :, None]
                out[:, rows["joints"]] = res.reshape(bsz, -1)
            if len(fr.corr):
                c = fr.corr
                pts = cen[:, c.part] + np.einsum("bcij,bcj->bci", rot[:, c.part], rad[:, c.part] * c.local[None])
                uv = self.project(pts, focal)
                res = (uv - c.target[None]) * self._corr_scale[t][None, :, None]
                out[:, rows["correspondences"]] = res.reshape(bsz, -1)
        return out

    # -- priors -----------------------------------------------------------------------------------
    def _priors(self) -> tuple[Array, Array, dict[str, slice]]:
        lay, w, p = self.layout, self.w, self.priors
        n = lay.n
        rows_a: list[Array] = []
        rows_b: list[float] = []
        names: list[str] = []

        def add(coeffs: dict[int, float], rhs: float, sigma: float, name: str) -> None:
            row = np.zeros(n)
            for i, c in coeffs.items():
                row[i] += c / sigma
            rows_a.append(row)
            rows_b.append(rhs / sigma)
            names.append(name)

        for i in range(lay.n_alpha):
            add({i: 1.0}, 0.0, w.alpha_zero_sigma, "prior_alpha")
            if p.alpha_prev is not None:
                add({i: 1.0}, float(p.alpha_prev[i]), w.alpha_prev_sigma, "prior_alpha")
        # Sequence of (mu, G) over history + window: index -> either a constant or a state column.
        hist = len(p.mu_hist)
        f = lay.n_frames

        def mu_ref(s: int) -> tuple[int | None, float]:
            return (None, float(p.mu_hist[s])) if s < hist else (lay.mu.start + s - hist, 0.0)

        def g_ref(s: int, c: int) -> tuple[int | None, float]:
            return (None, float(p.g_hist[s, c])) if s < hist else (lay.g(s - hist).start + c, 0.0)

        def second_diff(refs: list[tuple[int | None, float]], sigma: float, name: str) -> None:
            coeffs: dict[int, float] = {}
            rhs = 0.0
            for (col, const), c in zip(refs, (1.0, -2.0, 1.0)):
                if col is None:
                    rhs -= c * const
                else:
                    coeffs[col] = coeffs.get(col, 0.0) + c
            if coeffs:
                add(coeffs, rhs, sigma, name)

        for s in range(max(2, hist), hist + f):
            if s - 2 < 0:
                continue
            second_diff([mu_ref(s), mu_ref(s - 1), mu_ref(s - 2)], w.mu_accel_sigma, "prior_mu")
            for c in range(6):
                sig = w.root_accel_sigma_m if c < 3 else w.root_accel_sigma_rad
                second_diff([g_ref(s, c), g_ref(s - 1, c), g_ref(s - 2, c)], sig, "prior_root")
        for t, fr in enumerate(self.frames):
            if np.isfinite(fr.mu_init):
                add({lay.mu.start + t: 1.0}, fr.mu_init, w.mu_init_sigma, "prior_mu")
        if lay.scale_index is not None:
            add({lay.scale_index: 1.0}, p.log_scale_prior, w.log_scale_sigma, "prior_global")
        if lay.focal_index is not None:
            add({lay.focal_index: 1.0}, p.log_focal_prior, w.log_focal_sigma, "prior_global")
        a = np.array(rows_a) if rows_a else np.zeros((0, n))
        b = np.array(rows_b)
        order = {nm: i for i, nm in enumerate(PRIOR_TERMS)}
        idx = np.argsort([order[nm] for nm in names], kind="stable")
        a, b = a[idx], b[idx]
        names_sorted = [names[i] for i in idx]
        slices: dict[str, slice] = {}
        for nm in PRIOR_TERMS:
            pos = [i for i, x in enumerate(names_sorted) if x == nm]
            slices[nm] = slice(pos[0], pos[-1] + 1) if pos else slice(0, 0)
        return a, b, slices

    # -- solver glue ------------------------------------------------------------------------------
    def problem(self, x_scale: Array, lower: Array | None = None, upper: Array | None = None) -> LeastSquaresProblem:
        return LeastSquaresProblem(self.data_residuals, self.sparsity, x_scale, self.lin_a, self.lin_b,
                                   lower, upper)

    def term_norms(self, r: Array) -> dict[str, float]:
        """Weighted residual norm per term (and 'priors', 'total') from the full residual vector."""
        out: dict[str, float] = {}
        for name in DATA_TERMS:
            sq = sum(float(r[d[name]] @ r[d[name]]) for d in self.rows)
            out[name] = float(np.sqrt(sq))
        pr = r[self.n_data :]
        out["priors"] = float(np.sqrt(pr @ pr))
        out["total"] = float(np.sqrt(r @ r))
        return out
