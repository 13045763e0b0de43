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
* ``priors`` (linear in the state, exact Jacobian): G_t near G_{t-1} (G is the pose of the model's world
  frame in the camera, which moves only with the camera), mu at constant velocity (second differences over
  the previous fitted frames and the window), alpha (whitened: unit variance over the training swings)
  near the previous window's alpha and near 0, mu near the club tracker's mu_init, and the globals near
  their priors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.solver import LeastSquaresProblem
from golf_tracking.core.fit.window import FrameObservation, StateLayout, cross
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.so3 import exp_so3

DATA_TERMS: tuple[str, ...] = ("silhouette", "outside", "joints", "correspondences")
PRIOR_TERMS: tuple[str, ...] = ("prior_alpha", "prior_mu", "prior_root", "prior_global")
TERMS: tuple[str, ...] = DATA_TERMS + ("priors",)


@dataclass(frozen=True, eq=False)
class BodyBatch:
    """Posed bodies in the camera frame; leading dims ``L`` (e.g. (B, f)).

    joints: (*L, P, 3) m model points: the skeleton's J joints, then any extra points of the poser (the
    club's grip and head); centers: (*L, K, 3) m; rotations: (*L, K, 3, 3) (ellipsoid local -> camera,
    columns = axes); radii: (*L, K, 3) m; frames: (*L, J, 3, 3) bone frames or None.
    """

    joints: FloatArray
    centers: FloatArray
    rotations: FloatArray
    radii: FloatArray
    frames: FloatArray | None = None


class Poser(Protocol):
    """Motion model + skeleton + body: the body's geometry for given model parameters."""

    n_alpha: int

    def __call__(
        self, alpha: FloatArray, mu: FloatArray,
        g_position: FloatArray, g_rotation: FloatArray, scale: FloatArray
    ) -> BodyBatch:
        """alpha (N, m), mu (N,), G = pose of the model's world (``golfer``) frame in the camera:
        g_position (N, 3) m, g_rotation (N, 3, 3); scale (N,) body size factor -> BodyBatch with leading
        dim (N,), camera frame."""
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

    def mixing(self, num_joints: int) -> FloatArray:
        """(Q, J) averaging matrix: model point q = sum_j mixing[q, j] * joint_j."""
        m = np.zeros((len(self.names), num_joints))
        for q, s in enumerate(self.joint_sets):
            m[q, list(s)] = 1.0 / len(s)
        return m


@dataclass(frozen=True)
class ObjectiveWeights:
    """Term weights and expected error sizes (sigmas); see the module docstring.

    A residual is ``sqrt(weight) * error / sigma``. Sigmas are in the term's unit (m, px, rad, or
    normalised time); weights are dimensionless. ``*_robust`` = c > 0 bounds that term's normalised
    residuals smoothly, ``e -> c atan(e / c)`` (about e below c, at most c pi / 2 beyond): a stray
    foreground blob or a 2-D tracker that jumped to the wrong limb cannot drag the whole fit; 0 = off.
    """

    silhouette: float = 1.0
    silhouette_sigma_m: float = 0.03
    silhouette_robust: float = 1.0
    joints_robust: float = 4.0
    correspondences_robust: float = 2.0
    outside: float = 1.0
    outside_sigma_px: float = 6.0
    joints: float = 1.0
    correspondences: float = 1.0
    correspondence_sigma_px: float = 4.0
    alpha_prev_sigma: float = 0.5
    alpha_zero_sigma: float = 3.0
    mu_accel_sigma: float = 0.01
    mu_init_sigma: float = 0.15
    root_vel_sigma_m: float = 0.01
    root_vel_sigma_rad: float = 0.01
    log_scale_sigma: float = 0.1
    view_yaw_sigma_rad: float = 0.1
    view_tilt_sigma_rad: float = 0.05
    log_focal_sigma: float = 0.2

    def __post_init__(self) -> None:
        for name, v in self.__dict__.items():
            ok = (
                v >= 0
                if name
                in (
                    "silhouette",
                    "outside",
                    "joints",
                    "correspondences",
                    "silhouette_robust",
                    "joints_robust",
                )
                else v > 0
            )
            if not (np.isfinite(v) and ok):
                raise ValueError(
                    f"ObjectiveWeights.{name} must be {'>= 0' if 'sigma' not in name else '> 0'} "
                    f"and finite, got {v}"
                )


