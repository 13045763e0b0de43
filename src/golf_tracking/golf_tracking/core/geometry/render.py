"""Fast ray-cast renderer of a volumetric body (ellipsoids) and a thin club over a background.

Everything here is in the ``camera_optical`` frame (x right, y down, z forward, metres) and pixels with
the pixel-centre origin (see :mod:`golf_tracking.core.geometry.camera`).

How it works, per ellipsoid ``x = c + R diag(r) s, |s| = 1``:

* its exact image-space bounding box comes from the dual image conic ``K (M - c c^T) K^T`` with
  ``M = R diag(r)^2 R^T``;
* inside the box, the ray through pixel (u, v) is ``x = z * d(u, v)`` with ``d = K^-1 (u, v, 1)``, so the
  ray parameter *is* the camera depth ``z``; in the unit-sphere frame the ray is ``z a - b`` with ``a``
  affine in (u, v), and the nearest root of ``|z a - b|^2 = 1`` is computed for the whole box at once;
* a z-buffer keeps the nearest surface; the hit point ``s`` on the unit sphere gives the normal
  (``R diag(r)^-1 s``) for Lambert shading and the body-attached texture coordinates (``diag(r) s``, metres
  in the ellipsoid's own frame, so the cloth pattern moves with the limb).

The club is a thin shaft plus a small head, drawn anti-aliased at several sub-frame positions (motion
blur), depth-tested against the body per pixel and alpha-blended. The silhouette mask is exact: body
pixels whose centre ray hits an ellipsoid, plus the club's pixels at the middle sub-frame instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.errors import GeometryError

__all__ = [
    "CLUB_PART",
    "Appearance",
    "ClubPose",
    "Ellipsoids",
    "Lighting",
    "RenderResult",
    "Renderer",
    "ellipsoid_bboxes",
    "render",
]

#: Part id written for club pixels in :attr:`RenderResult.part_id`; body parts use 0..K-1, background -1.
CLUB_PART = 32767

_HASH_SIZE = 4096


@dataclass(frozen=True, eq=False)
class Ellipsoids:
    """K ellipsoids in the camera frame: ``centers`` (K, 3) m, ``rotations`` (K, 3, 3) (local -> camera),
    ``radii`` (K, 3) m (semi-axes along the local x, y, z axes)."""

    centers: FloatArray
    rotations: FloatArray
    radii: FloatArray

    def __post_init__(self) -> None:
        c = np.asarray(self.centers, dtype=np.float64)
        r = np.asarray(self.rotations, dtype=np.float64)
        s = np.asarray(self.radii, dtype=np.float64)
        k = c.shape[0] if c.ndim == 2 else -1
        if c.shape != (k, 3) or r.shape != (k, 3, 3) or s.shape != (k, 3):
            raise GeometryError(
                "ellipsoids need centers (K,3), rotations (K,3,3), radii (K,3); "
                f"got {c.shape}, {r.shape}, {s.shape}"
            )
        if np.any(~np.isfinite(s)) or np.any(s <= 0):
            raise GeometryError("ellipsoid radii must be positive and finite")
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "rotations", r)
        object.__setattr__(self, "radii", s)

    def __len__(self) -> int:
        return int(self.centers.shape[0])


@dataclass(frozen=True, eq=False)
class ClubPose:
    """Club sub-frame positions in the camera frame over the exposure: ``grip`` (S, 3), ``head`` (S, 3) m,
    S odd, sub-frame ``S // 2`` is the frame instant (used for the ground-truth mask)."""

    grip: FloatArray
    head: FloatArray
    shaft_radius: float = 0.007
    head_length: float = 0.11  # along the shaft direction, drawn as a thicker end piece
    head_radius: float = 0.025

    def __post_init__(self) -> None:
        g = np.atleast_2d(np.asarray(self.grip, dtype=np.float64))
        h = np.atleast_2d(np.asarray(self.head, dtype=np.float64))
        if g.shape != h.shape or g.ndim != 2 or g.shape[1] != 3 or g.shape[0] % 2 != 1:
            raise GeometryError(f"club grip/head must both be (S, 3) with S odd, got {g.shape} and {h.shape}")
        object.__setattr__(self, "grip", g)
        object.__setattr__(self, "head", h)


