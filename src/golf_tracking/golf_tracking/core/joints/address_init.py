"""Initial 2-D positions of the tracked joints (head, knees, ankles).

Three explicit sources, the paper's "few mouse clicks": a flat parameter list, a YAML file, or a
keypoints message (converted by the node). When none is given the joints are found automatically at
address from the silhouette, because the start of a swing is stereotyped: the mean address posture of
the shipped motion model (:func:`golf_tracking.core.model.motion_model.load_default_model`, PCA weights 0 at
the address key time) is dressed in the body model's ellipsoids (:mod:`golf_tracking.core.model.body`) and
rendered as a silhouette (:mod:`golf_tracking.core.geometry.render`) from a ring of camera azimuths around the
golfer (:func:`golf_tracking.core.geometry.camera.standard_view`). Each template silhouette is scaled to the
observed body's height, slid over it, and scored by intersection over union; the best template's
projected joints, mapped through the same scale and shift, are the initial positions.

The observed mask is cleaned first: a morphological opening removes the thin club shaft and the
largest connected component is kept, so the club head, small blobs and noise do not move the box.

Pixels ``(u, v)``: u right, v down, origin at the centre of the top-left pixel, float64 px.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import yaml

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.geometry.camera import PinholeCamera, standard_view
from golf_tracking.core.geometry.render import Appearance, Ellipsoids, Renderer
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, forward_kinematics
from golf_tracking.core.model.body import body_model, ellipsoids
from golf_tracking.core.model.motion_model import load_default_model

__all__ = [
    "DEFAULT_AZIMUTHS",
    "AddressFit",
    "AddressTemplate",
    "JointInitError",
    "address_templates",
    "body_silhouette",
    "fit_address",
    "from_mapping",
    "hidden_at_address",
    "load_yaml",
    "parse_flat",
]

#: Default ring of template azimuths, degrees (camera.standard_view convention).
DEFAULT_AZIMUTHS: tuple[float, ...] = tuple(float(a) for a in range(0, 360, 15))


# -- explicit initialisation -------------------------------------------------------------------------


class JointInitError(ValueError):
    """Initial joint positions that cannot be used (wrong count, unknown names, unreadable file)."""


def parse_flat(values: Sequence[float], names: Sequence[str]) -> FloatArray:
    """``(N, 2)`` px from a flat list ``[u0, v0, u1, v1, ...]`` in ``names`` order (NaN = not given)."""
    arr = np.asarray(list(values), dtype=np.float64)
    if arr.size != 2 * len(names):
        raise JointInitError(f"initial positions need 2 values (u, v) per joint for {list(names)}: "
                             f"expected {2 * len(names)} numbers, got {arr.size}")
    return arr.reshape(len(names), 2)


def from_mapping(data: Mapping[str, object], names: Sequence[str]) -> FloatArray:
    """``(N, 2)`` px from ``{name: [u, v]}`` (optionally nested under a ``joints`` key).

    Joints missing from the mapping are NaN; unknown names and malformed entries raise JointInitError.
    """
    table = data.get("joints", data) if isinstance(data, Mapping) else data
    if not isinstance(table, Mapping):
        raise JointInitError("initial joints must be a mapping {name: [u, v]}")
    unknown = sorted(set(map(str, table)) - set(names))
    if unknown:
        raise JointInitError(f"unknown joint names {unknown}; expected some of {list(names)}")
    out = np.full((len(names), 2), np.nan)
    for i, n in enumerate(names):
        if n in table:
            v = table[n]
            try:
                uv = np.asarray(v, dtype=np.float64).reshape(2)
            except (TypeError, ValueError):
                raise JointInitError(f"joint {n!r}: expected [u, v] in px, got {v!r}") from None
            if not np.all(np.isfinite(uv)):
                raise JointInitError(f"joint {n!r}: position must be finite, got {v!r}")
            out[i] = uv
    return out


def load_yaml(path: str | Path, names: Sequence[str]) -> FloatArray:
    """``(N, 2)`` px from a YAML file holding ``{joints: {name: [u, v], ...}}`` (or the bare mapping)."""
    p = Path(path)
    if not p.is_file():
        raise JointInitError(f"initial joints file not found: {p}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise JointInitError(f"initial joints file {p} is not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise JointInitError(f"initial joints file {p} must hold a mapping {{joints: {{name: [u, v]}}}}")
    try:
        return from_mapping(data, names)
    except ValueError as exc:
        raise JointInitError(f"initial joints file {p}: {exc}") from None


# -- automatic initialisation at address ---------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AddressTemplate:
    """The mean address posture seen from one azimuth.

    ``silhouette``: (h, w) bool body silhouette cropped to its bounding box; ``joints``: (N, 2) px of
    the tracked joints relative to the box's top-left pixel, at the template's scale; ``depth``: (N,)
    m, the joints' distance along the optical axis (which of two overlapping joints is in front).
    """

    azimuth_deg: float
    silhouette: BoolArray
    joints: FloatArray
    depth: FloatArray


@dataclass(frozen=True)
class AddressFit:
    """Result of :func:`fit_address`: ``uv`` (N, 2) px, the chosen template azimuth (deg), the IoU of
    the fit in [0, 1], the observed body box ``(x0, y0, x1, y1)`` px (inclusive) and the chosen
    template's joint depths ``depth`` (N,) m."""

    uv: FloatArray
    azimuth_deg: float
    iou: float
    box: tuple[int, int, int, int]
    depth: FloatArray