@dataclass(frozen=True, eq=False)
class PriorContext:
    """What the priors compare against.

    alpha_prev: (m,) previous window's alpha, or None for the first window.
    mu_hist: (H,) mu of the fitted frames just before the window (oldest first, H <= 2).
    g_hist: (H, 6) their root poses in this window's local parameterisation (translation m, rotvec rad
        relative to ``r_ref``).
    log_scale_prior, log_focal_prior: means of the global priors.
    view: optional (w_view (3,), axis (3,)): the standard camera view chosen at initialisation as a
        rotation vector in this window's parameterisation, and the model's vertical axis in the camera;
        the prior pulls the rotation about that axis toward it (see ``view_yaw_sigma_rad``).
    """

    alpha_prev: FloatArray | None
    mu_hist: FloatArray
    g_hist: FloatArray
    log_scale_prior: float = 0.0
    log_focal_prior: float = 0.0
    view: tuple[FloatArray, FloatArray] | None = None


def _ellipsoid_quadrics(centers: FloatArray, rotations: FloatArray, radii: FloatArray) -> FloatArray:
    """Per ellipsoid, the quadric of its unit-sphere map, component axis first: (14, *L, K) from
    centers c (*L, K, 3) m, rotations R (*L, K, 3, 3), radii r (*L, K, 3) m.

    With M = diag(1/r) R^T (camera frame -> unit-sphere frame) and A = M^T M (symmetric): A00, A11, A22,
    2 A01, 2 A02, 2 A12 (6), w = A c (3), c^T A c (1), c (3), |c|^2 (1)."""
    # A = R diag(1/r^2) R^T on components (stacked 3x3 matmuls are slow at these sizes)
    rs = rotations * (1.0 / (radii * radii))[..., None, :]
    r = [[rotations[..., j, i] for i in range(3)] for j in range(3)]
    s = [[rs[..., j, i] for i in range(3)] for j in range(3)]

    def a(j: int, k: int) -> FloatArray:
        return np.asarray(s[j][0] * r[k][0] + s[j][1] * r[k][1] + s[j][2] * r[k][2])

    a00, a11, a22, a01, a02, a12 = a(0, 0), a(1, 1), a(2, 2), a(0, 1), a(0, 2), a(1, 2)
    c0, c1, c2 = centers[..., 0], centers[..., 1], centers[..., 2]
    out = np.empty((14,) + centers.shape[:-1])
    out[0], out[1], out[2] = a00, a11, a22
    out[3], out[4], out[5] = 2.0 * a01, 2.0 * a02, 2.0 * a12
    out[6] = a00 * c0 + a01 * c1 + a02 * c2
    out[7] = a01 * c0 + a11 * c1 + a12 * c2
    out[8] = a02 * c0 + a12 * c1 + a22 * c2
    out[9] = out[6] * c0 + out[7] * c1 + out[8] * c2
    out[10], out[11], out[12] = c0, c1, c2
    out[13] = c0 * c0 + c1 * c1 + c2 * c2
    return out


def _ray_products(d: FloatArray) -> FloatArray:
    """(10, ...) products of ray direction components d (3, ...): d0^2, d1^2, d2^2, d0 d1, d0 d2, d1 d2,
    d0, d1, d2, |d|^2 (the ray side of :func:`_ray_gap`)."""
    out = np.empty((10,) + d.shape[1:])
    out[0], out[1], out[2] = d[0] * d[0], d[1] * d[1], d[2] * d[2]
    out[3], out[4], out[5] = d[0] * d[1], d[0] * d[2], d[1] * d[2]
    out[6:9] = d
    out[9] = out[0] + out[1] + out[2]
    return out


