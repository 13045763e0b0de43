"""Check an input bag before the graph runs on it: reject, skip or repair, per fault class.

``golf-swing track`` (through :func:`golf_tracking.pipeline.run_graph`) never runs silently on a bad
input (docs/RELIABILITY.md has the table):

* reject at start (:class:`InputError`, a :class:`~golf_tracking.bagio.BagError`): no image topic, no
  usable image at all, no ``/camera/camera_info`` or one whose intrinsics are not finite and positive
  (the 3-D fit needs them), no usable ``/camera/background`` plate (the foreground masks need it);
* skip the frame with a warning (listed in :attr:`InputReport.skipped`, swing.json ``faults``): an image
  whose encoding is not bgr8 / rgb8 / mono8, whose buffer does not match its size, or whose size differs
  from the plate or camera_info; every node still answers it (marked invalid), so the run goes on;
* repair with a warning (:attr:`InputReport.repairs`, swing.json ``faults``): images out of header-stamp
  order are sorted, images repeating an earlier stamp are dropped (the first is kept); the graph plays
  :func:`write_repaired`'s copy.

Stamps are header stamps, ns.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.serialization import deserialize_message

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_intrinsics, stamp_to_ns
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_msgs_py.typestore import msg_class
from golf_tracking.bagio import BagError, BagReader, BagWriter

__all__ = ["InputError", "InputReport", "SkippedFrame", "check_input", "write_repaired"]


class InputError(BagError):
    """An input the graph cannot run on at all (rejected at start); the message names the cause."""


@dataclass(frozen=True)
class SkippedFrame:
    """An input image the nodes cannot use: index in the (repaired) input, header stamp (ns), why."""

    frame: int
    stamp_ns: int
    reason: str


@dataclass
class InputReport:
    """What :func:`check_input` found. ``order``: bag-order indices of the images to play, in play
    order (sorted by stamp, duplicates left out); ``needs_repair``: the graph must play a repaired copy."""

    frames: int
    skipped: list[SkippedFrame] = field(default_factory=list)
    repairs: list[str] = field(default_factory=list)
    order: list[int] = field(default_factory=list)
    needs_repair: bool = False

    def warnings(self) -> list[str]:
        """One line per repair and per skipped frame."""
        return self.repairs + [f"frame {s.frame} (stamp {s.stamp_ns} ns) skipped: {s.reason}"
                               for s in self.skipped]

    def faults(self) -> dict[str, Any]:
        """The swing.json ``faults`` entry ({} when the input was clean)."""
        out: dict[str, Any] = {}
        if self.repairs:
            out["repaired"] = list(self.repairs)
        if self.skipped:
            out["skipped_frames"] = [{"frame": s.frame, "stamp_ns": s.stamp_ns, "reason": s.reason}
                                     for s in self.skipped]
        return out


def _first(reader: BagReader, topic: str) -> Any | None:
    if topic not in reader.topics():
        return None
    cls = msg_class(reader.topics()[topic][0])
    for _, _, _, data in reader.messages([topic]):
        return deserialize_message(data, cls)
    return None


def _first_size(reader: BagReader, topic: str, size: Callable[[Any], tuple[int, int]], missing: str,
                what: str) -> tuple[int, int]:
    """(width, height) of the first message on ``topic``; InputError saying ``missing`` when there is
    none, and naming ``what`` when it cannot be decoded."""
    msg = _first(reader, topic)
    if msg is None:
        raise InputError(f"bag {reader.path} has no {topic}{missing}")
    try:
        return size(msg)
    except ValueError as exc:
        raise InputError(f"bag {reader.path}: {what} is unusable: {exc}") from None


def _intrinsics_size(reader: BagReader) -> tuple[int, int]:
    def size(msg: Any) -> tuple[int, int]:
        k = msg_to_intrinsics(msg)
        return k.width, k.height

    return _first_size(reader, contract.CAMERA_INFO.name, size, ": the 3-D fit needs the camera intrinsics "
                       "(golf-swing ingest --focal writes them)", contract.CAMERA_INFO.name)


def _plate_size(reader: BagReader) -> tuple[int, int]:
    def size(msg: Any) -> tuple[int, int]:
        arr = bgr_from_image(msg)
        return int(arr.shape[1]), int(arr.shape[0])

    return _first_size(reader, contract.BACKGROUND.name, size, " plate: the foreground masks need one "
                       "(golf-swing ingest --background writes it)", "the background plate")


def _image_problem(msg: Any, sizes: dict[str, tuple[int, int]]) -> str | None:
    try:
        bgr_from_image(msg)
        image_to_array(msg)
    except ValueError as exc:
        return str(exc)
    size = (int(msg.width), int(msg.height))
    for what, want in sizes.items():
        if size != want:
            return f"image is {size[0]}x{size[1]} but the {what} is {want[0]}x{want[1]}"
    return None


def check_input(bag: str | Path, *, start_offset: float = 0.0, need_plate: bool = True,
                need_camera_info: bool = True) -> InputReport:
    """Check ``bag``'s inputs (images from ``start_offset`` s on); raises :class:`InputError` for a
    bag to reject, else returns what to skip and repair. ``need_plate`` / ``need_camera_info``: the
    graph uses the plate / the intrinsics (the foreground masking / the motion optimizer runs)."""
    with BagReader(bag) as r:
        if contract.IMAGE.name not in r.topics():
            raise InputError(f"bag {r.path} has no {contract.IMAGE.name} topic (it has: "
                             f"{', '.join(sorted(r.topics())) or 'none'})")
        sizes: dict[str, tuple[int, int]] = {}
        if need_camera_info:
            sizes["camera_info"] = _intrinsics_size(r)
        if need_plate:
            sizes["background plate"] = _plate_size(r)
        start = r.start_ns + int(start_offset * 1e9) if start_offset > 0 else None
        cls = msg_class(contract.IMAGE.msgtype)
        stamps: list[int] = []
        problems: list[str | None] = []
        for _, _, _, data in r.messages([contract.IMAGE.name], start_ns=start):
            try:
                msg = deserialize_message(data, cls)
            except Exception as exc:  # noqa: BLE001 - rclpy raises several types for bad CDR
                raise InputError(f"bag {r.path}: an image message cannot be decoded: {exc}") from None
            stamps.append(stamp_to_ns(msg.header.stamp))
            problems.append(_image_problem(msg, sizes))
    if not stamps:
        raise InputError(f"bag {bag}: no images from {start_offset:g} s on")
    report = InputReport(frames=0)
    order = sorted(range(len(stamps)), key=lambda i: (stamps[i], i))
    if order != list(range(len(stamps))):
        moved = sum(1 for k, i in enumerate(order) if k != i)
        report.repairs.append(f"{moved} of {len(stamps)} images were out of header-stamp order; "
                              "sorted by stamp")
        report.needs_repair = True
    kept: list[int] = []
    for i in order:
        if kept and stamps[i] == stamps[kept[-1]]:
            report.repairs.append(f"image {i} repeats stamp {stamps[i]} ns of image {kept[-1]}; dropped")
            report.needs_repair = True
            continue
        kept.append(i)
    report.order = kept
    report.frames = len(kept)
    for k, i in enumerate(kept):
        if problems[i] is not None:
            report.skipped.append(SkippedFrame(k, stamps[i], str(problems[i])))
    if len(report.skipped) == len(kept):
        raise InputError(f"bag {bag}: no usable image ({report.skipped[0].reason})")
    return report


def write_repaired(bag: str | Path, dst: str | Path, report: InputReport,
                   start_offset: float = 0.0) -> Path:
    """A copy of ``bag``'s input topics at ``dst`` with the images in ``report.order`` (sorted,
    duplicates dropped), each at its header stamp; returns ``dst``."""
    wanted = [t.name for t in contract.INPUT_TOPICS]
    with BagReader(bag) as r:
        topics = [t for t in wanted if t in r.topics()]
        start = r.start_ns + int(start_offset * 1e9) if start_offset > 0 else None
        images = list(r.messages([contract.IMAGE.name], start_ns=start))
        others = [m for m in r.messages([t for t in topics if t != contract.IMAGE.name])]
        cls = msg_class(contract.IMAGE.msgtype)
        header = [stamp_to_ns(deserialize_message(images[i][3], cls).header.stamp) for i in report.order]
        first = min(header, default=0)
        with BagWriter(dst) as w:
            for topic, msgtype, stamp, data in others:  # latched inputs: not after the first image
                w.write_raw(topic, msgtype, data, min(stamp, first))
            for i, stamp in zip(report.order, header):
                topic, msgtype, _, data = images[i]
                w.write_raw(topic, msgtype, data, stamp)
    return Path(dst)
