"""Run and ground-truth data for evaluators, loaded lazily from bags and converted to dataclasses.

``RunData(dir)`` reads ``dir/result`` (or ``dir`` itself when it is a bag) plus ``dir/swing.json``;
``TruthData(bag)`` reads a ground-truth bag (e.g. a synthetic one with /ground_truth/* topics).
``topic(name)`` gives {header stamp ns: converted message}, converted by the contract type:

* keypoint tables (club, joints_2d, ground-truth club / joints_2d) -> golf_msgs_py.types.Keypoints
* named scalars (mu_init, model_state, residuals, swing_metrics) -> NamedScalars
* joint_states -> JointAngles; PoseStamped -> Pose; PoseArray -> Points3D; CameraInfo ->
  CameraIntrinsics; Image -> numpy array (image_to_array); TimeReference -> PhaseEvent (keyed by the
  event's image stamp); anything else -> the rclpy message.

Frames are indexed by image stamp order (``frame_stamps`` / ``frame_index``).
"""

from __future__ import annotations

import json
from bisect import bisect_left
from pathlib import Path
from typing import Any

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    msg_to_intrinsics,
    msg_to_joint_angles,
    msg_to_keypoints,
    msg_to_phase,
    msg_to_points3d,
    msg_to_pose,
    msg_to_scalars,
    stamp_to_ns,
)
from golf_msgs_py.image import image_to_array
from golf_msgs_py.types import CameraIntrinsics
from golf_tracking.bagio import BagError, BagNotFoundError, BagReader, cdr_header_stamp

KEYPOINT_TOPICS = {contract.CLUB.name, contract.JOINTS_2D_TOPIC.name, contract.JOINTS_2D_INIT.name,
                   contract.GT_JOINTS_2D.name, contract.GT_CLUB.name}
SCALAR_TOPICS = {contract.MU_INIT.name, contract.MODEL_STATE.name, contract.RESIDUALS.name,
                 contract.METRICS.name}
ANGLE_TOPICS = {contract.JOINT_STATES.name, contract.GT_JOINT_STATES.name}
FRAME_TOPICS = (contract.IMAGE.name, contract.FOREGROUND_MASK.name, contract.CLUB.name,
                contract.JOINTS_2D_TOPIC.name, contract.JOINT_STATES.name, contract.JOINTS_3D.name,
                contract.GT_MASK.name, contract.GT_JOINTS_2D.name)


def convert(topic: str, msgtype: str, msg: Any) -> tuple[int, Any]:
    """(key stamp ns, converted object) of one message of ``topic``."""
    if msgtype == "sensor_msgs/msg/JointState":
        if topic in KEYPOINT_TOPICS:
            obj: Any = msg_to_keypoints(msg)
        elif topic in ANGLE_TOPICS:
            obj = msg_to_joint_angles(msg)
        else:
            obj = msg_to_scalars(msg)
        return obj.stamp_ns, obj
    if msgtype == "sensor_msgs/msg/TimeReference":
        ev = msg_to_phase(msg)
        return ev.event_stamp_ns, ev
    if msgtype == "sensor_msgs/msg/Image":
        return stamp_to_ns(msg.header.stamp), image_to_array(msg)
    if msgtype == "sensor_msgs/msg/CameraInfo":
        return stamp_to_ns(msg.header.stamp), msg_to_intrinsics(msg)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        p = msg_to_pose(msg)
        return p.stamp_ns, p
    if msgtype == "geometry_msgs/msg/PoseArray":
        pts = msg_to_points3d(msg)
        return pts.stamp_ns, pts
    header = getattr(msg, "header", None)
    return (stamp_to_ns(header.stamp) if header is not None else 0), msg


class BagData:
    """Lazily loaded, converted topics of one bag."""

    def __init__(self, bag: str | Path) -> None:
        self.path = Path(bag)
        self._reader: BagReader | None = None
        self._cache: dict[str, dict[int, Any]] = {}
        self._stamps: list[int] | None = None

    @property
    def reader(self) -> BagReader:
        if self._reader is None:
            self._reader = BagReader(self.path)
        return self._reader

    def topics(self) -> dict[str, tuple[str, int]]:
        return self.reader.topics()

    def has(self, topic: str) -> bool:
        return topic in self.topics() and self.topics()[topic][1] > 0

    def topic(self, name: str) -> dict[int, Any]:
        """{stamp ns: converted message}, in stamp order; UnknownTopicError if absent."""
        if name not in self._cache:
            msgtype = self.reader.topics().get(name, ("", 0))[0]
            rows = [convert(name, msgtype, m) for _, m in self.reader.read(name)]
            self._cache[name] = dict(sorted(rows, key=lambda r: r[0]))
        return self._cache[name]

    def frame_stamps(self) -> list[int]:
        """Sorted image stamps (the image topic, else the first per-frame topic present)."""
        if self._stamps is None:
            self._stamps = []
            for name in FRAME_TOPICS:
                if self.has(name):
                    self._stamps = sorted(self.topic(name)) if name != contract.IMAGE.name else \
                        sorted(self._image_stamps())
                    break
        return self._stamps

    def _image_stamps(self) -> list[int]:
        out = []
        for _, _, t, data in self.reader.messages([contract.IMAGE.name]):
            hs = cdr_header_stamp(data)
            out.append(hs if hs is not None else t)
        return out

    def frame_index(self, stamp_ns: int) -> int:
        """Index of the frame with this exact stamp; KeyError naming it otherwise."""
        stamps = self.frame_stamps()
        i = bisect_left(stamps, stamp_ns)
        if i < len(stamps) and stamps[i] == stamp_ns:
            return i
        raise KeyError(f"no frame stamped {stamp_ns} ns in {self.path}")

    def phases(self, topic: str) -> dict[str, int]:
        """{phase: image stamp ns} from a TimeReference topic (last detection wins)."""
        if not self.has(topic):
            return {}
        out: dict[str, int] = {}
        for _, m in self.reader.read(topic):
            ev = msg_to_phase(m)
            out[ev.phase] = ev.event_stamp_ns
        return out

    def intrinsics(self) -> CameraIntrinsics | None:
        if not self.has(contract.CAMERA_INFO.name):
            return None
        return next(iter(self.topic(contract.CAMERA_INFO.name).values()))

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None


class RunData(BagData):
    """A ``golf-swing track`` output directory (or a result bag directly)."""

    def __init__(self, run_dir: str | Path) -> None:
        run_dir = Path(run_dir)
        if not run_dir.exists():
            raise BagNotFoundError(f"run directory {run_dir} does not exist")
        bag = run_dir / "result" if (run_dir / "result" / "metadata.yaml").is_file() else run_dir
        if not (bag / "metadata.yaml").is_file() and bag.suffix not in (".mcap", ".db3"):
            raise BagError(f"{run_dir} holds no result bag (expected {run_dir / 'result'})")
        super().__init__(bag)
        self.run_dir = run_dir
        sj = run_dir / "swing.json"
        self.swing: dict[str, Any] | None = json.loads(sj.read_text()) if sj.is_file() else None

    def phases(self, topic: str = contract.SWING_PHASE.name) -> dict[str, int]:
        return super().phases(topic)


class TruthData(BagData):
    """A ground-truth bag (images plus /ground_truth/* topics)."""

    def __init__(self, bag: str | Path) -> None:
        if not Path(bag).exists():
            raise BagNotFoundError(f"truth bag {bag} does not exist")
        super().__init__(bag)
        _ = self.reader  # open now: a bad truth bag fails before any evaluator runs

    def phases(self, topic: str = contract.GT_PHASES.name) -> dict[str, int]:
        return super().phases(topic)
