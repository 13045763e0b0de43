"""bag_recorder: record ROS topics into a rosbag2 bag (rclpy raw subscriptions -> rosbags writer).

Messages are stored as received (CDR bytes, no deserialization). The bag timestamp of a message is its
header stamp when it has one (so offline runs give identical, stamp-ordered bags), else the last
header stamp seen (``stamp_source:=receive`` uses the receive time instead, as ``ros2 bag record``).
The bag is closed (metadata.yaml written) when the node is destroyed, which :func:`run_node` does on
SIGINT / SIGTERM too.

Parameters: output (bag path, read-only), storage (mcap | sqlite3), topics (empty = every contract
topic except /clock), offline (reliable image QoS), queue_depth, stamp_source (header | receive),
expect_topics + expect_count (``done`` completes once each of those topics has that many messages
and then nothing arrived for ``drain`` s, so a pipeline knows when every frame is in; once bag_player's
end-of-stream marker is recorded on /diagnostics, a topic whose newest message is stamped at or after
the last image is complete too, since nodes publish in stamp order: a frame a node dropped ends the
run at once, one short, instead of after ``idle_timeout``; a last frame that never comes ends it after
``end_idle`` s without a message past the marker), idle_timeout
(``done`` also completes after that many seconds without a message once something arrived; 0 =
never), progress (a progress line on stderr), stats_file (statistics as JSON when done), latency_topic
(receive time minus header stamp of each message on that topic, ms, in the statistics' ``latency_ms``;
``cpu_s``: the process's CPU from the first message on).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from golf_msgs_py import contract
from golf_msgs_py.contract import QosProfile
from golf_msgs_py.convert import end_of_stream_values
from golf_msgs_py.qos import qos_for
from golf_msgs_py.typestore import msg_class
from golf_tracking.bagio import STORAGES, BagWriter, cdr_header_stamp
from golf_tracking.nodes.bag_player import _has_header
from golf_tracking.nodes.base import STRING_ARRAY, GolfNode, declare_param, run_node

DEFAULT_TOPICS: tuple[str, ...] = tuple(t.name for t in contract.ALL_TOPICS if t is not contract.CLOCK)


def end_of_stream_stamp(data: bytes) -> int | None:
    """The last image stamp (ns) announced by a /diagnostics message (CDR ``data``) carrying
    bag_player's end-of-stream marker (status ``contract.END_OF_STREAM``); None for any other."""
    values = end_of_stream_values(deserialize_message(data, DiagnosticArray))
    if values is None:
        return None
    try:
        return int(values.get("last_image_stamp_ns", ""))
    except ValueError:
        return None


