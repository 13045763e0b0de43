"""rosbag2 reading and writing on rosbags (no rosbag2_py), with rclpy messages on the Python side.

Bags are rosbag2 directories (``metadata.yaml`` + one ``.mcap`` or ``.db3`` file) in format version 9,
which ``ros2 bag info`` / ``ros2 bag play`` on a Jazzy install read. Message types and offered QoS come
from the wire contract (:mod:`golf_msgs_py.contract`); payloads are CDR, serialized by rclpy, so what is
stored is byte-for-byte what travels on the wire. Stamps are int nanoseconds (the bag's receive time;
header stamps live inside the messages).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import yaml
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer

from golf_msgs_py import contract
from golf_msgs_py.qos import bag_qos
from golf_msgs_py.typestore import msg_class, msgtype_of, typestore

Storage = Literal["mcap", "sqlite3"]
STORAGES: tuple[str, ...] = ("mcap", "sqlite3")
BAG_VERSION: Literal[9] = 9


def cdr_header_stamp(data: bytes | memoryview) -> int | None:
    """Header stamp (ns) of a CDR message whose first field is std_msgs/Header, read without
    deserializing (4-byte encapsulation, then int32 sec, uint32 nanosec); None if too short."""
    if len(data) < 12:
        return None
    little = data[1] & 1  # encapsulation id 0x0001 = CDR little endian
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


class BagError(ValueError):
    """A bag that cannot be read or written; the message names the path (and topic)."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag path does not exist or holds no rosbag2 metadata."""


class UnknownTopicError(BagError):
    """A topic that is not in the bag."""


def _bag_dir(path: Path) -> Path:
    """The rosbag2 directory for ``path`` (a bag directory or the storage file inside one); a lone
    ``.mcap`` / ``.db3`` file without metadata is returned as is (rosbags reads those too)."""
    if path.is_file() and (path.parent / "metadata.yaml").is_file():
        return path.parent
    return path


def _storage_of(path: Path) -> str:
    if path.is_dir():
        files = sorted(p.suffix for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
        suffix = files[0] if files else ""
    else:
        suffix = path.suffix
    return {".mcap": "mcap", ".db3": "sqlite3"}.get(suffix, "unknown")


def _unfold_metadata(path: Path) -> None:
    """Rewrite metadata.yaml in the plainest form for rosbag2's yaml-cpp reader: no line folding
    (rosbags wraps the long RIHS01 type hash over two lines) and ``custom_data`` as a map."""
    data = yaml.safe_load(path.read_text())
    info = data.get("rosbag2_bagfile_information", {})
    if info.get("custom_data") is None:
        info["custom_data"] = {}  # rosbag2 converts this node to a map: an empty map, not null
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(data, default_flow_style=False, sort_keys=False, width=1 << 30))
    tmp.replace(path)


