"""Run the node graph on a bag: bag_player -> golf_tracking.graph's nodes -> bag_recorder, over real ROS
topics.

In one process by default (all nodes on one executor with a private Context and automatic discovery
OFF, so concurrent runs on the same machine cannot hear each other), or one process per node with
``processes=True`` (real parallelism; an isolated domain with localhost-only discovery).

Offline runs are lossless: the player publishes images with reliable, transient-local QoS and paces
itself on every graph node's per-frame topic (never more than ``max_lead`` images ahead), and the
recorder reports done only once each per-frame topic has one message per input image. Bag timestamps
in the result are header stamps, so the same input gives the same result.

Faults (docs/RELIABILITY.md): the input is checked first (:mod:`golf_tracking.inputcheck`: rejected,
frames to skip, or repaired into a sorted copy). The result is recorded into a staging directory inside
``out_dir`` and moved to ``out_dir/result`` only when the run succeeded; a failed or interrupted run
(SIGINT / SIGTERM, a node that exits, lost frames) keeps what it recorded -- as ``out_dir/result`` when
there was none, else as ``out_dir/result.partial`` beside the good result -- and raises
:class:`PipelineError` naming the cause. A staging directory left by a killed run is removed, with a
warning, by the next run into the same directory. With ``processes=True`` every node process dies with
its parent (PR_SET_PDEATHSIG) and any node exit ends the run.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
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
from golf_tracking.inputcheck import InputReport, check_input, write_repaired
from golf_tracking.nodes.bag_player import BagPlayerNode
from golf_tracking.nodes.bag_recorder import BagRecorderNode
from golf_tracking.nodes.base import EXECUTORS, make_executor

RESULT_DIR = "result"
PARTIAL_DIR = "result.partial"
STAGING_PREFIX = ".golf-swing-run-"
#: Seconds of silence on every per-frame topic, with a frame due, after which the player gives up.
PACE_ABORT_S = 30.0
#: Seconds the graph's endpoints must stay unchanged before the player starts (--processes): the
#: nodes' volatile result topics match among themselves meanwhile, so no early output is lost.
PROCESS_SETTLE_S = 1.5
# Inputs that the result bag does not copy (the input bag has them); camera_info is small and kept.
NOT_RECORDED = {contract.IMAGE.name, contract.BACKGROUND.name, contract.CLOCK.name}


class PipelineError(RuntimeError):
    """The run failed or was interrupted; the message names the cause. ``result_bag`` is the partial
    result, kept, when one was written; ``interrupted``: stopped by SIGINT / SIGTERM; ``input_report``:
    what the input check found."""

    def __init__(self, message: str, result_bag: Path | None = None, *, interrupted: bool = False,
                 input_report: InputReport | None = None) -> None:
        super().__init__(message)
        self.result_bag = result_bag
        self.interrupted = interrupted
        self.input_report = input_report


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
    input_report: InputReport | None = None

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


def _ours(bag: Path) -> bool:
    """True if ``bag`` is a result bag this tool wrote (finished, or left unfinished by a kill)."""
    return bag.is_dir() and all(p.suffix in (".mcap", ".db3", ".yaml") for p in bag.iterdir())


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _prepare_out(out_dir: Path) -> Path:
    """Check that ``out_dir`` can take a result, clear what killed runs left there, and return a new
    staging directory inside it."""
    if out_dir.exists() and not out_dir.is_dir():
        raise PipelineError(f"--out {out_dir} is a file, not a directory")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PipelineError(f"cannot create the output directory {out_dir}: {exc.strerror}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise PipelineError(f"the output directory {out_dir} is not writable")
    for p in (out_dir / RESULT_DIR, out_dir / PARTIAL_DIR):
        # Replace only a bag this tool wrote; anything else is the user's and is kept.
        if p.exists() and not _ours(p):
            raise PipelineError(f"{p} exists and is not a result bag; move it away first")
    result = out_dir / RESULT_DIR
    if result.exists() and not (result / "metadata.yaml").is_file():
        print(f"golf-swing: warning: {result} is an unfinished result of a killed run (no metadata.yaml, "
              "unreadable); it is replaced by this run's", file=sys.stderr)
    for old in out_dir.glob(STAGING_PREFIX + "*"):
        pid = old.name[len(STAGING_PREFIX):]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            print(f"golf-swing: warning: removing {old}, left unfinished by a run that was killed",
                  file=sys.stderr)
            shutil.rmtree(old, ignore_errors=True)
    staging = out_dir / f"{STAGING_PREFIX}{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    return staging


def _install(staging: Path, out_dir: Path, success: bool) -> Path | None:
    """Move the staged result into place: on success it replaces ``out_dir/result``; a failed run's
    becomes ``out_dir/result`` if there is none, else ``out_dir/result.partial``. Returns the
    installed bag (None if nothing was recorded)."""
    staged = staging / RESULT_DIR
    target = out_dir / RESULT_DIR
    if not (staged / "metadata.yaml").is_file():
        shutil.rmtree(staging, ignore_errors=True)
        return None
    if not success and target.exists() and (target / "metadata.yaml").is_file():
        target = out_dir / PARTIAL_DIR
    if target.exists():
        old = staging / "replaced"
        target.rename(old)
    staged.rename(target)
    shutil.rmtree(staging, ignore_errors=True)
    if success:
        shutil.rmtree(out_dir / PARTIAL_DIR, ignore_errors=True)
    return target


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT / SIGTERM ignored while a failed run's result is put in place (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in saved.items():
            signal.signal(sig, h)


def _needs(nodes: list[GraphNode], cls: str) -> bool:
    return any(row.cls == cls for row in nodes)


def _needs_plate(nodes: list[GraphNode]) -> bool:
    """Whether the foreground node must have a plate: only when told to use it (``mode`` plate or fused);
    its default (auto) falls back to the learned person segmentation without one."""
    return any(row.cls == "ForegroundMaskingNode" and dict(row.params).get("mode") in ("plate", "fused")
               for row in nodes)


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
            "start_offset": start_offset, "pace_abort": PACE_ABORT_S if pace else 0.0}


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


def with_choice(nodes: list[GraphNode] | None, handedness: str = "auto", stroke: str = "auto"
                ) -> list[GraphNode]:
    """The graph rows (default GRAPH_NODES) with the golfer's handedness ('auto' | 'right' | 'left') and
    stroke ('auto' | 'swing' | 'putt') given to the nodes that take them: the club tracker's phase rules
    (``stroke``) and the motion optimizer's model (``handedness``, ``stroke``). With neither 'auto' the
    optimizer fits from the first frame, so its row holds no frames back (``delay_frames`` 0)."""
    if handedness not in ("auto", "right", "left"):
        raise ValueError(f"handedness must be auto, right or left, got {handedness!r}")
    if stroke not in ("auto", "swing", "putt"):
        raise ValueError(f"stroke must be auto, swing or putt, got {stroke!r}")
    fixed = "auto" not in (handedness, stroke)
    rows = []
    for r in GRAPH_NODES if nodes is None else nodes:
        if r.executable == "club_tracker":
            r = GraphNode(r.module, r.cls, r.per_frame_topic, r.delay_frames,
                          r.params + (("stroke", stroke),), r.offline)
        elif r.executable == "motion_optimizer":
            r = GraphNode(r.module, r.cls, r.per_frame_topic, 0 if fixed else r.delay_frames,
                          r.params + (("handedness", handedness), ("stroke", stroke)), r.offline)
        rows.append(r)
    return rows


def run_graph(input_bag: str | Path, out_dir: str | Path, processes: bool = False, *,
              nodes: list[GraphNode] | None = None, executor: str = "single",
              storage: str = "mcap", progress: bool = True, record_images: bool = False,
              start_offset: float = 0.0, timeout_s: float = 600.0, idle_timeout_s: float = 20.0,
              domain_id: int | None = None) -> RunResult:
    """Replay ``input_bag`` through the graph and record ``out_dir/result``.

    Raises BagError for a bad input bag (:class:`~golf_tracking.inputcheck.InputError` for one the graph
    cannot run on) and PipelineError if the run failed: frames lost (nothing arrived for
    ``idle_timeout_s`` while frames were missing), a node process exited, the player gave up on a
    silent graph, the run timed out or was interrupted; the partial result bag is kept and named.
    """
    input_bag, out_dir = Path(input_bag), Path(out_dir)
    nodes = list(GRAPH_NODES if nodes is None else nodes)
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    report = check_input(input_bag, start_offset=start_offset,
                         need_plate=_needs_plate(nodes),
                         need_camera_info=_needs(nodes, "MotionOptimizerNode"))
    for line in report.warnings():
        print(f"golf-swing: warning: {line}", file=sys.stderr)
    staging = _prepare_out(out_dir)
    try:
        if report.needs_repair:
            input_bag = write_repaired(input_bag, staging / "input", report, start_offset)
            start_offset = 0.0
        return _run_staged(input_bag, out_dir, staging, processes, nodes, executor, storage, progress,
                           record_images, start_offset, timeout_s, idle_timeout_s, domain_id, report)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _run_staged(input_bag: Path, out_dir: Path, staging: Path, processes: bool, nodes: list[GraphNode],
                executor: str, storage: str, progress: bool, record_images: bool, start_offset: float,
                timeout_s: float, idle_timeout_s: float, domain_id: int | None,
                report: InputReport) -> RunResult:
    frames = report.frames
    staged = staging / RESULT_DIR
    topics = _recorded_topics(nodes, record_images)
    expect = pace_topics(nodes) or [contract.IMAGE.name]
    idle = idle_timeout_s  # s without any message: give up, keep what was recorded
    # Every node that takes ``offline`` subscribes to the images (lossless QoS), as does a recorder
    # that copies them: the player starts once all of them are there.
    image_subscribers = max(1, sum(row.offline for row in nodes) + int(record_images or not nodes))
    player = _player_params(input_bag, pace_topics(nodes), max_lead(nodes), image_subscribers,
                            start_offset)
    recorder = _recorder_params(staged, topics, expect, frames, storage, progress, idle)
    t0 = time.perf_counter()
    failure, interrupted = "", False
    counts: dict[str, int] = {}
    extra: dict[str, Any] = {}
    try:
        if processes:
            player["settle"] = PROCESS_SETTLE_S
            counts, extra = _run_processes(nodes, player, recorder, timeout_s, domain_id)
            mode = "processes"
        else:
            # One participant: endpoints match at creation, and the executor delivers in order.
            player["settle"], recorder["drain"] = 0.0, 0.1
            counts, extra = _run_in_process(nodes, player, recorder, executor, timeout_s)
            mode = f"in-process/{executor}"
    except KeyboardInterrupt:
        failure, interrupted = "interrupted", True
    except (PipelineError, BagError) as exc:  # BagError: the input went bad while playing
        failure = str(exc)
    seconds = time.perf_counter() - t0
    with _signals_deferred():
        if failure:
            counts = _bag_counts(staged)
        given_up = str(extra.get("player", {}).get("failure", ""))
        short = {t: counts.get(t, 0) for t in expect if counts.get(t, 0) < frames}
        if not failure and (short or given_up):
            failure = (f"lost frames: expected {frames} on {expect}, got {short}" if short else "") + \
                (f"{'; ' if short else ''}{given_up}" if given_up else "")
        installed = _install(staging, out_dir, success=not failure)
    if failure:
        done = min((counts.get(t, 0) for t in expect), default=0)
        where = f" (partial result kept in {installed})" if installed is not None else " (nothing recorded)"
        if interrupted:
            failure = f"interrupted after {done} of {frames} frames"
        raise PipelineError(failure + where, installed, interrupted=interrupted, input_report=report)
    assert installed is not None
    return RunResult(out_dir, installed, frames, counts, seconds, mode,
                     int(extra.get("pace_timeouts", 0)), extra, report)


def _bag_counts(bag: Path) -> dict[str, int]:
    """Messages per topic of a (partial) result bag; {} if it cannot be read."""
    try:
        with BagReader(bag) as r:
            return {t: c for t, (_, c) in r.topics().items()}
    except BagError:
        return {}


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
            if player.done.done() and (rec.idle_timeout == 0 or player.exit_code):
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
            continue  # an empty list has no type on the command line: keep the default
        if isinstance(v, bool):
            val = "true" if v else "false"
        elif isinstance(v, list):
            val = "[" + ",".join(f"'{x}'" for x in v) + "]"
        else:
            val = str(v)
        out += ["-p", f"{k}:={val}"]
    return out


def node_command(module: str, params: dict[str, Any]) -> list[str]:
    """The command line running one node module's ``main`` with ROS parameters ``params`` (what
    ``--processes`` starts for each node)."""
    code = f"import sys; from {module} import main; sys.exit(main())"
    return [sys.executable, "-c", code, *_ros_args(params)]


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In a node process before exec: SIGTERM when the parent dies (Linux), so no node outlives a
    killed ``golf-swing``."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the parent's finally still terminates the nodes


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
        procs[name] = subprocess.Popen(node_command(module, params), env=env, preexec_fn=_die_with_parent)
        return procs[name]

    try:
        rec = start(RECORDER, f"golf_tracking.nodes.{RECORDER}", rec_p)
        for row in nodes:
            start(row.cls, row.module, node_parameters(row, True))
        player = start(PLAYER, f"golf_tracking.nodes.{PLAYER}", player_p)
        deadline = time.monotonic() + timeout_s
        while rec.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            # Any exit but the player's clean end is a failure, a clean one included: the node's
            # frames will not come.
            dead = {n: p.returncode for n, p in procs.items() if n != RECORDER and p.poll() is not None
                    and not (n == PLAYER and p.returncode == 0)}
            if dead:
                names = ", ".join(f"{n} (exit code {c})" for n, c in dead.items())
                raise PipelineError(f"node process exited before the run was complete: {names}")
        if rec.poll() is None:
            raise PipelineError(f"recorder did not finish within {timeout_s:.0f} s")
        if rec.returncode != 0:
            raise PipelineError(f"node process {RECORDER} failed (exit code {rec.returncode})")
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
    counts = _bag_counts(Path(rec_p["output"]))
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
