"""bag_player: replay a rosbag2 bag onto ROS topics (rosbags reader -> rclpy publishers).

Messages are published as the stored CDR bytes, so header stamps and payloads arrive untouched, with
each topic's contract QoS. The first message of every latched topic (camera info, background plate)
goes out before anything else. The node finishes by itself: ``done`` (an rclpy Future) completes with
the playback statistics once the bag is exhausted (never with ``loop``), after an end-of-stream
marker on /diagnostics (status name ``contract.END_OF_STREAM``, values ``images`` and
``last_image_stamp_ns``).

Pacing (lossless offline runs): with ``pace_topics`` set, image k (k-th message on ``pace_on``) is
published only once every pace topic has delivered a message stamped at or after the header stamp of
image k - ``max_lead``; each graph node publishes exactly one message per image on its per-frame topic,
so the player never runs more than ``max_lead`` images ahead of the slowest node. A pace wait longer
than ``pace_timeout`` seconds is logged and skipped (counted in ``pace_timeouts``); with ``pace_abort``
set, a graph silent that long while an image is due makes the player give up (exit code 1, the stalled
topics named in the statistics' ``failure``).

Parameters: bag (path, read-only), rate (x real time; 0 = as fast as pacing allows), topics (filter,
empty = all), loop, repeat (passes over the bag), start_offset (s), publish_clock, pace_topics,
pace_on, max_lead, pace_timeout, offline (reliable image QoS), restamp (live camera: each image
stamped with the time it is due), wait_subscribers / wait_timeout (start once the paced topic has that
many subscribers and every pace topic a publisher, and the endpoints on the contract topics have not
changed for ``settle`` s), ack_every (after every n images, wait until every subscriber acknowledged
them: flow control when nothing paces the player). Before reporting done the player waits until every
reliable message has been acknowledged, so a recorder in another process
receives all of them.
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from golf_msgs_py import contract
from golf_msgs_py.contract import QosProfile
from golf_msgs_py.convert import diagnostics_msg, ns_to_stamp
from golf_msgs_py.qos import profile, qos_for
from golf_msgs_py.typestore import msg_class
from golf_tracking.bagio import BagReader, cdr_header_stamp
from golf_tracking.nodes.base import STRING_ARRAY, GolfNode, declare_param, run_node

Record = tuple[str, str, int, bytes]
ACK_TIMEOUT_S = 10.0


def with_header_stamp(data: bytes, stamp_ns: int) -> bytes:
    """A copy of the CDR message ``data`` (first field std_msgs/Header) with its header stamp set to
    ``stamp_ns`` (ns), written in place of the stored one (4-byte encapsulation, then int32 sec, uint32
    nanosec, in the encapsulation's byte order)."""
    if len(data) < 12:
        raise ValueError(f"a CDR message with a header has at least 12 bytes, got {len(data)}")
    out = bytearray(data)
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    struct.pack_into("<iI" if out[1] & 1 else ">iI", out, 4, sec, nsec)
    return bytes(out)


def _has_header(msgtype: str) -> bool:
    cls = msg_class(msgtype)
    fields = list(cls.get_fields_and_field_types().items())
    return bool(fields) and fields[0] == ("header", "std_msgs/Header")


def _declare_parameters(node: Node) -> dict[str, Any]:
    """Declare the player's parameters on ``node``; returns their validated values by name."""
    d = declare_param
    return {
        "bag": d(node, "bag", "", "Path of the rosbag2 bag (directory, .mcap or .db3) to play",
                 read_only=True),
        "rate": d(node, "rate", 1.0, "Playback speed, multiple of real time; 0 = as fast as "
                  "pacing allows", float_range=(0.0, 1000.0, 0.0)),
        "topics": d(node, "topics", [], "Topics to play; empty = every topic in the bag",
                    param_type=STRING_ARRAY, read_only=True),
        "loop": d(node, "loop", False, "Start over at the end of the bag (never finishes)"),
        "repeat": d(node, "repeat", 1, "Play the bag this many times, then finish (a longer live "
                    "stream from a short bag; with restamp every pass gets new stamps)",
                    int_range=(1, 1000, 1), read_only=True),
        "start_offset": d(node, "start_offset", 0.0, "Skip this many seconds of the bag",
                          float_range=(0.0, 1e6, 0.0), read_only=True),
        "publish_clock": d(node, "publish_clock", False, "Publish bag time on /clock",
                           read_only=True),
        "pace_topics": d(node, "pace_topics", [], "Per-frame topics the player waits for "
                         "(lossless offline runs); empty = no pacing", param_type=STRING_ARRAY,
                         read_only=True),
        "pace_on": d(node, "pace_on", contract.IMAGE.name, "Topic whose messages are paced",
                     read_only=True),
        "max_lead": d(node, "max_lead", 3, "Images the player may run ahead of the slowest pace "
                      "topic", int_range=(1, 10000, 1)),
        "pace_timeout": d(node, "pace_timeout", 10.0, "Seconds to wait for pace topics before "
                          "going on without them", float_range=(0.01, 3600.0, 0.0)),
        "offline": d(node, "offline", False, "Reliable QoS on the image topic (lossless offline "
                     "runs) instead of sensor-data QoS", read_only=True),
        "wait_subscribers": d(node, "wait_subscribers", 0, "Start only once pace_on has this "
                              "many subscribers (0 = start at once)",
                              int_range=(0, 1000, 1), read_only=True),
        "wait_timeout": d(node, "wait_timeout", 10.0, "Seconds to wait for wait_subscribers",
                          float_range=(0.0, 3600.0, 0.0), read_only=True),
        "settle": d(node, "settle", 0.3, "Seconds to let endpoint matching settle once the "
                    "subscribers are seen (graph discovery runs slightly ahead of it)",
                    float_range=(0.0, 60.0, 0.0), read_only=True),
        "ack_every": d(node, "ack_every", 0, "After every n images wait until all subscribers "
                       "acknowledged them (DDS flow control for unpaced lossless runs; 0 = off)",
                       int_range=(0, 10000, 1), read_only=True),
        "stats_file": d(node, "stats_file", "", "Write the playback statistics (JSON) here "
                        "when done (empty = no file)", read_only=True),
        "pace_abort": d(node, "pace_abort", 0.0, "Give up (exit code 1, stats 'failure') after this "
                        "many seconds in which no pace topic delivered anything while an image was "
                        "due: a graph that stopped answering (0 = never)",
                        float_range=(0.0, 3600.0, 0.0), read_only=True),
        "restamp": d(node, "restamp", False, "Live camera: each image's header stamp becomes the time it "
                     "is due (with rate > 0; else published) on the node's clock, ns, as a camera driver "
                     "stamps exposures, so the graph's latency and frame ages are measured against it",
                     read_only=True),
        "burst": d(node, "burst", 1, "Messages published per executor turn (1 = fair to nodes "
                   "sharing the executor)", int_range=(1, 100000, 1)),
    }


def _endpoints(node: Node) -> tuple[int, ...]:
    """Publishers and subscribers ``node`` sees on every contract topic (a graph signature)."""
    return tuple(n for t in contract.ALL_TOPICS
                 for n in (node.count_publishers(t.name), node.count_subscribers(t.name)))


def _publish_end_of_stream(pub: Any, image_stamps: list[int], logger: Any) -> None:
    """End-of-stream marker on /diagnostics (see contract.END_OF_STREAM): lets nodes flush what they
    hold back without guessing from wall-clock silence. ``image_stamps``: the images played, ns."""
    last = image_stamps[-1] if image_stamps else 0
    pub.publish(diagnostics_msg(last, contract.END_OF_STREAM, 0, "end of stream", {
        "images": len(image_stamps), "last_image_stamp_ns": str(last)}))
    if not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
        logger.warning("end-of-stream marker not acknowledged")


def _wait_acked(pubs: dict[str, Any], logger: Any) -> None:
    """A reliable writer destroyed with unacknowledged samples loses them: wait for the acks."""
    for name, pub in pubs.items():
        if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE and not \
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
            logger.warning(f"{name}: not every message acknowledged after {ACK_TIMEOUT_S:.0f} s")


class PlayClock:
    """When each message of a playback at ``rate`` x real time is due. Bag stamps go on the playback's
    own time line: a later pass over the bag (loop, repeat) continues one message step after the last
    message of the previous pass instead of starting over. Stamps ns, times time.monotonic() s."""

    def __init__(self, rate: float) -> None:
        self.rate = rate  # > 0 for :meth:`due`
        self._t_wall0: float | None = None
        self._t_bag0 = 0
        self._shift_ns = 0  # added to the bag stamps of the current pass
        self._last: int | None = None
        self._step_ns = 0

    def play_time(self, stamp_ns: int) -> int:
        """``stamp_ns`` on the playback's time line (the same stamp again gives the same time)."""
        t = stamp_ns + self._shift_ns
        if self._last is not None and t < self._last:  # a new pass began
            self._shift_ns += self._last - t + max(self._step_ns, 1)
            t = stamp_ns + self._shift_ns
        if self._last is not None and t > self._last:
            self._step_ns = t - self._last
        self._last = t
        return t

    def due(self, stamp_ns: int, now: float) -> tuple[int, float]:
        """(play time of ``stamp_ns``, ns; when it is due, s); the first call starts the clock at ``now``."""
        t = self.play_time(stamp_ns)
        if self._t_wall0 is None:
            self._t_wall0, self._t_bag0 = now, t
        return t, self._t_wall0 + (t - self._t_bag0) / (1e9 * self.rate)


class BagPlayerNode(GolfNode):
    """Publishes a bag's messages; see the module docstring for the parameters."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("bag_player", context=context, parameter_overrides=parameter_overrides,
                         diagnostics_period_s=None)
        p = _declare_parameters(self)
        self.reader = BagReader(p["bag"])
        bag_topics = self.reader.topics()
        self.topics = list(p["topics"]) if p["topics"] else sorted(bag_topics)
        self.reader.check_topics(self.topics)  # UnknownTopicError naming the topic
        self.rate: float = p["rate"]
        self.loop, self.repeat = bool(p["loop"]), int(p["repeat"])
        self.start_ns = self.reader.start_ns + int(p["start_offset"] * 1e9)
        self.pace_on: str = p["pace_on"]
        self.max_lead: int = p["max_lead"]
        self.pace_timeout: float = p["pace_timeout"]
        self.pace_abort: float = p["pace_abort"]
        self.failure = ""
        self._last_pace_msg = time.monotonic()
        self._silent_checks = 0
        self.wait_subscribers: int = p["wait_subscribers"]
        self.wait_timeout: float = p["wait_timeout"]
        self.settle: float = p["settle"]
        self.burst: int = p["burst"]
        self.ack_every: int = p["ack_every"]
        self.stats_file: str = p["stats_file"]
        self._first_pub: float | None = None
        self.ack_timeouts = 0
        self.offline: bool = p["offline"]
        self.restamp: bool = p["restamp"]
        self._stream_cpu0: float | None = None

        self._pubs: dict[str, Any] = {}
        self.latched: list[str] = []
        for name in self.topics:
            msgtype = bag_topics[name][0]
            row = contract.BY_NAME.get(name)
            qos = qos_for(row, offline=self.offline) if row else profile(QosProfile.RESULT)
            if row is not None and row.qos is QosProfile.LATCHED:
                self.latched.append(name)
            self._pubs[name] = self.create_publisher(msg_class(msgtype), name, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name,
                                               qos_for(contract.DIAGNOSTICS))
        self._clock_pub = (self.create_publisher(Clock, contract.CLOCK.name, qos_for(contract.CLOCK))
                           if p["publish_clock"] else None)
        self._last_clock = -1

        self.pace_topics: list[str] = list(p["pace_topics"])
        self.pace_latest: dict[str, int] = {t: -1 for t in self.pace_topics}
        self.pace_counts: dict[str, int] = {t: 0 for t in self.pace_topics}
        for t in self.pace_topics:
            row = contract.BY_NAME.get(t)
            if row is None:
                raise ValueError(f"parameter 'pace_topics': {t!r} is not a contract topic")
            if not _has_header(row.msgtype):
                raise ValueError(f"parameter 'pace_topics': {t} ({row.msgtype}) has no header stamp")
            self.create_subscription(msg_class(row.msgtype), t, self._pace_cb(t), qos_for(row),
                                     raw=True)

        self.image_stamps: list[int] = []
        self.published: dict[str, int] = {t: 0 for t in self.topics}
        self.pace_timeouts = 0
        self.done: Future = Future()
        self.exit_code = 0
        self._stream = self._records()
        self._pending: Record | None = None
        self._wait_since: float | None = None
        self._play_clock = PlayClock(self.rate)
        self._late_s = 0.0  # how late the message now published is on its due time (the exposure), s
        self._started_at = time.monotonic()
        self._ready = self.wait_subscribers == 0
        self._seen_ready: float | None = None
        self._seen_graph: tuple[int, ...] = ()
        # Two one-shot timers instead of a guard condition (EventsExecutor has none): ``_kick`` runs
        # the next step on the executor's next turn, ``_timer`` polls while waiting on time or pace.
        self._kick = self.create_timer(0.0, self._on_kick, autostart=False)
        self._timer = self.create_timer(0.002, self._on_timer, autostart=False)
        self._kick.reset()

    # --- stream ------------------------------------------------------------------------------------

    def _records(self) -> Iterator[Record]:
        first_latched: set[str] = set()
        for name in self.latched:
            for rec in self.reader.messages([name], start_ns=self.start_ns):
                first_latched.add(name)
                yield rec
                break
        passes = 0
        while True:
            passes += 1
            skip = set(first_latched)
            for rec in self.reader.messages(self.topics, start_ns=self.start_ns):
                if rec[0] in skip:  # already sent up front
                    skip.discard(rec[0])
                    continue
                yield rec
            if not self.loop and passes >= self.repeat:
                return
            first_latched = set()

    # --- pacing ------------------------------------------------------------------------------------

    def _pace_cb(self, topic: str) -> Any:
        def cb(data: bytes) -> None:
            stamp = cdr_header_stamp(data)
            if stamp is not None and stamp > self.pace_latest[topic]:
                self.pace_latest[topic] = stamp
            self.pace_counts[topic] += 1
            self._last_pace_msg = time.monotonic()
            self._silent_checks = 0
            if self._wait_since is not None:
                self._kick.reset()
        return cb

    def _pace_ok(self) -> bool:
        k = len(self.image_stamps)
        if not self.pace_topics or k < self.max_lead:
            return True
        need = self.image_stamps[k - self.max_lead]
        return all(v >= need for v in self.pace_latest.values())

    def _subscribers_ok(self) -> bool:
        now = time.monotonic()
        waited = [t for t in self.topics if t == self.pace_on]  # latched topics need no wait
        if all(self.count_subscribers(t) >= self.wait_subscribers for t in waited) and all(
                self.count_publishers(t) >= 1 for t in self.pace_topics):
            # Settled = the endpoints seen on the contract topics did not change for ``settle`` s: the
            # nodes' own endpoints (volatile results between them) have had that long to match too.
            graph = _endpoints(self) if self.settle > 0 else ()
            if self._seen_ready is None or graph != self._seen_graph:
                self._seen_ready, self._seen_graph = now, graph
            return now - self._seen_ready >= self.settle
        if now - self._started_at > self.wait_timeout:
            missing = [t for t in waited if self.count_subscribers(t) < self.wait_subscribers]
            self.get_logger().warning(f"starting without {self.wait_subscribers} subscriber(s) on "
                                      f"{missing} after {self.wait_timeout:.1f} s")
            return True
        return False

    # --- main loop ---------------------------------------------------------------------------------

    def _on_timer(self) -> None:
        self._timer.cancel()
        self._step()

    def _on_kick(self) -> None:
        self._kick.cancel()
        self._step()

    def _wait(self) -> None:
        if self._timer.is_canceled():
            self._timer.reset()

    def _step(self) -> None:
        if self.done.done():
            return
        if not self._ready:
            if not self._subscribers_ok():
                return self._wait()
            self._ready = True
        budget = self.burst
        while budget > 0:
            if self._pending is None:
                self._pending = next(self._stream, None)
                if self._pending is None:
                    return self._finish()
            topic, _, stamp, data = self._pending
            now = time.monotonic()
            if topic == self.pace_on and not self._pace_ok():
                if self._wait_since is None:
                    self._wait_since = now
                silent = now - max(self._wait_since, self._last_pace_msg)
                if self.pace_abort > 0 and silent >= self.pace_abort:
                    # Two checks in a row: a message already queued behind this timer gets its turn.
                    self._silent_checks += 1
                    if self._silent_checks >= 2:
                        return self._give_up()
                if now - self._wait_since < self.pace_timeout:
                    return self._wait()
                self.pace_timeouts += 1
                self.get_logger().warning(
                    f"pace topics silent for {self.pace_timeout:.1f} s at image "
                    f"{len(self.image_stamps)}; going on ({self.pace_latest})")
            self._wait_since = None
            if self.rate > 0 and topic not in self.latched:
                stamp, due = self._play_clock.due(stamp, now)
                if now < due:
                    return self._wait()
                self._late_s = now - due
            self._publish(topic, stamp, data)
            self._pending = None
            budget -= 1
        self._kick.reset()  # yield to the other callbacks on this executor, then continue

    def _publish(self, topic: str, stamp: int, data: bytes) -> None:
        if self._first_pub is None:
            self._first_pub = time.monotonic()
            self._stream_cpu0 = time.process_time()
        if self.restamp and topic == self.pace_on:
            data = with_header_stamp(data, self.now_ns() - int(self._late_s * 1e9))  # its due time
            self._late_s = 0.0
        if self._clock_pub is not None and stamp > self._last_clock:
            self._clock_pub.publish(Clock(clock=ns_to_stamp(stamp)))
            self._last_clock = stamp
        self._pubs[topic].publish(data)
        self.published[topic] += 1
        if topic == self.pace_on:
            hs = cdr_header_stamp(data)
            self.image_stamps.append(hs if hs is not None else stamp)
            if self.ack_every and len(self.image_stamps) % self.ack_every == 0 and \
                    not self._pubs[topic].wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
                self.ack_timeouts += 1
                self.get_logger().warning(f"{topic}: images not acknowledged within "
                                          f"{ACK_TIMEOUT_S:.0f} s")

    def _give_up(self) -> None:
        """The graph stopped answering: name the per-frame topics that are behind and finish."""
        need = self.image_stamps[len(self.image_stamps) - self.max_lead]
        behind = [t for t, v in self.pace_latest.items() if v < need]
        self.failure = (f"the graph stopped answering: nothing on {', '.join(behind)} for "
                        f"{self.pace_abort:.0f} s at image {len(self.image_stamps)} (the node publishing "
                        "it stalled or died; see its log)")
        self.get_logger().error(self.failure)
        self.exit_code = 1
        self._finish()

    def _finish(self) -> None:
        self._timer.cancel()
        self._kick.cancel()
        _wait_acked(self._pubs, self.get_logger())
        _publish_end_of_stream(self._diag_pub, self.image_stamps, self.get_logger())
        stats = self.stats()
        if self.stats_file:
            Path(self.stats_file).write_text(json.dumps(stats, indent=1) + "\n")
        self.done.set_result(stats)

    def stats(self) -> dict[str, Any]:
        """Counts, timeouts, seconds since construction and ``first_publish`` (time.monotonic())."""
        return {"published": dict(self.published), "images": len(self.image_stamps),
                "pace_timeouts": self.pace_timeouts, "ack_timeouts": self.ack_timeouts,
                "failure": self.failure,
                "seconds": time.monotonic() - self._started_at, "first_publish": self._first_pub,
                "stream_cpu_s": time.process_time() - (self._stream_cpu0 or time.process_time())}

    def destroy_node(self) -> None:
        self.reader.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(BagPlayerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
