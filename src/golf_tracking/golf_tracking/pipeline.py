"""Run the node graph on a bag: bag_player -> golf_tracking.graph's nodes -> bag_recorder, over real ROS
topics.

In one process by default (all nodes on one executor with a private Context and automatic discovery
OFF, so concurrent runs on the same machine cannot hear each other), or one process per node with
``processes=True`` (real parallelism; an isolated domain with localhost-only discovery).

Offline runs are lossless: the player publishes images with reliable, transient-local QoS and paces
itself on every graph node's per-frame topic (never more than ``max_lead`` images ahead), and the
recorder reports done only once each per-frame topic has one message per input image. Bag timestamps
in the result are header stamps, so the same input gives the same result.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from golf_msgs_py import contract
from golf_tracking.bagio import BagError, BagReader
from golf_tracking.graph import (
    GRAPH_NODES,
    PLAYER,
    RECORDER,
    GraphNode,
    max_lead,
    node_parameters,
    pace_topics,
)
from golf_tracking.nodes.bag_player import BagPlayerNode
from golf_tracking.nodes.bag_recorder import BagRecorderNode
from golf_tracking.nodes.base import EXECUTORS, make_executor

RESULT_DIR = "result"
# Inputs that the result bag does not copy (the input bag has them); camera_info is small and kept.
NOT_RECORDED = {contract.IMAGE.name, contract.BACKGROUND.name, contract.CLOCK.name}


class PipelineError(RuntimeError):
    """The graph did not deliver every frame (names the topics and counts). ``result_bag`` is the
    partial result, kept, when one was written."""

    def __init__(self, message: str, result_bag: Path | None = None) -> None:
        super().__init__(message)
        self.result_bag = result_bag


@dataclass
class RunResult:
    out_dir: Path
    result_bag: Path
    frames: int
    counts: dict[str, int]
    seconds: float
    mode: str
    pace_timeouts: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def fps(self) -> float:
        """Frames per second over the whole run, start-up and shut-down included."""
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    @property
    def stream_fps(self) -> float:
        """Frames per second from the player's first message to the recorder's last (start-up
        excluded); 0 if unknown."""
        t0, t1 = self.extra.get("first_publish"), self.extra.get("last_message")
        return self.frames / (t1 - t0) if t0 is not None and t1 is not None and t1 > t0 else 0.0


def _recorded_topics(nodes: list[GraphNode], record_images: bool) -> list[str]:
    topics = [t.name for t in contract.ALL_TOPICS
              if t.name not in NOT_RECORDED and not t.name.startswith("/ground_truth/")]
    if record_images or not nodes:
        topics.insert(0, contract.IMAGE.name)
    return topics


def _prepare_out(out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    result = out_dir / RESULT_DIR
    if result.exists():
        # Replace only a bag this tool wrote; anything else is the user's and is kept.
        if not (result / "metadata.yaml").is_file() or any(
                p.suffix not in (".mcap", ".db3", ".yaml") for p in result.iterdir()):
            raise PipelineError(f"{result} exists and is not a result bag; move it away first")
        shutil.rmtree(result)
    return result


def _player_params(bag: Path, pace: list[str], lead: int, wait_subscribers: int,
                   start_offset: float) -> dict[str, Any]:
    with BagReader(bag) as r:
        present = r.topics()
    played = [t.name for t in contract.INPUT_TOPICS if t.name in present]  # never ground truth
    # Node start-up can take tens of seconds on a loaded machine; a node that dies is caught by the
    # pipeline itself, so the player may wait long for its subscribers.
    return {"bag": str(bag), "topics": played, "rate": 0.0, "offline": True, "pace_topics": pace,
            "max_lead": lead, "ack_every": 0 if pace else lead,  # pacing bounds in-flight
            "wait_subscribers": wait_subscribers, "wait_timeout": 120.0,
            "start_offset": start_offset}


def _recorder_params(result: Path, topics: list[str], expect: list[str], frames: int,
                     storage: str, progress: bool, idle_timeout: float) -> dict[str, Any]:
    return {"output": str(result), "storage": storage, "topics": topics, "offline": True,
            "expect_topics": expect, "expect_count": frames, "idle_timeout": idle_timeout,
            "progress": progress}


def _overrides(params: dict[str, Any]) -> list[Parameter]:
    # Empty lists are left out: they equal the defaults, and rclpy cannot type an empty list.
    return [Parameter(k, value=v) for k, v in params.items() if not (isinstance(v, list) and not v)]


def count_frames(bag: Path, start_offset: float = 0.0) -> int:
    with BagReader(bag) as r:
        topics = r.topics()
        if contract.IMAGE.name not in topics:
            raise BagError(f"bag {bag} has no {contract.IMAGE.name} topic (it has: "
                           f"{', '.join(sorted(topics)) or 'none'})")
        if start_offset <= 0:
            return topics[contract.IMAGE.name][1]
        start = r.start_ns + int(start_offset * 1e9)
        return sum(1 for _ in r.messages([contract.IMAGE.name], start_ns=start))


def run_graph(input_bag: str | Path, out_dir: str | Path, processes: bool = False, *,
              nodes: list[GraphNode] | None = None, executor: str = "single",
              storage: str = "mcap", progress: bool = True, record_images: bool = False,
              start_offset: float = 0.0, timeout_s: float = 600.0, idle_timeout_s: float = 20.0,
              domain_id: int | None = None) -> RunResult:
    """Replay ``input_bag`` through the graph and record ``out_dir/result``.

    Raises BagError for a bad input bag and PipelineError if frames were lost (nothing arrived for
    ``idle_timeout_s`` while frames were missing) or the run timed out; the partial result bag is kept
    and named in the message.
    """
    input_bag, out_dir = Path(input_bag), Path(out_dir)
    nodes = list(GRAPH_NODES if nodes is None else nodes)
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    frames = count_frames(input_bag, start_offset)
    result = _prepare_out(out_dir)
    topics = _recorded_topics(nodes, record_images)
    expect = pace_topics(nodes) or [contract.IMAGE.name]
    idle = idle_timeout_s  # s without any message: give up, keep what was recorded
    player = _player_params(input_bag, pace_topics(nodes), max_lead(nodes), 1, start_offset)
    recorder = _recorder_params(result, topics, expect, frames, storage, progress, idle)
    t0 = time.perf_counter()
    if processes:
        counts, extra = _run_processes(nodes, player, recorder, timeout_s, domain_id)
        mode = "processes"
    else:
        # One participant: endpoints match at creation, and the executor delivers in order.
        player["settle"], recorder["drain"] = 0.0, 0.1
        counts, extra = _run_in_process(nodes, player, recorder, executor, timeout_s)
        mode = f"in-process/{executor}"
    seconds = time.perf_counter() - t0
    short = {t: counts.get(t, 0) for t in expect if counts.get(t, 0) < frames}
    if short:
        raise PipelineError(f"lost frames: expected {frames} on {expect}, got {short} "
                            f"(partial result kept in {result})", result)
    return RunResult(out_dir, result, frames, counts, seconds, mode,
                     int(extra.get("pace_timeouts", 0)), extra)


def _run_in_process(nodes: list[GraphNode], player_p: dict[str, Any], rec_p: dict[str, Any],
                    executor: str, timeout_s: float) -> tuple[dict[str, int], dict[str, Any]]:
    ctx = Context()
    saved = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "OFF"  # read by rcl at init: this context only
    try:
        # No rclpy signal handlers: Ctrl-C raises KeyboardInterrupt between spins, and the nodes are
        # destroyed (flushing what they hold, closing the bag) while the context is still valid.
        rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    finally:
        if saved is None:
            os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        else:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = saved
    built: list[Any] = []
    ex = None
    try:
        rec = BagRecorderNode(context=ctx, parameter_overrides=_overrides(rec_p))
        built.append(rec)
        for row in nodes:
            cls = getattr(importlib.import_module(row.module), row.cls)
            built.append(cls(context=ctx, parameter_overrides=_overrides(node_parameters(row, True))))
        player = BagPlayerNode(context=ctx, parameter_overrides=_overrides(player_p))
        built.append(player)
        ex = make_executor(ctx, executor)
        for n in built:
            ex.add_node(n)
        deadline = time.monotonic() + timeout_s
        while not rec.done.done() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
            if player.done.done() and rec.idle_timeout == 0:
                break
        stats = player.done.result() if player.done.done() else player.stats()
        return dict(rec.counts), {"pace_timeouts": stats["pace_timeouts"], "player": stats,
                                  "first_publish": stats["first_publish"],
                                  "last_message": rec.stats()["last_message"]}
    finally:
        if ex is not None:
            ex.shutdown()
        for n in reversed(built):  # the recorder last: it closes the bag
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _ros_args(params: dict[str, Any]) -> list[str]:
    out = ["--ros-args"]
    for k, v in params.items():
        if isinstance(v, list) and not v:
            continue
        if isinstance(v, bool):
            val = "true" if v else "false"
        elif isinstance(v, list):
            val = "[" + ",".join(f"'{x}'" for x in v) + "]"
        else:
            val = str(v)
        out += ["-p", f"{k}:={val}"]
    return out


def _node_cmd(module: str, params: dict[str, Any]) -> list[str]:
    code = f"import sys; from {module} import main; sys.exit(main())"
    return [sys.executable, "-c", code, *_ros_args(params)]


def _run_processes(nodes: list[GraphNode], player_p: dict[str, Any], rec_p: dict[str, Any],
                   timeout_s: float, domain_id: int | None) -> tuple[dict[str, int], dict[str, Any]]:
    env = dict(os.environ)
    if domain_id is None:
        domain_id = int(env.get("ROS_DOMAIN_ID", 70 + os.getpid() % 30))  # clear of 0..69
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("PYTHONUNBUFFERED", "1")
    procs: dict[str, subprocess.Popen[bytes]] = {}
    stats_dir = Path(tempfile.mkdtemp(prefix="golf-swing-stats-"))
    player_p = dict(player_p, stats_file=str(stats_dir / "player.json"))
    rec_p = dict(rec_p, stats_file=str(stats_dir / "recorder.json"))

    def start(name: str, module: str, params: dict[str, Any]) -> subprocess.Popen[bytes]:
        procs[name] = subprocess.Popen(_node_cmd(module, params), env=env)
        return procs[name]

    try:
        rec = start(RECORDER, f"golf_tracking.nodes.{RECORDER}", rec_p)
        for row in nodes:
            start(row.cls, row.module, node_parameters(row, True))
        player = start(PLAYER, f"golf_tracking.nodes.{PLAYER}", player_p)
        deadline = time.monotonic() + timeout_s
        while rec.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            dead = {n: p.returncode for n, p in procs.items() if p.poll() not in (None, 0)}
            if dead:
                raise PipelineError(f"node process failed (exit codes {dead}); partial result in "
                                    f"{rec_p['output']}")
        if rec.poll() is None:
            raise PipelineError(f"recorder did not finish within {timeout_s:.0f} s "
                                f"(partial result in {rec_p['output']})")
        player.wait(timeout=10)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    with BagReader(rec_p["output"]) as r:
        counts = {t: c for t, (_, c) in r.topics().items()}
    extra: dict[str, Any] = {"returncodes": {n: p.returncode for n, p in procs.items()},
                             "domain_id": domain_id}
    try:
        pstats = json.loads((stats_dir / "player.json").read_text())
        rstats = json.loads((stats_dir / "recorder.json").read_text())
        extra.update(pace_timeouts=pstats["pace_timeouts"], player=pstats,
                     first_publish=pstats["first_publish"], last_message=rstats["last_message"])
    except (OSError, ValueError, KeyError):
        pass  # a node that died leaves no statistics; the counts above still tell what arrived
    finally:
        shutil.rmtree(stats_dir, ignore_errors=True)
    return counts, extra