def address_templates(
    names: Sequence[str],
    *,
    width: int = 640,
    height: int = 480,
    focal_px: float | None = None,
    distance_m: float = 4.0,
    camera_height_m: float = 1.1,
    azimuths_deg: Sequence[float] = DEFAULT_AZIMUTHS,
    handedness: str = "right",
) -> list[AddressTemplate]:
    """Render the model's mean address posture from each azimuth (one template per azimuth).

    The camera is a pinhole of the given size and focal length (default 0.94 width) at
    ``distance_m`` and ``camera_height_m``, aimed at the hips; only the silhouette's shape and the
    joints' place in it are kept, so these need only be roughly right.
    """
    # Imported here: the model and renderer are only needed for automatic initialisation.

    missing = [n for n in names if n not in JOINT_INDEX]
    if missing:
        raise ValueError(f"joints {missing} are not skeleton joints")
    model = load_default_model("full_swing", handedness)
    mu = model.key_time("address")
    alpha = np.zeros(model.num_components)
    root_p, root_r, joint_r = model.full_pose(alpha, np.asarray(mu))
    pos, frames = forward_kinematics(model.skeleton, root_p, root_r, joint_r)
    body = body_model(model.skeleton)
    centers, rots, radii = ellipsoids(body, pos, frames)
    hip_height = float(pos[JOINT_INDEX["pelvis"], 2])
    cam = PinholeCamera.centered(width, height, focal_px if focal_px else 0.94 * width)
    renderer = Renderer(cam)
    blank = np.zeros((height, width, 3), np.uint8)
    look = Appearance.uniform(len(centers))
    idx = [JOINT_INDEX[n] for n in names]
    out: list[AddressTemplate] = []
    for az in azimuths_deg:
        pose = standard_view(float(az), distance_m, camera_height_m, (0.0, 0.0, hip_height))
        ell = Ellipsoids(pose.world_to_camera(centers), pose.rotate_to_camera(rots), radii)
        mask = renderer.render(ell, look, blank).mask
        box = _box(mask)
        if box is None:
            continue
        x0, y0, x1, y1 = box
        in_cam = pose.world_to_camera(pos[idx])
        uv = cam.project(in_cam)
        out.append(AddressTemplate(float(az), mask[y0:y1 + 1, x0:x1 + 1].copy(), uv - [x0, y0],
                                   np.asarray(in_cam, np.float64)[:, 2].copy()))
    if not out:
        raise ValueError("the address posture is not visible from any template azimuth")
    return out


def _box(mask: BoolArray) -> tuple[int, int, int, int] | None:
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return None
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


def body_silhouette(mask: npt.NDArray[np.generic], shaft_px: int | None = None) -> BoolArray:
    """The golfer's body in a foreground mask (H, W) (bool or 0/255): the club shaft removed by an
    opening with a ``shaft_px`` disc, then the largest connected component.

    ``shaft_px`` None: 3 % of the height of the largest component after a 3 px opening (the shaft is
    about 2.5 % of the golfer's height wide near the ground in a face-on view), at least 3 px (a smaller
    golfer's legs are only a few px wide).
    """
    if mask.ndim != 2:
        raise ValueError(f"mask must be (H, W), got shape {mask.shape}")
    m = (np.asarray(mask) > 0).astype(np.uint8)
    if shaft_px is None:
        rough = _box(body_silhouette(m, 3))
        if rough is None:
            return np.zeros(mask.shape, bool)
        shaft_px = max(3, int(round(0.03 * (rough[3] - rough[1] + 1))) | 1)
    if shaft_px > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (shaft_px, shaft_px))
        m = np.asarray(cv2.morphologyEx(m, cv2.MORPH_OPEN, k), np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, bool)
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    out: BoolArray = labels == best
    return out


