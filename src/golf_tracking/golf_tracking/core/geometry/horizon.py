"""The camera's tilt from the horizon of the background plate.

The golfer's body says little about the camera's pitch (a camera tilted down by a few degrees sees
nearly the same silhouette as a level one of a golfer leaning toward it), but the scene does: on a golf
course the far ground ends at the horizon under a band of trees or buildings, a straight image row
for a camera without roll. :func:`horizon_row` finds it on the clean plate (no golfer in it): per image
column, the first dark run below the bright sky (the tree line), whose lower edge is the horizon; the
median over the columns that have one. :func:`tilt_from_horizon` turns the row into the pitch of the
optical axis (positive = looking up, as in :func:`golf_tracking.core.geometry.camera.standard_view`),
allowing for the foot of the tree line lying a little below the true horizon (:data:`FOOT_DEPRESSION`).

Images: (H, W, 3) uint8 BGR; rows px (pixel-centre origin); angles rad.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.errors import GeometryError

__all__ = ["horizon_row", "tilt_from_horizon"]

#: Luma (0..255) above which a pixel counts as sky, and below which as the dark tree line.
SKY_LUMA = 125.0
DARK_LUMA = 100.0
#: Rows of sky a column must start with, and the fewest dark rows that make a tree line.
MIN_SKY_ROWS = 3
MIN_DARK_ROWS = 2
#: Share of the columns that must show a sky-over-trees edge, and the largest spread (px, median
#: absolute deviation) of their edge rows, for the horizon to count as found.
MIN_COLUMNS = 0.3
MAX_SPREAD_PX = 4.0
#: Angle (rad) by which the foot of a far tree line lies below the true horizon: atan(camera height /
#: distance), about 0.7 deg for a camera 1.1 m high and trees 80-100 m away.
FOOT_DEPRESSION = 0.012


def _column_edges(luma: FloatArray) -> FloatArray:
    """(W,) float64 row (px) of the lower edge of each column's first dark run below its sky; NaN
    where a column does not start with sky followed by a dark run."""
    h, w = luma.shape
    rows = np.arange(h)[:, None]
    sky = luma > SKY_LUMA
    dark = luma < DARK_LUMA
    # the sky must reach the top of the column, and ends at the first non-sky row
    top_sky = np.cumprod(sky, axis=0).astype(bool)
    sky_rows = top_sky.sum(axis=0)
    below = rows >= sky_rows[None, :]
    first_dark = np.where((dark & below).any(axis=0), np.argmax(dark & below, axis=0), h)
    # the dark run: from its first row down to the first non-dark row
    after = (rows >= first_dark[None, :]) & ~dark
    end = np.where(after.any(axis=0), np.argmax(after, axis=0), h)
    ok = (sky_rows >= MIN_SKY_ROWS) & (first_dark < h) & (end - first_dark >= MIN_DARK_ROWS) & (end < h)
    # the run must start right under the sky (a few mixed rows of the soft tree tops allowed)
    ok &= first_dark - sky_rows <= 3
    return np.where(ok, end - 0.5, np.nan)


def horizon_row(plate: NDArray[np.uint8]) -> float | None:
    """Image row (px) of the horizon in the clean plate ``plate`` ((H, W, 3) uint8 BGR), or None when
    the plate shows no sky over a straight tree line (an indoor net, a camera looking down at the
    grass, a roll)."""
    img = np.asarray(plate)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise GeometryError(f"plate must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
    b, g, r = (img[..., k].astype(np.float64) for k in range(3))
    edges = _column_edges(0.114 * b + 0.587 * g + 0.299 * r)
    found = edges[np.isfinite(edges)]
    if found.size < MIN_COLUMNS * img.shape[1]:
        return None
    row = float(np.median(found))
    if float(np.median(np.abs(found - row))) > MAX_SPREAD_PX:
        return None
    return row


def tilt_from_horizon(camera: PinholeCamera, row: float) -> float:
    """Pitch (rad) of the optical axis above the horizontal for a camera without roll whose tree line
    meets the ground at image row ``row`` (px, :func:`horizon_row`): a horizon above the principal
    point means the camera looks down."""
    if not math.isfinite(row):
        raise GeometryError(f"horizon row must be finite, got {row}")
    return math.atan2(row - camera.cy, camera.fy) - FOOT_DEPRESSION
