"""club_tracker node: image + foreground mask -> club (hands, club head), swing phases, initial mu.

Subscribes ``/camera/image_raw``, ``/golf/foreground_mask`` (joined to the image by exact header
stamp) and the latched ``/camera/background`` (optional: shaft evidence against the plate). Publishes,
stamped with the source image's stamp:

* ``/golf/club``: keypoints ``hands`` and ``club_head`` (px) with the shaft confidence -- exactly one
  message per image, NaN / confidence 0 when there is no estimate;
* ``/golf/swing_phase``: one TimeReference per key posture as it is decided (source = phase name,
  time_ref = stamp of the image at the posture, header.stamp = image whose processing decided it);
* ``/golf/mu_init``: named scalar ``mu`` per image (see :mod:`golf_tracking.core.club.phases`).

Phase rules by stroke (parameter ``stroke``): a full swing's (:class:`PhaseDetector`) or a putt's
(:class:`golf_tracking.core.club.stroke.PuttDetector`); ``auto`` runs both and publishes the events of
the putt rules while the hands stay low, those of the swing rules once they rise like a full swing's
(:class:`golf_tracking.core.club.stroke.StrokePhases`).

Latency contract: the club estimate of image k is published once image k + ``lookahead`` has been
processed (the tracker's fixed-lag smoother, default 3 frames), or at the end of the stream, when every
pending image is finalised. The end of the stream is, live, ``flush_timeout_s`` of wall-clock silence
(a pause of the camera); offline (``offline:=true``) it is bag_player's end-of-stream marker on
/diagnostics (``contract.END_OF_STREAM``) once its last image (and that image's mask) has arrived, so
a run's result never depends on machine load. An image waits for its mask until ``mask_wait_frames``
newer images have arrived (then it is processed without one); offline it waits for every mask. Only
a graph that cannot deliver what an offline run waits for (no foreground node, no plate in the bag:
none arrived and nobody publishes it) stops waiting for it, with a warning, after ``flush_timeout_s``
of silence; a slow publisher is waited for, so the result does not depend on machine load. The
graph row declares ``delay_frames = lookahead`` so the player's lead covers the latency.

Bad input never stalls the stream: an image with an unsupported encoding or a mask whose size differs
from the image is reported (error log + diagnostics) and its club message is NaN with confidence 0.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    end_of_stream_values,
    keypoints_to_msg,
    phase_to_msg,
    scalars_to_msg,
    stamp_to_ns,
)
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints, NamedScalars, PhaseEvent
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.phases import DEFAULT_KEY_TIMES, PhaseConfig, PhaseDetection
from golf_tracking.core.club.stroke import STROKE_CHOICES, StrokePhases
from golf_tracking.core.club.tracker import ClubEstimate, ClubTracker
from golf_tracking.core.model.motion_model import load_default_model
from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame
from golf_tracking.nodes.base import GolfNode, declare_param, run_node
from golf_tracking.nodes.live import LiveGate

DEFAULT_FPS = 30.0


def model_key_times() -> tuple[float, float, float, float]:
    """Key postures' normalised times of the shipped motion model (the defaults if it is missing)."""
    try:
        kt = np.asarray(load_default_model().key_times, dtype=np.float64)
        if kt.shape == (4,):
            return (float(kt[0]), float(kt[1]), float(kt[2]), float(kt[3]))
    except Exception:  # noqa: BLE001 - any model problem falls back to the documented defaults
        pass
    return DEFAULT_KEY_TIMES


def stamp_rate(stamps: list[int]) -> float:
    """Frame rate, Hz, from the median positive step of the last 30 image stamps (ns); DEFAULT_FPS
    when that is not known."""
    if len(stamps) >= 2:
        dt = np.diff(np.asarray(stamps[-min(len(stamps), 30) :], dtype=np.float64))
        dt = dt[dt > 0]
        if dt.size:
            return float(1e9 / np.median(dt))
    return DEFAULT_FPS


def _announced_images(values: dict[str, str], logger: Any) -> int:
    """Image count of bag_player's end-of-stream marker (its values); 0, logged, if bad."""
    try:
        return int(values.get("images", "0"))
    except ValueError:
        logger.error(f"end-of-stream marker with a bad image count: {values}")
        return 0


class _Image:
    """An image as received: frame id, (H, W, 3) uint8 BGR pixels (None when it could not be decoded)
    and what was wrong with it."""

    __slots__ = ("frame_id", "frame", "error")

    def __init__(self, frame_id: str, frame: np.ndarray | None, error: str | None) -> None:
        self.frame_id, self.frame, self.error = frame_id, frame, error