def fit_address(
    mask: npt.NDArray[np.generic],
    templates: Sequence[AddressTemplate],
    *,
    min_height_px: int = 40,
    shift_frac: float = 0.15,
    shaft_px: int | None = None,
    stretches: Sequence[float] = (0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15),
    heights: Sequence[float] = (0.82, 0.86, 0.9, 0.94, 0.97, 1.0, 1.03),
    part_stretches: Sequence[float] = (0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15),
    part_margin_px: int = 0,
    cut_heights: Sequence[float] = (1.05, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.5, 1.6),
) -> AddressFit:
    """Fit the address templates to a foreground mask (H, W); see the module docstring.

    Each template is scaled to the observed body height, stretched horizontally by each of
    ``stretches`` and slid horizontally by up to ``shift_frac`` of the body width; the three best
    azimuths are tried again at each of ``heights`` (fractions of the box height: a club head joined
    to the feet makes the box too tall); the best IoU wins. The head band (top 22 %) and the leg band
    (bottom 45 %) of the winning template are then placed again on their own (horizontal shift and
    stretch ``part_stretches``; the legs with ``part_margin_px`` of vertical slack) and move the joints
    inside them. Raises ValueError when there is no usable silhouette (smaller than ``min_height_px``) or no
    template.

    A silhouette cut by the bottom of the image (feet or legs outside it: zoomed in, a low camera) is
    not the body's height: the templates are then also tried taller than the box by ``cut_heights``,
    hanging from the box's top and scored on the rows inside the image only. Joints that fall outside
    the image are NaN in ``uv`` (reported as not seen, never guessed at the border).
    """
    if not templates:
        raise ValueError("fit_address needs at least one template")
    body = body_silhouette(mask, shaft_px)
    box = _box(body)
    if box is None:
        raise ValueError("no foreground silhouette in the mask")
    x0, y0, x1, y1 = box
    h = y1 - y0 + 1
    w = x1 - x0 + 1
    if h < min_height_px:
        raise ValueError(f"silhouette is only {h} px tall (need >= {min_height_px})")
    pad_x = int(np.ceil((shift_frac + 0.1) * w)) + 2
    pad_y = int(np.ceil(max(0.0, max(heights) - 1.0) * h)) + 3
    crop = body[max(y0 - pad_y, 0):y1 + pad_y + 1, max(x0 - pad_x, 0):x1 + pad_x + 1].astype(np.float32)
    ox = x0 - max(x0 - pad_x, 0)
    oy = y0 - max(y0 - pad_y, 0)
    cx = x0 - ox  # image column of crop column 0
    cy = y0 - oy
    total = float(body.sum())
    cut = y1 >= body.shape[0] - 2  # the body leaves the image at the bottom
    visible = crop.shape[0] - oy  # rows from the box top to the crop's (the image's) bottom

    # (IoU, template, placed silhouette, column, row, its height before the cut)
    Fit = tuple[float, AddressTemplate, npt.NDArray[np.float32], int, int, int]

    def fit(t: AddressTemplate, hh: int) -> Fit | None:
        th, tw = t.silhouette.shape
        size = (max(int(round(tw * hh / th)), 1), hh)
        base = np.asarray(cv2.resize(t.silhouette.astype(np.float32), size, interpolation=cv2.INTER_AREA),
                          np.float32)
        if cut:  # only the template's rows that can lie inside the image are compared
            base = base[:visible]
        # Golfers differ in build and stance width more than in height: stretch horizontally.
        found = _place(crop, base, stretches, total)
        return None if found is None else (found[0], t, found[1], found[2], found[3], hh)

    # Every azimuth at the box height, then the best few also at other heights: a club head or a
    # shadow joined to the feet makes the box taller than the body.
    first = sorted((f for f in (fit(t, h) for t in templates) if f is not None), key=lambda f: -f[0])
    if not first:
        raise ValueError("no template fits the silhouette's size")
    best = first[0]
    for cand in first[:3]:
        for hs in tuple(heights) + (tuple(cut_heights) if cut else ()):
            hh = int(round(hs * h))
            if hh == h or hh < 8:
                continue
            f = fit(cand[1], hh)
            if f is not None and f[0] > best[0]:
                best = f
    score, t, tm, ix, iy, h = best
    th, tw = t.silhouette.shape
    uv_t = (t.joints + 0.5) * [tm.shape[1] / tw, h / th] - 0.5  # joints in the fitted template
    uv = uv_t + [cx + ix, cy + iy]
    # Refine the head and the legs on their own bands: the mean posture's stance width and head
    # carriage differ from any one golfer's more than the whole silhouette's shape does.
    # Bands slide sideways only by default: vertical slack biases the IoU toward the band's densest
    # rows (measured: the legs moved up by the whole slack), and the global fit fixes the heights.
    bands = ((0.0, 0.22, uv_t[:, 1] < 0.3 * h, 0), (0.55, 1.0, uv_t[:, 1] > 0.5 * h, part_margin_px))
    for lo, hi, sel, m in bands:
        if not sel.any():
            continue
        a, b = int(lo * h), int(round(hi * h))
        r0 = max(iy + a - m, 0)
        band = crop[r0:iy + b + m]
        part = _place(band, tm[a:b][: band.shape[0]], part_stretches, float(band.sum()))
        if part is None:
            continue
        _, ptm, px, py = part
        k = ptm.shape[1] / tm.shape[1]
        uv[sel] = (uv_t[sel] - [0.0, a] + 0.5) * [k, 1.0] - 0.5 + [cx + px, cy + r0 + py]
    rows, cols = body.shape
    outside = (uv[:, 0] < -0.5) | (uv[:, 0] > cols - 0.5) | (uv[:, 1] < -0.5) | (uv[:, 1] > rows - 0.5)
    uv[outside] = np.nan
    return AddressFit(uv, t.azimuth_deg, score, box, t.depth.copy())


