"""From one synchronised frame to what the objective observes (:class:`FrameObservation`).

The foreground mask gives the silhouette samples (the body part of the mask, thin structures and small
blobs removed, on a regular pixel grid, away from the observed club shaft) and the distance map of the
``outside`` term; consecutive images give the point correspondences (matched on the previous fit's body).
Pixels are full-resolution px, pixel-centre origin; stamps in ns.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.correspondences import match_points, to_gray
from golf_tracking.core.fit.errors import FitError
from golf_tracking.core.fit.poser import BodyBatch
from golf_tracking.core.fit.window import FrameObservation
from golf_tracking.core.geometry.camera import PinholeCamera

__all__ = ["FrameInput", "ObservationBuilder", "main_silhouette", "on_body"]


def main_silhouette(
    mask: NDArray[np.bool_], min_fraction: float, opening_px: int
) -> tuple[NDArray[np.bool_], tuple[int, int]]:
    """The body part of a foreground mask: thin structures (the club shaft, whether the club tracker
    found it or not) removed by a morphological opening with an ``opening_px`` square, then connected
    components smaller than ``min_fraction`` of the largest (distractors, the club head) dropped.

    Returns the body mask over a region of the image (everything outside it is background) and the
    region's top-left pixel (row, column)."""
    full = np.asarray(mask, dtype=np.uint8)
    # Work on the foreground's bounding box plus a margin wider than the opening: the opening and the
    # component labelling are then exactly those of the whole image, at a fraction of the pixels.
    x, y, w, h = cv2.boundingRect(full)
    if w == 0 or h == 0:
        return np.zeros((0, 0), dtype=bool), (0, 0)
    pad = max(opening_px, 1) + 1
    v0, v1 = max(y - pad, 0), min(y + h + pad, full.shape[0])
    u0, u1 = max(x - pad, 0), min(x + w + pad, full.shape[1])
    roi = np.ascontiguousarray(full[v0:v1, u0:u1])
    return _silhouette_roi(roi, min_fraction, opening_px), (v0, u0)


def on_body(body: NDArray[np.bool_], origin: tuple[int, int], uv: FloatArray, margin_px: int = 2) -> bool:
    """Whether image point ``uv`` (2,) px lies on the body mask ``body`` (region with top-left pixel
    ``origin`` (row, column), as :func:`main_silhouette` returns it) at least ``margin_px`` inside it
    (the point and its 4 neighbours that far away all on the body). False for a non-finite point."""
    if not np.isfinite(uv).all():
        return False
    v = int(round(float(uv[1]))) - origin[0] + np.array([0, -margin_px, margin_px, 0, 0])
    u = int(round(float(uv[0]))) - origin[1] + np.array([0, 0, 0, -margin_px, margin_px])
    h, w = body.shape
    if (v < 0).any() or (u < 0).any() or (v >= h).any() or (u >= w).any():
        return False
    return bool(body[v, u].all())


def _at_the_feet(body: NDArray[np.bool_], origin: tuple[int, int], uv: FloatArray, image_rows: int) -> bool:
    """Whether ``uv`` (2,) px lies in the bottom 12 % of the body mask's height (the feet); never when
    the body reaches the image's bottom rows (the feet are outside the image)."""
    rows = np.flatnonzero(body.any(axis=1))
    if not len(rows):
        return False
    top, bottom = rows[0] + origin[0], rows[-1] + origin[0]
    return bottom < image_rows - 2 and bool(uv[1] >= bottom - 0.12 * (bottom - top + 1))


def _silhouette_roi(m8: NDArray[np.uint8], min_fraction: float, opening_px: int) -> NDArray[np.bool_]:
    if opening_px > 1:
        m8 = np.asarray(
            cv2.morphologyEx(m8, cv2.MORPH_OPEN, np.ones((opening_px, opening_px), np.uint8)), dtype=np.uint8
        )
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m8, connectivity=8)
    mask = m8.astype(bool)
    if n <= 2 or min_fraction <= 0:
        return mask
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.concatenate([[False], areas >= min_fraction * areas.max()])
    return np.asarray(keep[labels])


@dataclass(frozen=True, eq=False)
class FrameInput:
    """One synchronised frame as arrays.

    stamp_ns: image stamp, ns. image: (H, W, 3) BGR or (H, W) uint8, or None. mask: (H, W) bool
    foreground, or None. joint_uv: (Q, 2) px in the observation table's order (NaN = not observed);
    joint_conf: (Q,). club_px: (2, 2) px hands and club head (NaN if unknown), or None. mu_init: float
    (NaN if none).
    """

    stamp_ns: int
    image: NDArray[np.uint8] | None
    mask: NDArray[np.bool_] | None
    joint_uv: FloatArray
    joint_conf: FloatArray
    club_px: FloatArray | None = None
    mu_init: float = float("nan")

    def __post_init__(self) -> None:
        uv, conf = np.shape(self.joint_uv), np.shape(self.joint_conf)
        if len(uv) != 2 or uv[1] != 2 or conf != uv[:1]:
            raise FitError(f"FrameInput: joint_uv must be (Q, 2) and joint_conf (Q,), got {uv} and {conf}")
        if self.club_px is not None and np.shape(self.club_px) != (2, 2):
            raise FitError(f"FrameInput: club_px must be (2, 2) (hands, head), got {np.shape(self.club_px)}")
        if self.mask is not None and np.ndim(self.mask) != 2:
            raise FitError(f"FrameInput: mask must be (H, W), got {np.shape(self.mask)}")
        img = np.shape(self.image)[:2] if self.image is not None else None
        if img is not None and self.mask is not None and img != np.shape(self.mask):
            raise FitError(
                f"FrameInput: image {img} and mask {np.shape(self.mask)} differ in size"
            )