def _matching(p: _Image, mask: np.ndarray | None, bg: np.ndarray | None,
              stamp: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The mask ((H, W) uint8) and plate ((H, W, 3) uint8) that fit image ``p`` (None where not); a
    mask of another size is an error of the image (``p.error``)."""
    if p.frame is not None and mask is not None and mask.shape != p.frame.shape[:2]:
        if mask.size:  # zero-size = a mask we rejected, already reported
            p.error = (
                f"mask size {mask.shape[1]}x{mask.shape[0]} differs from the image "
                f"{p.frame.shape[1]}x{p.frame.shape[0]} (stamp {stamp})"
            )
        mask = None
    if bg is not None and p.frame is not None and bg.shape != p.frame.shape:
        bg = None
    return mask, bg


@dataclass(frozen=True)
class _Params:
    """The node's validated parameters."""

    offline: bool
    use_mask: bool
    use_background: bool
    mask_wait: int
    flush_timeout: float
    fps: float
    club: ClubConfig
    phase: PhaseConfig
    stroke: str


def _declare_parameters(node: GolfNode) -> _Params:
    """Declare the club tracker's parameters on ``node`` and return their validated values."""
    d = declare_param
    offline: bool = d(
        node, "offline", False, "Reliable QoS on the image topic (lossless offline runs)", read_only=True
    )
    use_mask: bool = d(
        node, "use_mask", True, "Join each image with its foreground mask", read_only=True
    )
    use_background: bool = d(
        node,
        "use_background",
        True,
        "Use the background plate for shaft evidence when it is published",
        read_only=True,
    )
    mask_wait: int = d(
        node,
        "mask_wait_frames",
        2,
        "Newer images after which an image is "
        "processed without its mask (live runs; offline runs wait for every "
        "mask, up to flush_timeout_s, so results do not depend on timing)",
        int_range=(0, 100, 1),
        read_only=True,
    )
    flush_timeout: float = d(
        node,
        "flush_timeout_s",
        0.5,
        "Live: seconds without a new image after which every pending image is finalised. "
        "Offline (the stream ends on bag_player's end-of-stream marker): seconds of silence after "
        "which a graph that never delivered a mask or a plate is processed without them",
        float_range=(0.05, 60.0, 0.0),
    )
    fps: float = d(
        node,
        "fps",
        0.0,
        "Frame rate for phase timing, Hz (0 = from the image stamps)",
        float_range=(0.0, 1000.0, 0.0),
        read_only=True,
    )
    stroke: str = d(
        node,
        "stroke",
        "auto",
        "Stroke whose phase rules are used: swing, putt, or auto (putt while the hands stay under "
        "PuttConfig.swing_rise shaft lengths above address, core.club.stroke)",
        choices=STROKE_CHOICES,
        read_only=True,
    )
    club = node.declare_config(ClubConfig)
    # key_times: empty (the node's default) = the shipped motion model's
    phase_values = node.declare_settings(PhaseConfig, defaults={"key_times": ()})
    kt_param = phase_values.pop("key_times")
    if kt_param and len(kt_param) != 4:
        raise ValueError(f"parameter 'key_times' must have 4 values, got {len(kt_param)}")
    key_times = tuple(float(v) for v in kt_param) if kt_param else model_key_times()
    try:
        phase = PhaseConfig(key_times=key_times, **phase_values)  # type: ignore[arg-type]  # 4 checked above
    except ValueError as exc:
        raise ValueError(f"club_tracker parameters: {exc}") from None
    return _Params(offline, use_mask, use_background, mask_wait, flush_timeout, fps, club, phase, stroke)


class ClubTrackerNode(GolfNode):
    """Thin ROS wrapper around :class:`ClubTracker` and :class:`PhaseDetector`."""

    def __init__(
        self, *, context: Context | None = None, parameter_overrides: list[Parameter] | None = None
    ) -> None:
        super().__init__("club_tracker", context=context, parameter_overrides=parameter_overrides)
        p = _declare_parameters(self)
        self.offline, self.use_mask, self.use_background = p.offline, p.use_mask, p.use_background
        self.live = LiveGate(self, offline=self.offline)
        self.flush_timeout, self.fps_param = p.flush_timeout, p.fps
        self.club_config, self.phase_config, self.stroke_param = p.club, p.phase, p.stroke
        mask_wait = self._mask_wait_live = p.mask_wait
        self._no_plate = False
        self.tracker = ClubTracker(self.club_config)
        self.phases: StrokePhases | None = None
        # Image + mask by stamp. Live, an image waits for its mask until mask_wait_frames newer images
        # have arrived; offline it waits for every mask (until _stop_waiting gives up on them).
        self._join = FrameJoiner(JoinConfig("image", ("mask",), max_orphans=200,
                                            max_behind=None if self.offline else mask_wait))
        if not self.use_mask:
            self._join.set_expected(())
        self._in_tracker: dict[int, _Image] = {}  # index -> frame pushed, estimate not yet final
        self._images = 0  # images received
        self._stamps: list[int] = []
        self._background: np.ndarray | None = None
        self._next_index = 0
        self._height = 480  # image height, px (speed normalisation of the phase detector)
        self._last_image = time.monotonic()
        self._flushed = True
        self._masks_seen = 0
        self._eos_images: int | None = None  # image count announced by bag_player's end-of-stream marker
        self.published = 0
        self.detected = 0
        self.errors = 0
        image_t, mask_t, bg_t = contract.IMAGE, contract.FOREGROUND_MASK, contract.BACKGROUND
        self._pub_club, self._pub_phase, self._pub_mu = (
            self.create_publisher(msg_class(t.msgtype), t.name, qos_for(t))
            for t in (contract.CLUB, contract.SWING_PHASE, contract.MU_INIT)
        )
        self.create_subscription(msg_class(image_t.msgtype), image_t.name, self._on_image,
                                 qos_for(image_t, offline=self.offline))
        if self.use_mask:
            self.create_subscription(msg_class(mask_t.msgtype), mask_t.name, self._on_mask, qos_for(mask_t))
        if self.use_background:
            self.create_subscription(msg_class(bg_t.msgtype), bg_t.name, self._on_background, qos_for(bg_t))
        if self.offline:
            diag_t = contract.DIAGNOSTICS
            self.create_subscription(msg_class(diag_t.msgtype), diag_t.name, self._on_diagnostics,
                                     qos_for(diag_t))
        self.create_timer(0.05, self._on_timer)

    # -- inputs -------------------------------------------------------------------------------------
    def _on_background(self, msg: Any) -> None:
        try:
            self._background = bgr_from_image(msg)
        except ValueError as exc:
            self.get_logger().error(f"background plate rejected: {exc}")
            return
        self._drain()

    def _on_image(self, msg: Any) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if not self.live.admit(stamp):
            return  # live and behind: dropped (counted)
        self._last_image, self._flushed = time.monotonic(), False
        frame: np.ndarray | None = None
        error: str | None = None
        try:
            frame = bgr_from_image(msg)
        except ValueError as exc:
            error = f"image {stamp}: {exc}"
        image = _Image(msg.header.frame_id or contract.CAMERA_FRAME, frame, error)
        self._images += 1
        if not self._join.add("image", stamp, image):
            # older than an image already processed (out of order): processed now, without a mask
            self._process(JoinedFrame(stamp, {"image": image}, False))
            return
        if error is not None:
            self._join.settle(stamp)  # an image that cannot be used needs no mask
        if not self.use_mask:
            self._drain(force=True)
            return
        self._drain()
        self._check_end_of_stream()

    def _on_mask(self, msg: Any) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self._masks_seen += 1
        try:
            mask: np.ndarray | None = image_to_array(msg)
            if msg.encoding != "mono8":
                raise ValueError(f"mask encoding must be mono8, got {msg.encoding!r}")
        except ValueError as exc:
            self.get_logger().error(f"mask {stamp} rejected: {exc}")
            mask = np.zeros((0, 0), np.uint8)  # arrived, unusable (zero size: already reported)
        if self._join.add("mask", stamp, mask):
            self._drain()
            self._check_end_of_stream()

    def _on_diagnostics(self, msg: Any) -> None:
        values = end_of_stream_values(msg)
        if values is not None:
            self._eos_images = _announced_images(values, self.get_logger())
            self._check_end_of_stream()

    def _check_end_of_stream(self) -> None:
        """Offline: finalise everything once the player's last image and every held mask are in."""
        if self._eos_images is None or self._images < self._eos_images:
            return
        if self.use_mask and self.mask_wait is None and self._join.waiting:
            return  # the masks of the last images are still on their way
        self._eos_images = None
        self._end_stream()

    def _end_stream(self) -> None:
        self.flush()
        self._flushed = True
        self.diag.publish()

    def _on_timer(self) -> None:
        if self._flushed or time.monotonic() - self._last_image < self.flush_timeout:
            return
        if self.offline:
            # Offline the stream ends on the player's marker; silence only means that something an
            # offline run waits for is not coming (a graph without masks, a bag without a plate).
            plate = (self.use_background and self._background is None and not self._no_plate
                     and self.count_publishers(contract.BACKGROUND.name) == 0)
            masks = (self.use_mask and self.mask_wait is None and not self._masks_seen
                     and self.count_publishers(contract.FOREGROUND_MASK.name) == 0)
            if self._join.pending and (plate or masks):
                self._stop_waiting(plate, masks)
                self._drain(force=True)
                self._check_end_of_stream()
            return
        self._stop_waiting(True, True)
        self._end_stream()

    def _stop_waiting(self, plate: bool, masks: bool) -> None:
        """The stream stalled on held images: stop waiting for the plate (``plate``) and / or the
        masks (``masks``) from now on (no plate in this bag, or no foreground node in this graph)."""
        if self._join.pending:
            if plate and self._background is None:
                self._no_plate = True
                self.get_logger().warning("no background plate: club evidence from the image alone")
            if masks and self._join.missing("mask") and not (self.offline and self._masks_seen):
                self._join.set_max_behind(self._mask_wait_live)
                self.get_logger().warning("foreground masks missing: processing images without them")

    # -- processing ---------------------------------------------------------------------------------
    @property
    def has_plate(self) -> bool:
        """True once a usable background plate has arrived."""
        return self._background is not None

    @property
    def mask_wait(self) -> int | None:
        """Newer images after which an image is processed without its mask now (None = it waits for
        its mask: offline, until the node gives up on masks that are not coming)."""
        return self._join.max_behind

    def _drain(self, force: bool = False) -> None:
        """Process pending images in stamp order while the oldest has its mask (or waited enough);
        ``force``: all of them now."""
        if (
            self.offline
            and self.use_background
            and self._background is None
            and not self._no_plate
            and not force
        ):
            return  # offline: the plate is latched and comes first; wait for it (bounded by the timer)
        for joined in self._join.flush() if force else self._join.poll():
            self._process(joined)

    def _process(self, joined: JoinedFrame) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        stamp = joined.stamp_ns
        p: _Image = joined.get("image")
        mask: np.ndarray | None = joined.get("mask")
        index = self._next_index
        self._next_index += 1
        mask, bg = _matching(p, mask, self._background, stamp)
        if p.error is not None:
            self.errors += 1
            self.get_logger().error(f"club tracker: {p.error}; frame published as NaN")
            self.diag.invalid(stamp, p.error)
        frame = None if p.error is not None else p.frame
        if frame is not None:
            self._height = int(frame.shape[0])
        self._stamps.append(stamp)
        self._in_tracker[index] = p
        p.frame = None  # the tracker keeps what it needs
        try:
            out = self.tracker.push(index, stamp, frame, mask, bg)
        except ValueError as exc:  # defensive: a core check rejected the input
            self.get_logger().error(f"club tracker: frame {stamp} skipped: {exc}")
            p.error = str(exc)
            out = self.tracker.push(index, stamp, None, None)
        self._finalise(out)
        self.diag.record(time.perf_counter() - t0, stamp)

    def _fps(self) -> float:
        return self.fps_param if self.fps_param > 0 else stamp_rate(self._stamps)

    def _finalise(self, estimates: list[ClubEstimate]) -> None:
        for est in estimates:
            p = self._in_tracker.pop(est.index, None)
            frame_id = p.frame_id if p is not None else contract.CAMERA_FRAME
            bad = p is not None and p.error is not None
            if bad or not est.valid:
                uv = np.full((2, 2), np.nan)
                conf = np.zeros(2)
            else:
                uv = np.stack([est.hands, est.head])
                conf = np.full(2, est.confidence)
                self.detected += int(est.detected)
            self._pub_club.publish(
                keypoints_to_msg(Keypoints(est.stamp_ns, frame_id, contract.CLUB_KEYPOINTS, uv, conf))
            )
            self.published += 1
            if self.phases is None:
                self.phases = StrokePhases(self._fps(), self._height, self.phase_config, self.stroke_param)
            hands = uv[0] if not bad else np.full(2, np.nan)
            head = uv[1] if not bad else np.full(2, np.nan)
            angle = est.angle if not bad else float("nan")
            self._publish_phases(self.phases.update(est.index, est.stamp_ns, hands, head, angle))
            mu = self.phases.mu_for(est.index)
            self._pub_mu.publish(
                scalars_to_msg(NamedScalars(est.stamp_ns, frame_id, ("mu",), np.array([mu])))
            )
        if estimates:
            self.diag.set("detection_rate", self.detected / max(self.published, 1))
            self.diag.set("published", self.published)
            self.diag.set("errors", self.errors)
            self.diag.set("pending", self.tracker.pending + self._join.pending)

    def _publish_phases(self, events: list[PhaseDetection]) -> None:
        for ev in events:
            self._pub_phase.publish(phase_to_msg(PhaseEvent(ev.detected_stamp_ns, ev.phase, ev.stamp_ns)))
            self.get_logger().info(f"swing phase {ev.phase} at image {ev.stamp_ns} (frame {ev.index})")

    def flush(self) -> None:
        """Nothing computed is lost: every pending image is processed, the tracker's estimates are
        finalised and the phases still open are decided and published."""
        self._drain(force=True)
        self._finalise(self.tracker.flush())
        if self.phases is not None:
            self._publish_phases(self.phases.finish_stream())


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ClubTrackerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
