"""One finished run as arrays indexed by input frame: what the report, the overlay and the comparison draw.

:func:`load_run` reads ``DIR/swing.json`` and the result bag ``DIR/result`` (through
:class:`golf_tracking.evaluation.data.RunData`). Frames are the input images in stamp order (swing.json's
``frame``); every per-frame array has one row per frame and NaN where a topic has no (valid) value.
Images are not loaded here: :func:`iter_images` streams them from the result bag when it recorded them
(``--record-images``), else from the input bag (swing.json's ``source`` or the path given).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from golf_msgs_py import contract
from golf_msgs_py.image import bgr_from_image
from golf_msgs_py.types import CameraIntrinsics
from golf_msgs_py.typestore import msg_class
from golf_tracking.bagio import BagReader, cdr_header_stamp
from golf_tracking.core.arrays import FloatArray, IntArray, UInt8Array
from golf_tracking.core.metrics.swing import SwingCurves, compute_metrics, swing_curves
from golf_tracking.core.mocap.skeleton import JOINT_NAMES
from golf_tracking.evaluation.data import RunData


class ReportError(ValueError):
    """A run directory that cannot be reported on; the message names what is missing."""


@dataclass(frozen=True, eq=False)
class RunView:
    """A run, per input frame (T frames).

    ``stamps_ns`` (T,) int64 ns; ``joints_3d`` (T, J, 3) float64 m, camera optical frame, skeleton order;
    ``hands_px`` / ``club_head_px`` (T, 2) float64 px; ``club_conf`` (T,) [0, 1] (0 when the shaft was
    missed); ``joints_px`` (T, K, 2) px and ``joints_conf`` (T, K) of the 2-D joints ``joint_names_2d``;
    ``mu`` / ``mu_init`` (T,) normalised swing time; ``focal_px`` (T,) fitted focal; ``residual`` (T,)
    the fit's total weighted residual; ``phases`` {phase: frame index}; ``metrics`` swing.json's.
    """

    run_dir: Path
    source: str
    fps: float
    stamps_ns: IntArray
    camera: CameraIntrinsics | None
    joints_3d: FloatArray
    hands_px: FloatArray
    club_head_px: FloatArray
    club_conf: FloatArray
    joint_names_2d: tuple[str, ...]
    joints_px: FloatArray
    joints_conf: FloatArray
    mu: FloatArray
    mu_init: FloatArray
    focal_px: FloatArray
    residual: FloatArray
    phases: dict[str, int]
    metrics: dict[str, float]

    @property
    def frames(self) -> int:
        return len(self.stamps_ns)

    def curves(self, handedness: str = "right") -> SwingCurves | None:
        """:func:`golf_tracking.core.metrics.swing.swing_curves` of the fitted joints (None before a fit
        of the address frame)."""
        phases = {p: int(self.stamps_ns[i]) for p, i in self.phases.items()}
        return swing_curves(self.stamps_ns, self.joints_3d, phases, handedness)

    def metrics_for(self, handedness: str = "right") -> dict[str, float]:
        """The run's metrics (swing.json's) for a right-handed golfer, the node's default; for a
        left-handed one recomputed from the fitted joints and key postures with the lead side swapped."""
        if handedness == "right":
            return self.metrics
        phases = {p: int(self.stamps_ns[i]) for p, i in self.phases.items()}
        return compute_metrics(self.stamps_ns, self.joints_3d, phases, handedness=handedness)

    def project(self, i: int, points: FloatArray) -> FloatArray:
        """(N, 2) px of (N, 3) camera-frame points of frame i with the run's camera (the fitted focal
        length of that frame when there is one); NaN without a camera or behind it."""
        pts = np.asarray(points, dtype=np.float64)
        if self.camera is None:
            return np.full((len(pts), 2), np.nan)
        f = self.focal_px[i] if np.isfinite(self.focal_px[i]) else self.camera.fx
        fy = f * self.camera.fy / self.camera.fx
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(pts[:, 2] > 1e-6, pts[:, 2], np.nan)
            return np.stack([f * pts[:, 0] / z + self.camera.cx, fy * pts[:, 1] / z + self.camera.cy], axis=1)


def _per_frame(index: dict[int, int], rows: dict[int, Any], width: tuple[int, ...],
               value: Any) -> FloatArray:
    out = np.full((len(index),) + width, np.nan)
    for stamp, msg in rows.items():
        if stamp in index:
            out[index[stamp]] = value(msg)
    return out


def _keypoint(kp: Any, name: str) -> tuple[FloatArray, float]:
    if name not in kp.names:
        return np.full(2, np.nan), 0.0
    uv, c = kp.get(name)
    return (uv, c) if c > 0 else (np.full(2, np.nan), 0.0)


def load_run(run_dir: str | Path) -> RunView:
    """The :class:`RunView` of a ``golf-swing track`` output directory; ReportError without swing.json
    or result bag."""
    run_dir = Path(run_dir)
    if not (run_dir / "swing.json").is_file():
        raise ReportError(f"{run_dir} holds no swing.json (is it a `golf-swing track` output directory?)")
    run = RunData(run_dir)
    try:
        swing = run.swing or {}
        stamps = np.array([f["stamp_ns"] for f in swing["per_frame"]], dtype=np.int64)
        index = {int(s): i for i, s in enumerate(stamps)}
        topic = {t: run.topic(t) if run.has(t) else {} for t in (
            contract.JOINTS_3D.name, contract.CLUB.name, contract.JOINTS_2D_TOPIC.name,
            contract.MODEL_STATE.name, contract.MU_INIT.name, contract.RESIDUALS.name)}
        club = topic[contract.CLUB.name]
        j2d = topic[contract.JOINTS_2D_TOPIC.name]
        names2d = next(iter(j2d.values())).names if j2d else contract.JOINTS_2D
        joints_px = np.full((len(stamps), len(names2d), 2), np.nan)
        joints_conf = np.zeros((len(stamps), len(names2d)))
        for s, kp in j2d.items():
            if s in index:
                for k, n in enumerate(names2d):
                    joints_px[index[s], k], joints_conf[index[s], k] = _keypoint(kp, n)
        club_conf = np.zeros(len(stamps))
        for s, kp in club.items():
            if s in index:
                club_conf[index[s]] = _keypoint(kp, "hands")[1]
        state = topic[contract.MODEL_STATE.name]

        def scalar(rows: dict[int, Any], key: str) -> FloatArray:
            return _per_frame(index, rows, (), lambda m: m.as_dict().get(key, np.nan))

        camera = run.intrinsics()
    finally:
        run.close()
    return RunView(
        run_dir=run_dir, source=str(swing.get("source", "")), fps=float(swing.get("fps", 0.0)),
        stamps_ns=stamps, camera=camera,
        joints_3d=_per_frame(index, topic[contract.JOINTS_3D.name], (len(JOINT_NAMES), 3),
                             lambda p: p.positions if p.positions.shape == (len(JOINT_NAMES), 3) else np.nan),
        hands_px=_per_frame(index, club, (2,), lambda kp: _keypoint(kp, "hands")[0]),
        club_head_px=_per_frame(index, club, (2,), lambda kp: _keypoint(kp, "club_head")[0]),
        club_conf=club_conf, joint_names_2d=tuple(names2d), joints_px=joints_px, joints_conf=joints_conf,
        mu=scalar(state, "mu"), mu_init=scalar(topic[contract.MU_INIT.name], "mu"),
        focal_px=scalar(state, "focal_px"), residual=scalar(topic[contract.RESIDUALS.name], "total"),
        phases={p: int(v["frame"]) for p, v in swing.get("phases", {}).items()},
        metrics={k: (np.nan if v is None else float(v)) for k, v in swing.get("metrics", {}).items()})


def image_bag(view: RunView, input_bag: str | Path | None = None) -> Path | None:
    """The bag to read the images from: the result bag if it recorded them, else ``input_bag``, else
    swing.json's source when it is a bag (relative to the working directory, then to the run's
    parent); None when there is none."""
    result = view.run_dir / "result"
    candidates: list[Path] = [result]
    if input_bag is not None:
        candidates.append(Path(input_bag))
    if view.source:
        candidates += [Path(view.source), view.run_dir.parent / view.source]
    for bag in candidates:
        if (bag / "metadata.yaml").is_file() or bag.suffix in (".mcap", ".db3") and bag.is_file():
            try:
                with BagReader(bag) as r:
                    if r.topics().get(contract.IMAGE.name, ("", 0))[1] > 0:
                        return bag
            except ValueError:
                continue
    return None


def iter_images(view: RunView, bag: Path) -> Iterator[tuple[int, UInt8Array]]:
    """(frame index, (H, W, 3) uint8 BGR) for every image of ``bag`` whose stamp is a run frame. An image
    that cannot be decoded (the graph skipped it too; swing.json lists it under "faults") is left out."""
    index = {int(s): i for i, s in enumerate(view.stamps_ns)}
    cls = msg_class(contract.IMAGE.msgtype)
    with BagReader(bag) as r:
        for _, _, t, data in r.messages([contract.IMAGE.name]):  # streamed: a long video need not fit
            stamp = cdr_header_stamp(data)
            i = index.get(stamp if stamp is not None else t)
            if i is None:
                continue
            try:
                img = bgr_from_image(deserialize_message(data, cls))
            except ValueError:
                continue
            yield i, img