@dataclass(frozen=True, eq=False)
class Appearance:
    """How the K body parts look: ``colors`` (K, 3) BGR in [0, 255]; ``texture`` (K,) amplitude of the
    procedural cloth pattern (0 = plain skin); ``stripes`` (K,) stripe frequency along the local z axis
    (cycles per metre, 0 = none). Texture cells are ``cell`` metres in the part's frame."""

    colors: FloatArray
    texture: FloatArray
    stripes: FloatArray
    cell: float = 0.025
    seed: int = 0

    @classmethod
    def uniform(
        cls, k: int, color: ArrayLike = (120, 120, 160), texture: float = 0.1, seed: int = 0
    ) -> Appearance:
        """K parts of one colour and texture (tests, quick looks)."""
        return cls(
            np.tile(np.asarray(color, dtype=np.float64), (k, 1)), np.full(k, texture), np.zeros(k), seed=seed
        )


@dataclass(frozen=True)
class Lighting:
    """Directional light (``direction`` toward the light, camera frame, unit) plus ambient, BGR gains."""

    direction: tuple[float, float, float] = (-0.3, -0.8, -0.5)
    ambient: float = 0.35
    diffuse: float = 0.75
    club_color: tuple[float, float, float] = (190.0, 190.0, 195.0)
    head_color: tuple[float, float, float] = (35.0, 35.0, 40.0)


@dataclass(frozen=True, eq=False)
class RenderResult:
    """``image`` (H, W, 3) uint8 BGR; ``mask`` (H, W) bool silhouette (body + club at the frame instant);
    ``depth`` (H, W) float32 m camera z of the nearest body/club surface (inf = background);
    ``part_id`` (H, W) int16: body part index, :data:`CLUB_PART`, or -1 for background."""

    image: NDArray[np.uint8]
    mask: NDArray[np.bool_]
    depth: NDArray[np.float32]
    part_id: NDArray[np.int16]