class ObservationBuilder:
    """Builds each frame's :class:`FrameObservation`, remembering the previous image and mask for the
    correspondences; feed frames in stamp order."""

    def __init__(self, camera: PinholeCamera, config: FitConfig, club_head_row: int | None = None,
                 hands_row: int | None = None) -> None:
        self.camera = camera
        self.config = config
        self.club_head_row = club_head_row  # the club head's row of joint_uv (None: not observed)
        self.hands_row = hands_row  # the grip's row (moves the head out by 1 / club_head_reach)
        self._prev_gray: NDArray[np.uint8] | None = None
        self._prev_mask: NDArray[np.bool_] | None = None

    def reset(self) -> None:
        """Forget the previous frame (no correspondences into the next one)."""
        self._prev_gray = None
        self._prev_mask = None

    def _reach(self, joint_uv: FloatArray) -> FloatArray:
        """(Q, 2) observations with the club head moved out along the observed shaft (grip -> head) by
        1 / ``club_head_reach``: the club's end, where the model's club head is."""
        k, h, g = self.config.club_head_reach, self.club_head_row, self.hands_row
        if k == 1.0 or h is None or g is None or not np.isfinite(joint_uv[[h, g]]).all():
            return joint_uv
        out = joint_uv.copy()
        out[h] = joint_uv[g] + (joint_uv[h] - joint_uv[g]) / k
        return out

    def _samples(
        self, mask: NDArray[np.bool_], origin: tuple[int, int], club_px: FloatArray | None
    ) -> FloatArray:
        """Foreground sample pixels (S, 2), full-resolution px, on the image's grid of stride
        ``sample_stride``, from a body mask over the region whose top-left pixel is ``origin``."""
        c = self.config
        st = max(1, c.sample_stride)
        v0, u0 = origin
        i0, j0 = (-v0) % st, (-u0) % st  # first region row / column on the image's grid
        vv, uu = np.nonzero(mask[i0::st, j0::st])
        px = np.stack([u0 + j0 + uu * st, v0 + i0 + vv * st], axis=-1).astype(np.float64)
        if club_px is not None and np.isfinite(club_px).all() and len(px):
            a, b = club_px[0], club_px[1]
            ab = b - a
            den = float(ab @ ab)
            if den > 1.0:
                s = np.clip((px - a) @ ab / den, 0.0, 1.3)  # past the head too: motion blur
                dist = np.linalg.norm(px - (a + s[:, None] * ab), axis=1)
                px = px[(dist > c.club_exclusion_px) | (s <= 0.0)]
        if len(px) > c.silhouette_samples:
            idx = np.linspace(0, len(px) - 1, c.silhouette_samples).round().astype(np.int64)
            px = px[idx]
        return px

    def observe(self, fin: FrameInput, corr_body: BodyBatch | None, log_focal: float,
                sizing: bool = False) -> FrameObservation:
        """The observation of one frame: silhouette samples and distance map from the mask, and
        correspondences from the previous frame matched on ``corr_body`` (the previous fit's posed body,
        leading dims (); None = none) with the camera's focal length scaled by exp(log_focal).
        ``sizing``: a frame of the windows that refine the body scale (the club still near address,
        where ``club_head_reach`` holds): its club head is moved out to the club's end."""
        sil = np.zeros((0, 2))
        outside = None
        conf = fin.joint_conf
        uv = self._reach(fin.joint_uv) if sizing else fin.joint_uv
        if fin.mask is not None and fin.mask.any():
            full = fin.mask.astype(bool)
            body, origin = main_silhouette(full, self.config.min_blob_fraction, self.config.thin_opening_px)
            sil = self._samples(body, origin, fin.club_px)
            row = self.club_head_row
            if row is not None and conf[row] > 0 and on_body(body, origin, uv[row]) \
                    and not _at_the_feet(body, origin, uv[row], self.camera.height):
                # A shaft crossing the body ends, for the club tracker, where it meets the body: its
                # head there says nothing of the club's length, which sizes the golfer. (At address
                # the head rests beside the feet, on the silhouette's bottom: that one is the club's,
                # unless the image cuts the feet off.)
                conf = conf.copy()
                conf[row] = 0.0
            st = self.config.outside_step
            small = full[::st, ::st]
            outside = np.asarray(cv2.distanceTransform((~small).astype(np.uint8), cv2.DIST_L2, 3), np.float32)
        corr = None
        gray = to_gray(fin.image) if fin.image is not None else None
        if (
            corr_body is not None
            and gray is not None
            and self._prev_gray is not None
            and self._prev_mask is not None
            and self.config.weights.correspondences > 0
        ):
            corr = match_points(
                self._prev_gray,
                gray,
                self._prev_mask,
                self.camera.scaled_focal(float(np.exp(log_focal))),
                corr_body.centers,
                corr_body.rotations,
                corr_body.radii,
                self.config.matching,
            )
        self._prev_gray = gray
        self._prev_mask = fin.mask.astype(bool) if fin.mask is not None else None
        kwargs = {} if corr is None else {"corr": corr}
        return FrameObservation(
            fin.stamp_ns,
            uv,
            conf,
            sil,
            outside,
            self.config.outside_step,
            mu_init=float(fin.mu_init),
            **kwargs,
        )