def hidden_at_address(uv: npt.ArrayLike, depth: npt.ArrayLike, radius_px: float,
                      min_gap_m: float = 0.05) -> BoolArray:
    """(N,) bool: joints whose image patch at address is another joint's, nearer the camera.

    ``uv`` (N, 2) px initial positions, ``depth`` (N,) m (e.g. :attr:`AddressFit.depth`): a joint is
    hidden when another joint lies within ``radius_px`` of it in the image (the two patches share
    most of their pixels) and at least ``min_gap_m`` nearer the camera. Such a patch shows the near
    joint, so it is no independent evidence of the far one (down-the-line: the far knee and ankle
    behind the near leg). NaN rows are never hidden and hide nothing.
    """
    p = np.asarray(uv, dtype=np.float64)
    z = np.asarray(depth, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or z.shape != (len(p),):
        raise ValueError(f"uv must be (N, 2) and depth (N,), got {p.shape} and {z.shape}")
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    in_front = z[None, :] < z[:, None] - min_gap_m  # [i, j]: j is nearer than i
    close = np.nan_to_num(d, nan=np.inf) < radius_px
    out: BoolArray = np.any(close & in_front, axis=1)
    return out


def _place(crop: npt.NDArray[np.float32], template: npt.NDArray[np.float32], stretches: Sequence[float],
           total: float) -> tuple[float, npt.NDArray[np.float32], int, int] | None:
    """Best IoU placement of ``template`` stretched horizontally by one of ``stretches`` inside
    ``crop`` (``total`` = foreground pixels it holds): (iou, stretched template, col, row) or None."""
    best: tuple[float, npt.NDArray[np.float32], int, int] | None = None
    h, w = template.shape
    for k in stretches:
        nw = max(int(round(w * k)), 1)
        if nw > crop.shape[1] or h > crop.shape[0] or h < 1:
            continue
        tm = template if nw == w else np.asarray(
            cv2.resize(template, (nw, h), interpolation=cv2.INTER_AREA), np.float32)
        inter = cv2.matchTemplate(crop, tm, cv2.TM_CCORR)  # overlap of every placement
        iou = inter / (float(tm.sum()) + total - inter)
        iy, ix = np.unravel_index(int(np.argmax(iou)), iou.shape)
        if best is None or float(iou[iy, ix]) > best[0]:
            best = (float(iou[iy, ix]), tm, int(ix), int(iy))
    return best