def ellipsoid_bboxes(camera: PinholeCamera, ell: Ellipsoids) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Exact pixel bounding boxes of the ellipsoids' images.

    Returns ``boxes`` (K, 4) int64 ``[u0, v0, u1, v1)`` (half-open, clipped to the image) and ``ok`` (K,)
    bool: ellipsoid entirely in front of the camera and its box non-empty.
    """
    k = len(ell)
    a = ell.rotations * ell.radii[:, None, :]  # R diag(r)
    m = a @ np.swapaxes(a, 1, 2)
    c = ell.centers
    kk = camera.K
    cstar = kk @ (m - c[:, :, None] * c[:, None, :]) @ kk.T  # dual image conic, (K,3,3)
    front = c[:, 2] - np.sqrt(m[:, 2, 2]) > 1e-3
    boxes = np.zeros((k, 4), dtype=np.int64)
    c33 = cstar[:, 2, 2]
    ok = front.copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        lo_hi = []
        for i in (0, 1):
            ci3 = cstar[:, i, 2]
            disc = np.sqrt(np.maximum(ci3 * ci3 - cstar[:, i, i] * c33, 0.0))
            r1 = (ci3 + disc) / c33
            r2 = (ci3 - disc) / c33
            lo_hi.append((np.minimum(r1, r2), np.maximum(r1, r2)))
    (u0, u1), (v0, v1) = lo_hi
    ok &= np.isfinite(u0) & np.isfinite(u1) & np.isfinite(v0) & np.isfinite(v1)
    w, h = camera.width, camera.height
    safe = np.where(ok[:, None], np.stack([u0, v0, u1, v1], axis=1), 0.0)
    # pixel centres at integers: covered pixels have centres in [lo, hi]
    boxes[:, 0] = np.clip(np.ceil(safe[:, 0]), 0, w)
    boxes[:, 1] = np.clip(np.ceil(safe[:, 1]), 0, h)
    boxes[:, 2] = np.clip(np.floor(safe[:, 2]) + 1, 0, w)
    boxes[:, 3] = np.clip(np.floor(safe[:, 3]) + 1, 0, h)
    ok &= (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
    return boxes, ok


def _hash_table(seed: int) -> NDArray[np.float32]:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, _HASH_SIZE).astype(np.float32)


class Renderer:
    """Reusable renderer for one camera (caches pixel rays and the texture hash table).

    ``render(ellipsoids, appearance, background, club=None)`` -> :class:`RenderResult`.
    """

    def __init__(self, camera: PinholeCamera, lighting: Lighting | None = None, seed: int = 0) -> None:
        self.camera = camera
        self.lighting = lighting if lighting is not None else Lighting()
        self._kinv = np.linalg.inv(camera.K)
        self._hash = _hash_table(seed)
        self._u = np.arange(camera.width, dtype=np.float64)
        self._v = np.arange(camera.height, dtype=np.float64)
        ld = np.asarray(self.lighting.direction, dtype=np.float64)
        self._light = ld / np.linalg.norm(ld)

    # -- body -------------------------------------------------------------------------------------
    def _draw_body(
        self,
        ell: Ellipsoids,
        app: Appearance,
        image: NDArray[np.uint8],
        zbuf: NDArray[np.float32],
        part: NDArray[np.int16],
    ) -> None:
        boxes, ok = ellipsoid_bboxes(self.camera, ell)
        lt = self.lighting
        width = self.camera.width
        zflat = zbuf.reshape(-1)
        pflat = part.reshape(-1)
        iflat = image.reshape(-1, 3)
        for k in np.flatnonzero(ok):
            u0, v0, u1, v1 = (int(x) for x in boxes[k])
            rot = ell.rotations[k]
            rad = ell.radii[k]
            g = (rot.T / rad[:, None]) @ self._kinv  # unit-sphere ray direction a(u,v) = g @ (u, v, 1)
            b = (rot.T @ ell.centers[k]) / rad  # ray origin is -b in the unit-sphere frame
            # disc(u, v) = (a.b)^2 - |a|^2 (|b|^2 - 1) = p^T D p, p = (u, v, 1): >= 0 where the ray hits
            gb = g.T @ b
            dq = np.outer(gb, gb) - (b @ b - 1.0) * (g.T @ g)
            if not dq[0, 0] < 0.0:
                continue  # camera inside or on the ellipsoid: not a valid view
            vs = self._v[v0:v1]
            bq = dq[0, 1] * vs + dq[0, 2]
            cq = (dq[1, 1] * vs + 2.0 * dq[1, 2]) * vs + dq[2, 2]
            root = np.sqrt(np.maximum(bq * bq - dq[0, 0] * cq, 0.0))
            lo = np.maximum(np.ceil((-bq + root) / dq[0, 0]), u0).astype(np.int64)
            hi = np.minimum(np.floor((-bq - root) / dq[0, 0]), u1 - 1).astype(np.int64)
            n = np.maximum(hi - lo + 1, 0)
            total = int(n.sum())
            if total == 0:
                continue
            rows = np.repeat(np.arange(v0, v1), n)
            starts = np.repeat(lo - (np.cumsum(n) - n), n)
            cols = starts + np.arange(total)
            fi = rows * width + cols
            # per-pixel work in float32 (half the memory traffic; depth error ~1e-6 relative)
            g32 = g.astype(np.float32)
            b32 = b.astype(np.float32)
            r32 = rad.astype(np.float32)
            bb1 = float(b @ b - 1.0)
            u = cols.astype(np.float32)
            v = rows.astype(np.float32)
            ax = g32[0, 0] * u + g32[0, 1] * v + g32[0, 2]
            ay = g32[1, 0] * u + g32[1, 1] * v + g32[1, 2]
            az = g32[2, 0] * u + g32[2, 1] * v + g32[2, 2]
            aa = ax * ax + ay * ay + az * az
            ab = ax * b32[0] + ay * b32[1] + az * b32[2]
            z = (ab - np.sqrt(np.maximum(ab * ab - aa * bb1, 0.0))) / aa
            win = z < zflat[fi]
            if not win.all():
                fi, z, ax, ay, az = fi[win], z[win], ax[win], ay[win], az[win]
                if fi.size == 0:
                    continue
            # hit point on the unit sphere (local frame); the outward normal there is R diag(1/r) s
            sx = z * ax - b32[0]
            sy = z * ay - b32[1]
            sz = z * az - b32[2]
            w = ((rot.T @ self._light) / rad).astype(np.float32)
            inv = (1.0 / rad).astype(np.float32)
            nx, ny, nz = sx * inv[0], sy * inv[1], sz * inv[2]
            ndotl = (sx * w[0] + sy * w[1] + sz * w[2]) / np.sqrt(nx * nx + ny * ny + nz * nz)
            shade = lt.ambient + lt.diffuse * np.maximum(ndotl, 0.0)
            tex_amp = float(app.texture[k])
            stripes = float(app.stripes[k])
            if tex_amp > 0.0 or stripes > 0.0:
                shade = shade * self._texture(
                    int(k), sx * r32[0], sy * r32[1], sz * r32[2], tex_amp, stripes, app.cell
                )
            zflat[fi] = z
            pflat[fi] = k
            col = app.colors[k].astype(np.float32)
            iflat[fi] = np.clip(shade[:, None] * col[None, :], 0.0, 255.0).astype(np.uint8)

    def _texture(
        self, k: int, px: FloatArray, py: FloatArray, pz: FloatArray, amp: float, stripes: float, cell: float
    ) -> FloatArray:
        """Multiplicative cloth pattern from body-attached coordinates (metres in the part's frame)."""
        out = np.ones_like(px)
        if amp > 0.0:
            ix = np.floor(px / cell).astype(np.int64)
            iy = np.floor(py / cell).astype(np.int64)
            iz = np.floor(pz / cell).astype(np.int64)
            h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791) ^ (k * 2654435761)
            out = out + amp * self._hash[h & (_HASH_SIZE - 1)]
        if stripes > 0.0:
            out = out * (1.0 + 0.12 * np.sign(np.sin(2.0 * np.pi * stripes * pz)))
        return out

    # -- club -------------------------------------------------------------------------------------
    def _segment_px(
        self, p0: FloatArray, p1: FloatArray
    ) -> tuple[tuple[float, float], tuple[float, float], float, float] | None:
        """Projected endpoints and depths of a camera-frame segment (None if it reaches behind the
        camera)."""
        z0, z1 = float(p0[2]), float(p1[2])
        if z0 <= 0.05 or z1 <= 0.05:
            return None
        cam = self.camera
        q0 = (cam.fx * p0[0] / z0 + cam.cx, cam.fy * p0[1] / z0 + cam.cy)
        q1 = (cam.fx * p1[0] / z1 + cam.cx, cam.fy * p1[1] / z1 + cam.cy)
        if max(abs(q0[0]), abs(q0[1]), abs(q1[0]), abs(q1[1])) > 2**20:
            return None
        return q0, q1, z0, z1

    def _draw_club(
        self,
        club: ClubPose,
        image: NDArray[np.uint8],
        zbuf: NDArray[np.float32],
        part: NDArray[np.int16],
        mask: NDArray[np.bool_],
    ) -> None:
        cam = self.camera
        h, w = cam.height, cam.width
        s = club.grip.shape[0]
        mid = s // 2
        lt = self.lighting
        # (shaft, head) pieces per sub-frame, camera frame
        pieces: list[list[tuple[FloatArray, FloatArray, float]]] = []
        for i in range(s):
            grip, head = club.grip[i], club.head[i]
            axis = head - grip
            length = float(np.linalg.norm(axis))
            if length < 1e-6:
                pieces.append([])
                continue
            head_start = head - axis / length * min(club.head_length, 0.5 * length)
            pieces.append([(grip, head_start, club.shaft_radius), (head_start, head, club.head_radius)])
        for j, color in ((0, lt.club_color), (1, lt.head_color)):
            segs: list[tuple[int, tuple[tuple[float, float], tuple[float, float], float, float], int]] = []
            for i in range(s):
                if not pieces[i]:
                    continue
                p0, p1, radius = pieces[i][j]
                seg = self._segment_px(p0, p1)
                if seg is not None:
                    segs.append((i, seg, max(1, int(round(2.0 * radius * cam.fx / min(seg[2], seg[3]))))))
            if not segs:
                continue
            # work in the union box of all sub-frame segments only
            pad = max(t for _, _, t in segs) + 2
            us = [c for _, (q0, q1, _, _), _ in segs for c in (q0[0], q1[0])]
            vs = [c for _, (q0, q1, _, _), _ in segs for c in (q0[1], q1[1])]
            x0 = max(0, int(np.floor(min(us))) - pad)
            y0 = max(0, int(np.floor(min(vs))) - pad)
            x1 = min(w, int(np.ceil(max(us))) + pad + 1)
            y1 = min(h, int(np.ceil(max(vs))) + pad + 1)
            if x1 <= x0 or y1 <= y0:
                continue
            canvas = np.zeros((y1 - y0, x1 - x0), np.uint8)
            acc = np.zeros((y1 - y0, x1 - x0), np.float32)
            seg_mid = None
            for i, seg, thick in segs:
                q0, q1 = seg[0], seg[1]
                canvas[:] = 0
                a = (int(round((q0[0] - x0) * 16)), int(round((q0[1] - y0) * 16)))
                bq = (int(round((q1[0] - x0) * 16)), int(round((q1[1] - y0) * 16)))
                cv2.line(canvas, a, bq, 255, thick, cv2.LINE_AA, 4)
                cv2.accumulate(canvas, acc)
                if i == mid:
                    seg_mid = seg
                    ys, xs = np.nonzero(canvas >= 128)
                    if ys.size:
                        ys, xs = ys + y0, xs + x0
                        zc = self._segment_depth(seg, xs, ys)
                        vis = zc < zbuf[ys, xs]
                        ys, xs, zc = ys[vis], xs[vis], zc[vis]
                        mask[ys, xs] = True
                        part[ys, xs] = CLUB_PART
                        zbuf[ys, xs] = zc
            ys, xs = np.nonzero(acc)
            if ys.size == 0:
                continue
            alpha = np.minimum(acc[ys, xs] * (1.0 / (255.0 * s)), 1.0)[:, None]
            ys, xs = ys + y0, xs + x0
            # blurred copies are depth-tested at the frame-instant segment's depth (the body barely
            # moves within one exposure)
            ref = seg_mid if seg_mid is not None else segs[len(segs) // 2][1]
            zc = self._segment_depth(ref, xs, ys)
            vis = (zc <= zbuf[ys, xs]) | (part[ys, xs] == CLUB_PART)
            ys, xs, alpha = ys[vis], xs[vis], alpha[vis]
            src = image[ys, xs].astype(np.float32)
            image[ys, xs] = (src * (1.0 - alpha) + alpha * np.asarray(color, np.float32)).astype(np.uint8)

    @staticmethod
    def _segment_depth(
        seg: tuple[tuple[float, float], tuple[float, float], float, float],
        xs: NDArray[np.int64],
        ys: NDArray[np.int64],
    ) -> FloatArray:
        """Camera depth (m) of the segment point nearest to each pixel (perspective-correct 1/z lerp)."""
        q0, q1, z0, z1 = seg
        du, dv = q1[0] - q0[0], q1[1] - q0[1]
        l2 = du * du + dv * dv
        if l2 < 1e-12:
            lam = np.zeros(xs.shape)
        else:
            lam = np.clip(((xs - q0[0]) * du + (ys - q0[1]) * dv) / l2, 0.0, 1.0)
        return 1.0 / ((1.0 - lam) / z0 + lam / z1)

    # -- public -----------------------------------------------------------------------------------
    def render(
        self,
        ellipsoids: Ellipsoids,
        appearance: Appearance,
        background: NDArray[np.uint8],
        club: ClubPose | None = None,
    ) -> RenderResult:
        """Render over ``background`` (H, W, 3) uint8 BGR (not modified)."""
        cam = self.camera
        if background.shape != (cam.height, cam.width, 3) or background.dtype != np.uint8:
            raise GeometryError(
                f"background must be ({cam.height}, {cam.width}, 3) uint8, "
                f"got {background.shape} {background.dtype}"
            )
        if appearance.colors.shape[0] != len(ellipsoids):
            raise GeometryError(
                f"appearance has {appearance.colors.shape[0]} parts for {len(ellipsoids)} ellipsoids"
            )
        image = background.copy()
        zbuf = np.full((cam.height, cam.width), np.inf, np.float32)  # float32: um precision at 4 m
        part = np.full((cam.height, cam.width), -1, np.int16)
        self._draw_body(ellipsoids, appearance, image, zbuf, part)
        mask = part >= 0
        if club is not None:
            self._draw_club(club, image, zbuf, part, mask)
        return RenderResult(image, mask, zbuf, part)


def render(
    camera: PinholeCamera,
    ellipsoids: Ellipsoids,
    appearance: Appearance,
    background: NDArray[np.uint8],
    club: ClubPose | None = None,
    lighting: Lighting | None = None,
) -> RenderResult:
    """One-shot convenience wrapper around :class:`Renderer` (build a Renderer to render many frames)."""
    return Renderer(camera, lighting, seed=appearance.seed).render(ellipsoids, appearance, background, club)