class BagRecorderNode(GolfNode):
    """Writes every message of the chosen topics to a bag; see the module docstring."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("bag_recorder", context=context, parameter_overrides=parameter_overrides,
                         diagnostics_period_s=None)
        d = declare_param
        output = d(self, "output", "", "Path of the bag to create (must not exist)", read_only=True)
        storage = d(self, "storage", "mcap", "Bag storage plugin", choices=STORAGES, read_only=True)
        topics = d(self, "topics", [], "Topics to record; empty = every contract topic but /clock",
                   param_type=STRING_ARRAY, read_only=True)
        self.offline: bool = d(self, "offline", False, "Reliable QoS on the image topic (match a "
                               "player run with offline:=true)", read_only=True)
        depth = d(self, "queue_depth", 1000, "Subscription queue depth of reliable topics",
                  int_range=(1, 100000, 1), read_only=True)
        self.stamp_source: str = d(self, "stamp_source", "header", "Bag timestamp: the header "
                                   "stamp or the receive time", choices=("header", "receive"),
                                   read_only=True)
        self.expect_topics: list[str] = list(d(
            self, "expect_topics", [], "Topics that must reach expect_count messages before the "
            "recorder reports done", param_type=STRING_ARRAY, read_only=True))
        self.expect_count: int = d(self, "expect_count", 0, "Messages expected on each of "
                                   "expect_topics (0 = record until stopped)",
                                   int_range=(0, 10**9, 1), read_only=True)
        self.idle_timeout: float = d(self, "idle_timeout", 0.0, "Report done after this many "
                                     "seconds without messages (0 = never)",
                                     float_range=(0.0, 1e6, 0.0), read_only=True)
        self.progress: bool = d(self, "progress", False, "Print a progress line on stderr",
                                read_only=True)
        self.stats_file: str = d(self, "stats_file", "", "Write the recording statistics (JSON) "
                                 "here when done (empty = no file)", read_only=True)
        self.latency_topic: str = d(self, "latency_topic", "", "Keep, for every message on this topic, "
                                    "its receive time minus its header stamp (the node's clock; "
                                    "statistics 'latency_ms'); empty = none", read_only=True)
        self.latency_ms: list[float] = []
        if not output:
            raise ValueError("parameter 'output' of node 'bag_recorder' must name the bag to write")
        self.topics = list(topics) if topics else list(DEFAULT_TOPICS)
        unknown = [t for t in self.topics if t not in contract.BY_NAME]
        if unknown:
            raise ValueError(f"parameter 'topics': {unknown} not in the golf_msgs_py contract")
        self.writer = BagWriter(output, storage).open()
        self.counts: dict[str, int] = {t: 0 for t in self.topics}
        self.last_ns: dict[str, int] = {}
        self._last_header_ns = 0
        self._t0 = time.monotonic()
        self._last_msg_t = 0.0
        self._first_msg_t: float | None = None
        self._cpu_first = 0.0
        self._last_progress = 0.0
        self._shown = -1
        self.done: Future = Future()
        self.exit_code = 0
        missing = [t for t in self.expect_topics if t not in self.topics]
        if missing:
            raise ValueError(f"parameter 'expect_topics': {missing} are not recorded (topics)")
        self.drain_s: float = d(self, "drain", 0.3, "Once expect_count is reached, keep recording "
                                "until no message arrived for this many seconds",
                                float_range=(0.0, 60.0, 0.0), read_only=True)
        self.end_idle_s: float = d(self, "end_idle", 5.0, "After the player's end-of-stream marker, "
                                   "finish once no message arrived for this many seconds (frames "
                                   "still missing then are lost; 0 = wait for idle_timeout)",
                                   float_range=(0.0, 1e6, 0.0), read_only=True)
        self.finish_reason = ""
        self._met_at: float | None = None
        self._end_ns: int | None = None  # last image stamp of the player's end-of-stream marker, ns
        if self.idle_timeout > 0 or self.progress or self.expect_count:
            self.create_timer(0.05, self._tick)
        for name in self.topics:
            row = contract.BY_NAME[name]
            qos = qos_for(row, offline=self.offline)
            if row.qos is not QosProfile.SENSOR or self.offline:
                qos = QoSProfile(history=qos.history, depth=max(qos.depth, depth),
                                 reliability=qos.reliability, durability=qos.durability)
            self.create_subscription(msg_class(row.msgtype), name,
                                     self._callback(name, row.msgtype, _has_header(row.msgtype)),
                                     qos, raw=True)

    def _callback(self, topic: str, msgtype: str, has_header: bool) -> Any:
        def cb(data: bytes) -> None:
            if self.stamp_source == "header" and has_header:
                stamp = cdr_header_stamp(data) or 0
                self._last_header_ns = max(self._last_header_ns, stamp)
            elif self.stamp_source == "header":
                stamp = self._last_header_ns
            else:
                stamp = self.get_clock().now().nanoseconds
            if topic == self.latency_topic and has_header:
                self.latency_ms.append((self.get_clock().now().nanoseconds - (cdr_header_stamp(data) or 0))
                                       / 1e6)
            self.writer.write_raw(topic, msgtype, data, stamp)
            self.counts[topic] += 1
            self.last_ns[topic] = stamp
            self._last_msg_t = time.monotonic()
            if self._first_msg_t is None:
                self._first_msg_t = self._last_msg_t
                self._cpu_first = time.process_time()
            if topic == contract.DIAGNOSTICS.name and self.expect_count and self._end_ns is None:
                self._end_ns = end_of_stream_stamp(data)
            if self.expect_count and self._met_at is None and all(
                    self._complete(t) for t in self.expect_topics):
                self._met_at = self._last_msg_t  # now drain what is still in flight
        return cb

    def _complete(self, topic: str) -> bool:
        """Every message of ``topic`` is in: expect_count of them, or (after the end-of-stream marker)
        one stamped at or after the last image."""
        if self.counts[topic] >= self.expect_count:
            return True
        return self._end_ns is not None and self.last_ns.get(topic, -1) >= self._end_ns

    def frames_done(self) -> int:
        """Smallest message count over expect_topics (frames fully recorded)."""
        return min((self.counts[t] for t in self.expect_topics), default=self.total)

    def _tick(self) -> None:
        now = time.monotonic()
        if self._met_at is not None and not self.done.done() and \
                now - self._last_msg_t >= self.drain_s:
            self._finish("complete")
            return
        if (self._end_ns is not None and self.end_idle_s > 0 and not self.done.done()
                and now - self._last_msg_t > self.end_idle_s):
            self.get_logger().warning(f"stream ended and no message for {self.end_idle_s:.1f} s; "
                                      f"finishing with {self.frames_done()}/{self.expect_count} frames")
            self._finish("end_idle")
            return
        if self.progress and now - self._last_progress >= 0.5 and self.frames_done() != self._shown:
            self._last_progress = now
            self._print_progress(now)
        if (self.idle_timeout > 0 and self._last_msg_t > 0 and not self.done.done()
                and now - self._last_msg_t > self.idle_timeout):
            self.get_logger().warning(f"no message for {self.idle_timeout:.1f} s; finishing with "
                                      f"{self.frames_done()}/{self.expect_count} frames")
            self._finish("idle_timeout")

    def _print_progress(self, now: float, end: str = "") -> None:
        n = self._shown = self.frames_done()
        of = f"/{self.expect_count}" if self.expect_count else ""
        rate = n / max(now - self._t0, 1e-9)
        sys.stderr.write(f"\r[bag_recorder] {n}{of} frames  {rate:6.1f} frames/s{end}")
        sys.stderr.flush()

    def _finish(self, reason: str) -> None:
        self.finish_reason = reason
        if self.progress:
            self._print_progress(time.monotonic(), end="\n")
        stats = self.stats()
        if self.stats_file:
            Path(self.stats_file).write_text(json.dumps(stats, indent=1) + "\n")
        self.done.set_result(stats)

    def stats(self) -> dict[str, Any]:
        """Counts, the first / last receive times (time.monotonic(), comparable across processes
        on one machine) and why the recording finished: "complete" (every expected message, or every
        topic past the last image), "end_idle", "idle_timeout" ("" while it runs)."""
        return {"counts": dict(self.counts), "first_message": self._first_msg_t,
                "last_message": self._last_msg_t or None, "finish": self.finish_reason,
                "latency_ms": list(self.latency_ms),
                "cpu_s": time.process_time() - self._cpu_first if self._first_msg_t is not None else 0.0}

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def close(self) -> None:
        """Finish the bag (idempotent); called by destroy_node."""
        self.writer.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(BagRecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