def _ray_gap(p: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Smooth ray-ellipsoid distance: ``(gap, z)``, gap (m) from the ray's closest approach (in the
    ellipsoid's unit-sphere frame) in front of the camera, z > 0 where it is in front. p: (10, ...) from
    :func:`_ray_products`, q: (14, ...) from :func:`_ellipsoid_quadrics`; both broadcast.

    The ray z d is z M d - M c in the unit-sphere frame; its closest approach to the origin is at
    z = (d^T A c) / (d^T A d), at distance qn with qn^2 = c^T A c - z d^T A c. The gap is (qn - 1)
    scaled back to metres by |z d - c| / qn (the ellipsoid's radius in that direction). On components,
    because numpy's stacked 3x3 products cost far more per element than plain ones."""
    aa = q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3] + q[4] * p[4] + q[5] * p[5]
    ab = q[6] * p[6] + q[7] * p[7] + q[8] * p[8]
    z = ab / aa
    qn = np.sqrt(np.maximum(q[9] - z * ab, 1e-18))
    dc = q[10] * p[6] + q[11] * p[7] + q[12] * p[8]
    e2 = z * (z * p[9] - 2.0 * dc) + q[13]  # |z d - c|^2, m^2
    return np.maximum(qn - 1.0, 0.0) * np.sqrt(np.maximum(e2, 0.0)) / qn, z


def ray_ellipsoid_distances(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray,
) -> FloatArray:
    """Smooth distance (m) from lines of sight through the camera centre to each ellipsoid.

    rays: (S, 3) unit directions (camera frame) or (*L, S, 3); centers (*L, K, 3), rotations
    (*L, K, 3, 3), radii (*L, K, 3). Returns (*L, K, S) float64, 0 where the ray meets the ellipsoid:
    the ray's closest approach to the ellipsoid in its unit-sphere frame, minus 1, times the ellipsoid's
    radius in the direction of that closest approach.
    """
    q = _ellipsoid_quadrics(centers, rotations, radii)[..., None]  # (14, *L, K, 1)
    gap, z = _ray_gap(_ray_products(np.moveaxis(rays, -1, 0)[..., None, :]), q)
    # Behind the camera: the centre's distance in the unit-sphere frame (far, and smooth).
    return np.asarray(np.where(z > 0, gap, np.sqrt(np.maximum(q[9], 0.0))))


def ray_ellipsoid_distance(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray,
) -> FloatArray:
    """Distance (m) from each line of sight to the nearest ellipsoid, (*L, S); see
    :func:`ray_ellipsoid_distances` for the shapes and the distance."""
    return np.asarray(ray_ellipsoid_distances(rays, centers, rotations, radii).min(axis=-2))


def _nearest_gap(p: FloatArray, q: FloatArray, axis: int = -1) -> FloatArray:
    """Distance to the nearest of each ray's candidate ellipsoids: ray products p (10, ...) and
    quadrics q (14, ...) of the candidates, broadcast; the candidates along ``axis`` of the result."""
    gap, z = _ray_gap(p, q)
    return np.asarray(np.where(z > 0, gap, 1e3).min(axis=axis))


def ray_ellipsoid_hits(
    rays: FloatArray, centers: FloatArray, rotations: FloatArray, radii: FloatArray
) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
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


def bilinear(img: NDArray[np.float32], uv: FloatArray, index: NDArray[np.intp] | None = None) -> FloatArray:
    """Sample a (H, W) map, or maps (F, H, W) picked per point by ``index`` (broadcast against uv's
    leading dims), at pixels uv (..., 2) bilinearly. Outside the image: the border value plus the
    distance to the image (so a distance map keeps growing). NaN uv reads as the map's maximum."""
    h, w = img.shape[-2:]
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
    flat = img.reshape(-1)
    base = v0 * w + u0 if index is None else (np.asarray(index) * h + v0) * w + u0
    f00 = flat[base]
    f01 = flat[base + 1]
    f10 = flat[base + w]
    f11 = flat[base + w + 1]
    val = (f00 * (1 - fu) + f01 * fu) * (1 - fv) + (f10 * (1 - fu) + f11 * fu) * fv
    val = val + np.hypot(u - uc, v - vc)
    if bad.any():
        val = np.where(bad, float(img.max()) if img.size else 0.0, val)
    return np.asarray(val, dtype=np.float64)


#: Points per ellipsoid used by the ``outside`` term, in the unit-sphere frame along the longest axis.
_OUTSIDE_OFFSETS = np.array([-0.6, 0.0, 0.6])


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
            poser._objective_sizes = cached  # type: ignore[attr-defined]
        except AttributeError:
            pass
    return cached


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
        r_ref: FloatArray,
        priors: PriorContext,
        fixed_log_scale: float = 0.0,
        fixed_log_focal: float = 0.0,
        x0: FloatArray | None = None,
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
        k, n_points = _poser_sizes(poser)
        self._k = k
        self._mix = _mixing(table, n_points)
        f = len(frames)
        self._fidx = np.arange(f)
        # Every term is laid out padded to its largest frame, (f, n_term) entries, so that one batched
        # evaluation covers the whole window; padding entries have zero weight (residual 0).
        cam = camera
        s_max = max((fr.sil_px.shape[0] for fr in frames), default=0) if weights.silhouette > 0 else 0
        self._sil_base = np.zeros((f, s_max, 2))
        self._sil_scale = np.zeros((f, s_max))
        for t, fr in enumerate(frames):
            n = fr.sil_px.shape[0] if s_max else 0
            if n:
                self._sil_base[t, :n, 0] = (fr.sil_px[:, 0] - cam.cx) / cam.fx
                self._sil_base[t, :n, 1] = (fr.sil_px[:, 1] - cam.cy) / cam.fy
                self._sil_scale[t, :n] = np.sqrt(weights.silhouette) / weights.silhouette_sigma_m
        has_out = [fr.outside is not None for fr in frames]
        n_out = k * len(_OUTSIDE_OFFSETS) if any(has_out) and weights.outside > 0 else 0
        self._out_maps: NDArray[np.float32] | None = None
        self._out_step = 1
        self._out_scale = np.zeros((f, n_out))
        if n_out:
            ref = next(fr for fr in frames if fr.outside is not None)
            assert ref.outside is not None
            self._out_step = ref.outside_step
            maps = np.zeros((f,) + ref.outside.shape, dtype=np.float32)
            for t, fr in enumerate(frames):
                if fr.outside is not None:
                    if fr.outside.shape != ref.outside.shape or fr.outside_step != ref.outside_step:
                        raise ValueError("WindowObjective: the frames' distance maps differ in size or step")
                    maps[t] = fr.outside
                    self._out_scale[t] = np.sqrt(weights.outside) / weights.outside_sigma_px * fr.outside_step
            self._out_maps = maps
        q = len(table.names)
        self._j_obs = np.zeros((f, q, 2))
        self._j_scale = np.zeros((f, q))
        sig = np.asarray(table.sigma_px)
        for t, fr in enumerate(frames):
            if fr.joint_uv.shape[0] != q:
                raise ValueError(
                    f"WindowObjective: frame {t} has {fr.joint_uv.shape[0]} joint rows, the table {q}"
                )
            self._j_obs[t] = fr.joint_uv
            self._j_scale[t] = np.sqrt(weights.joints * fr.joint_conf) / sig
        if weights.joints == 0 or not self._j_scale.any():
            q = 0
            self._j_obs, self._j_scale = self._j_obs[:, :0], self._j_scale[:, :0]
        c_max = max(len(fr.corr) for fr in frames) if weights.correspondences > 0 else 0
        self._c_part = np.zeros((f, c_max), np.int64)
        self._c_local = np.zeros((f, c_max, 3))
        self._c_target = np.zeros((f, c_max, 2))
        self._c_scale = np.zeros((f, c_max))
        for t, fr in enumerate(frames):
            n = len(fr.corr) if c_max else 0
            if n:
                self._c_part[t, :n] = fr.corr.part
                self._c_local[t, :n] = fr.corr.local
                self._c_target[t, :n] = fr.corr.target
                self._c_scale[t, :n] = (
                    np.sqrt(weights.correspondences * fr.corr.weight) / weights.correspondence_sigma_px
                )
        sizes = {"silhouette": s_max, "outside": n_out, "joints": 2 * q, "correspondences": 2 * c_max}
        self.term_rows: dict[str, slice] = {}
        row_frame = []
        start = 0
        for name in DATA_TERMS:
            self.term_rows[name] = slice(start, start + f * sizes[name])
            start += f * sizes[name]
            row_frame.append(np.repeat(self._fidx, sizes[name]))
        self.n_data = start
        self.row_frame = np.concatenate(row_frame) if row_frame else np.zeros(0, np.int64)
        self.sparsity = np.zeros((self.n_data, layout.n), dtype=bool)
        for t in range(f):
            self.sparsity[np.ix_(np.flatnonzero(self.row_frame == t), layout.frame_columns(t))] = True
        self.lin_a, self.lin_b, self.prior_rows = self._priors()
        # Each silhouette sample is compared with its few nearest ellipsoids at the warm start only:
        # the nearest part does not change within one window's few iterations, and it is K/k times cheaper.
        self._ray_cache: tuple[float, FloatArray] | None = None
        self._memo: list[tuple[bytes, tuple[BodyBatch, FloatArray]]] = []
        kk = candidates if x0 is not None and 0 < candidates < k else k
        # (kk, f, S): the sample axis innermost keeps numpy's inner loops long
        self._cand = np.broadcast_to(np.arange(kk)[:, None, None], (kk, f, s_max)).copy()
        if kk < k and s_max:
            body, focal = self.body(np.asarray(x0, dtype=np.float64)[None])
            quad = _ellipsoid_quadrics(body.centers[0], body.rotations[0], body.radii[0])[..., None]
            gap, z = _ray_gap(self._rays(focal)[:, 0, 0, :, None], quad)  # (f, K, S)
            d = np.where(z > 0, gap, 1e3)
            self._cand = np.moveaxis(np.argpartition(d, kk - 1, axis=-2)[:, :kk], 1, 0)

    # -- helpers ---------------------------------------------------------------------------------
    def _rays(self, focal: FloatArray) -> FloatArray:
        """Products (see ``_ray_products``) of the unit lines of sight of the silhouette samples at
        focal factors (B,): (10, B or 1, 1, f, S), broadcasting against the batch and the candidates."""
        if focal.shape[0] and np.all(focal == focal[0]):
            # Focal is usually fixed: one set of rays per window, shared by every batch row.
            f0 = float(focal[0])
            if self._ray_cache is None or self._ray_cache[0] != f0:
                self._ray_cache = (f0, self._rays_at(np.array([f0])))
            return self._ray_cache[1]
        return self._rays_at(focal)

    def _rays_at(self, focal: FloatArray) -> FloatArray:
        base = self._sil_base
        d = np.empty((3, focal.shape[0]) + base.shape[:2])
        d[:2] = np.moveaxis(base, -1, 0)[:, None] / focal[:, None, None]
        d[2] = 1.0
        return _ray_products(d / np.sqrt((d * d).sum(axis=0)))[:, :, None]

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
        """Camera points (B, ..., 3) -> px (B, ..., 2) with per-batch focal factors (B,)."""
        c = self.camera
        z = np.maximum(pts[..., 2], 1e-3)
        fac = focal.reshape((-1,) + (1,) * (pts.ndim - 2))
        out = np.empty(pts.shape[:-1] + (2,))
        out[..., 0] = c.fx * fac * pts[..., 0] / z + c.cx
        out[..., 1] = c.fy * fac * pts[..., 1] / z + c.cy
        return out

    def data_residuals(self, x: FloatArray) -> FloatArray:
        """Batched data residuals (B, n_data) for states x (B, n)."""
        x = np.atleast_2d(x)
        body, focal = self.body(x)
        bsz = x.shape[0]
        cen, rot, rad = body.centers, body.rotations, body.radii  # (B, f, K, ...)
        parts = []
        fi = self._fidx
        if self._sil_base.shape[1]:
            quad = _ellipsoid_quadrics(cen, rot, rad)  # (14, B, f, K)
            dist = _nearest_gap(self._rays(focal), quad[:, :, fi[:, None], self._cand], axis=1)
            e = dist * self._sil_scale
            c = self.w.silhouette_robust
            parts.append((c * np.arctan(e / c) if c > 0 else e).reshape(bsz, -1))
        if self._out_maps is not None:
            # points along each ellipsoid's longest axis should fall inside the silhouette
            longest = np.arange(3) == np.argmax(rad, axis=-1)[..., None]  # (B, f, K, 3) one-hot
            half_axis = (rot * np.where(longest, rad, 0.0)[..., None, :]).sum(axis=-1)  # (B, f, K, 3) m
            pts = cen[..., None, :] + _OUTSIDE_OFFSETS[:, None] * half_axis[..., None, :]
            uv = self.project(pts.reshape(bsz, len(fi), -1, 3), focal) / self._out_step
            val = bilinear(self._out_maps, uv, fi[:, None])
            parts.append((val * self._out_scale).reshape(bsz, -1))
        if self._j_obs.shape[1]:
            model = np.matmul(self._mix, body.joints)
            res = (self.project(model, focal) - self._j_obs) * self._j_scale[..., None]
            c = self.w.joints_robust
            if c > 0:  # bound the 2-D distance, keep its direction
                n = np.sqrt((res * res).sum(axis=-1, keepdims=True))
                res = res * np.where(n > 1e-9, c * np.arctan(n / c) / np.maximum(n, 1e-9), 1.0)
            parts.append(res.reshape(bsz, -1))
        if self._c_part.shape[1]:
            ti = fi[:, None]
            pi = self._c_part
            pts = (
                cen[:, ti, pi]
                + np.matmul(rot[:, ti, pi], (rad[:, ti, pi] * self._c_local)[..., None])[..., 0]
            )
            res = (self.project(pts, focal) - self._c_target) * self._c_scale[..., None]
            c = self.w.correspondences_robust
            if c > 0:  # a wrong match (occlusion, a neighbouring limb) must not drag the fit
                n = np.sqrt((res * res).sum(axis=-1, keepdims=True))
                res = res * np.where(n > 1e-9, c * np.arctan(n / c) / np.maximum(n, 1e-9), 1.0)
            parts.append(res.reshape(bsz, -1))
        return np.concatenate(parts, axis=1) if parts else np.zeros((bsz, 0))

    # -- priors -----------------------------------------------------------------------------------
    def _priors(self) -> tuple[FloatArray, FloatArray, dict[str, slice]]:
        lay, w, p = self.layout, self.w, self.priors
        n = lay.n
        rows_a: list[FloatArray] = []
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
            second_diff([mu_ref(s), mu_ref(s - 1), mu_ref(s - 2)], w.mu_accel_sigma, "prior_mu")
        # G places the model's world frame in the camera: it moves only with the camera (dG = 0).
        for s in range(max(1, hist), hist + f):
            for c in range(6):
                sig = w.root_vel_sigma_m if c < 3 else w.root_vel_sigma_rad
                (c1, k1), (c0, k0) = g_ref(s, c), g_ref(s - 1, c)
                coeffs: dict[int, float] = {}
                rhs = 0.0
                for col, const, sign in ((c1, k1, 1.0), (c0, k0, -1.0)):
                    if col is None:
                        rhs -= sign * const
                    else:
                        coeffs[col] = sign
                add(coeffs, rhs, sig, "prior_root")
        for t, fr in enumerate(self.frames):
            if np.isfinite(fr.mu_init):
                add({lay.mu.start + t: 1.0}, fr.mu_init, w.mu_init_sigma, "prior_mu")
        if p.view is not None:
            # Golf cameras stand level, face-on or down-the-line: the rotation of the model's world frame
            # stays near the view chosen at initialisation -- about the vertical (the least observable
            # direction face-on) and in tilt (leaning toward / away from the camera, also depth).
            w_view, up = p.view
            u = up / np.linalg.norm(up)
            e1 = cross(u, np.array([1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0]))
            e1 /= np.linalg.norm(e1)
            e2 = cross(u, e1)
            tilt = w.view_tilt_sigma_rad
            for axis, sigma in ((u, w.view_yaw_sigma_rad), (e1, tilt), (e2, tilt)):
                for t in range(f):
                    g = lay.g(t).start + 3
                    add({g + c: float(axis[c]) for c in range(3)}, float(axis @ w_view), sigma, "prior_root")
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
    def problem(
        self, x_scale: FloatArray, lower: FloatArray | None = None, upper: FloatArray | None = None
    ) -> LeastSquaresProblem:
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
