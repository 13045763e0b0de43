"""Whole-graph benchmark: the full node graph on a 640x480 bag, one process vs one process per node,
and live replay at camera rate, side by side in one run.

A swing is rendered to a bag (default CMU 64_08 face-on, 640x480, 30 fps, seed 11) unless ``--bag``
names one. Each mode runs ``golf-swing track``'s graph (``pipeline.run_graph``) on it, modes interleaved
``--repeat`` times so that load changes hit all of them. Printed per mode (best of the repeats by
stream rate, every run's rate listed):

* frames/s over the stream (player's first image -> recorder's last message; start-up excluded) and
  over the whole run;
* each node's CPU ms per frame in its callbacks (``cpu_ms_mean`` of its /diagnostics) and wall ms;
* transport + executor overhead: CPU per frame of every process of the run over the stream
  (``process_cpu_ms`` of the nodes' diagnostics; the player and the recorder share processes with
  graph nodes) minus the nodes' callback CPU;
* the critical path: in one process every callback runs in turn (the process's CPU per frame); with
  --processes the busiest process bounds the rate, and on C cores the total CPU / C does as well.

``--live FPS [FPS ...]`` adds live runs: the swing rendered at FPS (or ``--bag`` at FPS / 30 x real
time), played ``--live-repeat`` times in a row at real time, images restamped with the publish time
like a camera driver, sensor-data QoS; nodes drop what they cannot keep up with. Printed: end-to-end
latency image stamp -> /golf/joint_states (p50, p95, max), the oldest frame the optimizer fitted (age
at the start of its fit), frames dropped per node; "steady" = the frames fitted after the first pass
(its start holds the nodes' initialisation).

The load average is printed with every timing (the machine is shared): compare modes within one run.

    python benchmarks/bench_graph.py --repeat 3 --live 30 60 --live-processes
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from golf_msgs_py import contract
from golf_tracking.bagio import BagReader
from golf_tracking.commands.synth import synthesize_to_bag
from golf_tracking.core.paths import data_path
from golf_tracking.pipeline import PipelineError, run_graph, run_live

NODE_ORDER = ("foreground_masking", "body_landmarks", "club_tracker", "joint_tracker",
              "motion_optimizer", "swing_metrics")


@dataclass
class ModeRun:
    """One run of one mode: rates (frames/s), per-node diagnostics (final values by node name), CPU."""

    mode: str
    stream_fps: float
    whole_fps: float
    load: float
    nodes: dict[str, dict[str, float]]
    total_cpu_ms: float  # CPU per frame of every process of the run over the stream
    live: dict[str, Any] = field(default_factory=dict)


def final_diagnostics(bag: Path) -> dict[str, dict[str, float]]:
    """The last /diagnostics values of every node in a result bag: {node name: {key: value}}."""
    out: dict[str, dict[str, float]] = {}
    with BagReader(bag) as r:
        if contract.DIAGNOSTICS.name not in r.topics():
            return out
        for _, msg in r.read(contract.DIAGNOSTICS.name):
            for st in msg.status:
                vals: dict[str, float] = {}
                for kv in st.values:
                    try:
                        vals[kv.key] = float(kv.value)
                    except ValueError:
                        continue
                if "frames" in vals:
                    out[st.name.lstrip("/")] = vals
    return out


def _node_cpu(nodes: dict[str, dict[str, float]]) -> float:
    return sum(v.get("cpu_ms_mean", v.get("proc_ms_mean", 0.0)) for v in nodes.values())


def run_mode(bag: Path, out: Path, processes: bool) -> ModeRun:
    load = os.getloadavg()[0]
    res = run_graph(bag, out, processes=processes, progress=False)
    nodes = final_diagnostics(res.result_bag)
    return ModeRun("processes" if processes else "one process", res.stream_fps, res.fps, load, nodes,
                   sum(process_cpu(nodes).values()))


def process_cpu(nodes: dict[str, dict[str, float]]) -> dict[int, float]:
    """CPU ms per frame of each process of the run (by pid), the player and recorder included (they
    share a process with graph nodes): the largest ``process_cpu_ms`` its nodes report."""
    out: dict[int, float] = {}
    for v in nodes.values():
        pid = int(v.get("pid", 0))
        out[pid] = max(out.get(pid, 0.0), v.get("process_cpu_ms", 0.0))
    return out


def run_live_mode(bag: Path, out: Path, fps: float, processes: bool, repeat: int, rate: float) -> ModeRun:
    load = os.getloadavg()[0]
    res = run_live(bag, out, processes=processes, rate=rate, repeat=repeat)
    nodes = final_diagnostics(res.result_bag)
    every = np.array(res.extra.get("latency_ms", []), dtype=float)
    # steady state: the frames fitted after the first pass (its start holds the initialisation)
    lat = every[len(every) // repeat:] if repeat > 1 else every
    live = {"published": res.extra.get("published", 0), "fitted": len(every), "steady": len(lat),
            "p95_all": float(np.percentile(every, 95)) if every.size else float("nan"),
            "p50": float(np.percentile(lat, 50)) if lat.size else float("nan"),
            "p95": float(np.percentile(lat, 95)) if lat.size else float("nan"),
            "max": float(lat.max()) if lat.size else float("nan"),
            "max_age_ms": max((v.get("max_age_ms", 0.0) for v in nodes.values()), default=float("nan")),
            "dropped": {k: int(v.get("dropped_frames", 0)) for k, v in nodes.items()}}
    return ModeRun(f"live {fps:g} fps{' processes' if processes else ''}", res.stream_fps, res.fps, load,
                   nodes, 0.0, live)


def _row(label: str, cells: list[str]) -> None:
    print(f"| {label} | " + " | ".join(cells) + " |")


def _critical_path(run: ModeRun, cores: int) -> str:
    procs = process_cpu(run.nodes)
    if len(procs) <= 1:
        return f"{run.total_cpu_ms:.1f} ms: every callback in turn"
    owners: dict[int, list[str]] = {pid: [] for pid in procs}
    for n, v in run.nodes.items():
        owners[int(v.get("pid", 0))].append(n)
    busy = max(procs, key=lambda pid: procs[pid])
    bound = max(procs[busy], run.total_cpu_ms / cores)
    return (f"{bound:.1f} ms: max(process of {'+'.join(owners[busy])} {procs[busy]:.1f}, "
            f"all CPU / {cores} cores {run.total_cpu_ms / cores:.1f})")


def _print_modes(runs: dict[str, list[ModeRun]], cores: int) -> None:
    best = {m: max(rs, key=lambda r: r.stream_fps) for m, rs in runs.items()}
    modes = list(best)
    _row("figure", modes)
    print("| --- |" + " --- |" * len(modes))
    _row("frames/s, stream (every run)", [
        f"{best[m].stream_fps:.1f} ({', '.join(f'{r.stream_fps:.1f}' for r in runs[m])})" for m in modes])
    _row("frames/s, whole run", [f"{best[m].whole_fps:.1f}" for m in modes])
    _row("load average at start", [f"{best[m].load:.1f}" for m in modes])
    nan = float("nan")
    for n in [n for n in NODE_ORDER if any(n in best[m].nodes for m in modes)]:
        vals = [best[m].nodes.get(n, {}) for m in modes]
        _row(f"{n} ms per frame",
             [f"{v.get('cpu_ms_mean', nan):.1f} CPU / {v.get('proc_ms_mean', nan):.1f} wall" for v in vals])
    _row("nodes' CPU, sum, ms per frame", [f"{_node_cpu(best[m].nodes):.1f}" for m in modes])
    _row("all processes' CPU, ms per frame", [f"{best[m].total_cpu_ms:.1f}" for m in modes])
    _row("transport + executor, CPU ms per frame",
         [f"{best[m].total_cpu_ms - _node_cpu(best[m].nodes):.1f}" for m in modes])
    _row("critical path, ms per frame", [_critical_path(best[m], cores) for m in modes])
    if "processes" in best and "one process" in best:
        pairs = [p.stream_fps / o.stream_fps for p, o in zip(runs["processes"], runs["one process"])
                 if o.stream_fps > 0]
        print(f"processes / one process, stream frames/s, run by run: {', '.join(f'{x:.2f}' for x in pairs)}")


def _print_live(runs: list[ModeRun]) -> None:
    print("| live run | load | images published | fitted (steady) | steady latency p50 / p95 / max ms "
          "| p95 all ms | oldest frame fitted ms | dropped per node |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in runs:
        lv = r.live
        drops = ", ".join(f"{k} {v}" for k, v in lv["dropped"].items() if v) or "none"
        print(f"| {r.mode} | {r.load:.1f} | {lv['published']} | {lv['fitted']} ({lv['steady']}) | "
              f"{lv['p50']:.0f} / {lv['p95']:.0f} / {lv['max']:.0f} | {lv['p95_all']:.0f} | "
              f"{lv['max_age_ms']:.0f} | {drops} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", type=Path, help="input bag (default: render one, see --size)")
    ap.add_argument("--mocap", type=Path, default=data_path("cmu_golf", "64_08.bvh"))
    ap.add_argument("--view", default="face-on")
    ap.add_argument("--size", default="640x480", help="render size WxH")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--repeat", type=int, default=2, help="runs of each offline mode")
    ap.add_argument("--modes", nargs="*", default=["one", "processes"], choices=["one", "processes"],
                    help="offline modes to run (none: live runs only)")
    ap.add_argument("--live", type=float, nargs="*", default=[], metavar="FPS",
                    help="camera rates of live runs (the bag is replayed at FPS / 30 x real time)")
    ap.add_argument("--live-processes", action="store_true", help="live runs with --processes too")
    ap.add_argument("--live-repeat", type=int, default=3, help="passes over the bag of each live run")
    a = ap.parse_args()
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    if any(f <= 0 for f in a.live):
        ap.error("--live rates must be > 0")
    if a.live_repeat < 1:
        ap.error("--live-repeat must be >= 1")
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="bench-graph-") as tmp:
        bag = a.bag
        w, h = (int(v) for v in a.size.split("x"))
        if bag is None:
            bag = Path(tmp) / "in30"
            synthesize_to_bag(a.mocap, bag, view=a.view, width=w, height=h, fps=30.0, seed=a.seed)
        print(f"bag {bag if a.bag else f'{a.mocap.stem} {a.view} {a.size} @30 fps seed {a.seed}'}, "
              f"{cores} cores")
        runs: dict[str, list[ModeRun]] = {}
        try:
            for k in range(a.repeat if a.modes else 0):
                for m in a.modes:
                    r = run_mode(bag, Path(tmp) / f"{m}{k}", m == "processes")
                    runs.setdefault(r.mode, []).append(r)
            live = []
            for f in a.live:
                # a rendered bag per camera rate, replayed at real time; a given bag at f / 30 x
                lbag, rate = (bag, f / 30.0) if a.bag else (Path(tmp) / f"in{f:g}", 1.0)
                if not lbag.exists():
                    synthesize_to_bag(a.mocap, lbag, view=a.view, width=w, height=h, fps=f, seed=a.seed)
                for p in [False, True] if a.live_processes else [False]:
                    out = Path(tmp) / f"live{f:g}{'p' if p else ''}"
                    live.append(run_live_mode(lbag, out, f, p, a.live_repeat, rate))
        except PipelineError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        if runs:
            _print_modes(runs, cores)
        if live:
            _print_live(live)
        print(f"load average at the end {os.getloadavg()[0]:.1f}; {time.strftime('%H:%M:%S')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