class BagWriter:
    """Write a new rosbag2 bag. Use as a context manager; closing writes metadata.yaml.

    >>> with BagWriter("out/bag") as bag:
    ...     bag.write("/camera/image_raw", image_msg, stamp_ns)
    """

    def __init__(self, path: str | Path, storage: Storage = "mcap", *, compress: bool = False) -> None:
        """``compress``: zstd chunk compression (mcap only; standard MCAP compression that ros2 bag
        and rosbags read transparently). Worth it for large image bags, costs CPU when recording."""
        if storage not in STORAGES:
            raise BagError(f"bag storage must be one of {STORAGES}, got {storage!r}")
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag path {self.path} exists already; refusing to overwrite it")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f"cannot create {self.path.parent} for bag {self.path}: {exc.strerror}") from None
        self.storage = storage
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=plugin)
        if compress:
            if storage != "mcap":
                raise BagError(f"compression is only supported for mcap bags, not {storage!r}")
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._connections: dict[str, Connection] = {}
        self._open = False
        self.counts: dict[str, int] = {}

    def open(self) -> BagWriter:
        if not self._open:
            try:
                self._writer.open()
            except OSError as exc:  # a read-only or full directory: BagError, no traceback
                raise BagError(f"cannot write bag {self.path}: {exc.strerror or exc}") from None
            self._open = True
        return self

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        # Close (writing metadata) even on error: what was recorded so far stays readable.
        self.close()

    def close(self) -> None:
        if self._open:
            self._open = False
            self._writer.close()
            _unfold_metadata(self.path / "metadata.yaml")

    def _connection(self, topic: str, msgtype: str) -> Connection:
        conn = self._connections.get(topic)
        if conn is not None:
            if conn.msgtype != msgtype:
                raise BagError(f"{self.path}: topic {topic} already recorded as {conn.msgtype}, "
                               f"got {msgtype}")
            return conn
        row = contract.BY_NAME.get(topic)
        if row is not None and row.msgtype != msgtype:
            raise BagError(f"{self.path}: topic {topic} carries {row.msgtype} in the contract, "
                           f"got {msgtype}")
        store = typestore()
        if msgtype not in store.fielddefs:
            raise BagError(f"{self.path}: message type {msgtype} of topic {topic} is not in the "
                           "typestore")
        qos = [bag_qos(row)] if row is not None else []
        conn = self._writer.add_connection(topic, msgtype, typestore=store, offered_qos_profiles=qos)
        self._connections[topic] = conn
        self.counts[topic] = 0
        return conn

    def write_raw(self, topic: str, msgtype: str, data: bytes | memoryview, stamp_ns: int) -> None:
        """Append one CDR-serialized message of ``msgtype`` (``pkg/msg/Name``) at ``stamp_ns``."""
        if not self._open:
            raise BagError(f"{self.path}: bag writer is not open")
        self._writer.write(self._connection(topic, msgtype), int(stamp_ns), data)
        self.counts[topic] += 1

    def write(self, topic: str, msg: Any, stamp_ns: int) -> None:
        """Append one rclpy message (type taken from the message, checked against the contract)."""
        self.write_raw(topic, msgtype_of(msg), serialize_message(msg), stamp_ns)


class BagReader:
    """Read a rosbag2 bag (mcap or sqlite3). Opens on construction; usable as a context manager.

    Raises BagNotFoundError for a missing path and BagError for anything unreadable, naming the path.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = _bag_dir(Path(path))
        if not self.path.exists():
            raise BagNotFoundError(f"bag {self.path} does not exist")
        if self.path.is_dir() and not (self.path / "metadata.yaml").is_file():
            raise BagNotFoundError(f"{self.path} is not a rosbag2 bag (no metadata.yaml)")
        if self.path.is_file() and self.path.suffix not in (".mcap", ".db3"):
            raise BagError(f"{self.path} is not a rosbag2 bag (a directory, .mcap or .db3)")
        self.storage = _storage_of(self.path)
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except Exception as exc:  # rosbags raises several types for damaged bags
            raise BagError(f"bag {self.path} cannot be read: {exc}") from None
        self._topics = {
            name: (info.msgtype or "", int(info.msgcount))
            for name, info in self._reader.topics.items()
        }

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._reader.close()

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time)

    @property
    def end_ns(self) -> int:
        return int(self._reader.end_time)

    def topics(self) -> dict[str, tuple[str, int]]:
        """{topic: (msgtype, message count)}."""
        return dict(self._topics)

    def check_topics(self, topics: Iterable[str]) -> list[str]:
        wanted = list(topics)
        unknown = [t for t in wanted if t not in self._topics]
        if unknown:
            raise UnknownTopicError(f"bag {self.path} has no topic {', '.join(unknown)} "
                                    f"(it has: {', '.join(sorted(self._topics)) or 'none'})")
        return wanted

    def messages(self, topics: Iterable[str] | None = None,
                 start_ns: int | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, stamp_ns, raw CDR bytes) in bag-time order, optionally only ``topics``
        and from ``start_ns`` on."""
        conns = list(self._reader.connections)
        if topics is not None:
            wanted = set(self.check_topics(topics))
            conns = [c for c in conns if c.topic in wanted]
        try:
            for conn, stamp, data in self._reader.messages(connections=conns, start=start_ns):
                yield conn.topic, conn.msgtype, int(stamp), bytes(data)
        except Exception as exc:
            raise BagError(f"bag {self.path} is damaged: {exc}") from None

    def read(self, topic: str) -> list[tuple[int, Any]]:
        """All messages of ``topic`` as (stamp_ns, rclpy message)."""
        self.check_topics([topic])
        cls = msg_class(self._topics[topic][0])
        return [(stamp, deserialize_message(data, cls))
                for _, _, stamp, data in self.messages([topic])]
