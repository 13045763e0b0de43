"""Point correspondences between consecutive frames for the motion fit (objective term (c)).

Textured points (corners) of the golfer's silhouette in frame t-1 are back-projected onto the fitted body
of frame t-1 (the nearest ellipsoid hit along the line of sight, kept in that ellipsoid's own frame, so
the point rides on the limb) and matched into frame t: pyramidal Lucas-Kanade proposes the position (one
vectorised call, sub-pixel) and the normalised cross-correlation of the two patches accepts the match
(>= ``min_score``) and weights it. The objective then asks the body of frame t to reproject each
attached point onto its match.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.config import setting
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.rays import ray_ellipsoid_hits
from golf_tracking.core.fit.window import Correspondences
from golf_tracking.core.geometry.camera import PinholeCamera

__all__ = ["MatchConfig", "match_points", "to_gray"]


@dataclass(frozen=True)
class MatchConfig:
    """max_points: most correspondences per frame pair; patch: correlation patch side, px (odd);
    search: largest accepted displacement per frame, px; min_score: lowest accepted NCC;
    min_distance: spacing of the feature points, px; quality: cv2.goodFeaturesToTrack quality level."""

    max_points: int = setting(
        16, "Most point correspondences per frame pair (0 = off)", lo=0, hi=500, read_only=False,
        param="correspondence_points",
    )
    patch: int = 11
    search: int = 40
    min_score: float = 0.85
    min_distance: int = 9
    quality: float = 0.02

    def __post_init__(self) -> None:
        if self.max_points < 0 or self.patch < 3 or self.patch % 2 == 0 or self.search < 1:
            raise FitError(f"MatchConfig: need max_points >= 0, odd patch >= 3, search >= 1; got {self}")
        if not 0.0 < self.min_score <= 1.0:
            raise FitError(f"MatchConfig.min_score must be in (0, 1], got {self.min_score}")


def to_gray(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """(H, W) or (H, W, 3) BGR uint8 -> (H, W) uint8."""
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    raise FitError(f"image must be (H, W) or (H, W, 3), got {image.shape}")


def _patches(img: NDArray[np.uint8], uv: FloatArray, half: int) -> FloatArray:
    """(N, 2h+1, 2h+1) float patches centred on the rounded pixels uv (N, 2) (inside the image)."""
    d = np.arange(-half, half + 1)
    u = np.rint(uv[:, 0]).astype(np.int64)[:, None, None] + d[None, None, :]
    v = np.rint(uv[:, 1]).astype(np.int64)[:, None, None] + d[None, :, None]
    return img[v, u].astype(np.float64)


def _ncc(
    prev: NDArray[np.uint8], cur: NDArray[np.uint8], p0: FloatArray, p1: FloatArray, half: int,
) -> FloatArray:
    """Normalised cross-correlation (N,) of the patches at p0 in ``prev`` and p1 in ``cur``; 0 for
    textureless patches."""
    a = _patches(prev, p0, half).reshape(len(p0), -1)
    b = _patches(cur, p1, half).reshape(len(p1), -1)
    a = a - a.mean(axis=1, keepdims=True)
    b = b - b.mean(axis=1, keepdims=True)
    na = np.sqrt((a * a).sum(axis=1))
    nb = np.sqrt((b * b).sum(axis=1))
    ok = (na > 2.0 * a.shape[1] ** 0.5) & (nb > 1e-9)  # std above 2 grey levels
    return np.where(ok, (a * b).sum(axis=1) / np.maximum(na * nb, 1e-12), 0.0)


def match_points(
    prev_gray: NDArray[np.uint8],
    gray: NDArray[np.uint8],
    prev_mask: NDArray[np.bool_],
    camera: PinholeCamera,
    centers: FloatArray,
    rotations: FloatArray,
    radii: FloatArray,
    config: MatchConfig,
) -> Correspondences:
    """Correspondences from frame t-1 (image, mask, fitted ellipsoids (K, 3)/(K, 3, 3)/(K, 3) in the
    camera frame, with the camera of that fit) into frame t."""
    if config.max_points == 0 or not prev_mask.any():
        return Correspondences.empty()
    if prev_gray.shape != gray.shape or prev_mask.shape != gray.shape:
        raise FitError(
            f"match_points: image sizes differ: {prev_gray.shape}, {gray.shape}, {prev_mask.shape}"
        )
    h, w = gray.shape
    half = config.patch // 2
    margin = half + config.search + 1
    # Features only inside the silhouette's bounding box (the corner detector costs per pixel).
    vv, uu = np.nonzero(prev_mask[::4, ::4])
    u0, u1 = max(int(uu.min()) * 4 - 4, margin), min(int(uu.max()) * 4 + 5, w - margin)
    v0, v1 = max(int(vv.min()) * 4 - 4, margin), min(int(vv.max()) * 4 + 5, h - margin)
    if u1 - u0 < config.patch or v1 - v0 < config.patch:
        return Correspondences.empty()
    sel = prev_mask[v0:v1, u0:u1].astype(np.uint8)
    feats = cv2.goodFeaturesToTrack(
        np.ascontiguousarray(prev_gray[v0:v1, u0:u1]),
        config.max_points,
        config.quality,
        config.min_distance,
        mask=sel,
        blockSize=5,
    )
    if feats is None:
        return Correspondences.empty()
    pts = feats.reshape(-1, 2).astype(np.float64) + np.array([u0, v0], dtype=np.float64)
    rays = camera.rays(pts)
    part, _, local = ray_ellipsoid_hits(rays, centers, rotations, radii)
    keep = part >= 0
    pts, part, local = pts[keep], part[keep], local[keep]
    if not len(pts):
        return Correspondences.empty()
    # Pyramidal Lucas-Kanade proposes each point's position in frame t (one C call for all points);
    # the normalised cross-correlation of the two patches then accepts or rejects the match.
    nxt, status, _ = cv2.calcOpticalFlowPyrLK(
        prev_gray,
        gray,
        pts.astype(np.float32).reshape(-1, 1, 2),
        None,
        winSize=(config.patch + 4, config.patch + 4),
        maxLevel=2,
    )
    targets = nxt.reshape(-1, 2).astype(np.float64)
    ok = (status.reshape(-1) == 1) & np.all(np.abs(targets - pts) <= config.search, axis=1)
    ok &= np.all((targets >= margin) & (targets < np.array([w, h]) - margin), axis=1)
    scores = np.zeros(len(pts))
    if ok.any():
        scores[ok] = _ncc(prev_gray, gray, pts[ok], targets[ok], half)
    good = scores >= config.min_score
    if not good.any():
        return Correspondences.empty()
    wgt = (scores[good] - config.min_score) / max(1.0 - config.min_score, 1e-6)
    return Correspondences(
        part[good].astype(np.int64), local[good], targets[good], np.clip(0.25 + 0.75 * wgt, 0, 1)
    )
