"""Foundation benchmark: bag_player -> bag_recorder throughput, in-process executors vs processes.

Side by side in one run (these machines are noisy), for N bgr8 images of W x H:
  * in-process, SingleThreadedExecutor        (run_graph with an empty graph, executor="single")
  * in-process, rclpy.experimental.EventsExecutor                                 ("events")
  * one process per node (--processes)
  * the raw bag I/O floor: BagReader.messages + BagWriter.write_raw, no ROS.
Every run is checked lossless. Figures: images/s over the whole run (start-up and shut-down
included) and over the stream (player's first publish -> recorder's last message, start-up
excluded); best of --repeat, all runs listed.

    python benchmarks/bench_foundation.py --frames 200 --size 640x480 --repeat 3
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))

from bagfixtures import make_bag  # noqa: E402

from golf_tracking.bagio import BagReader, BagWriter  # noqa: E402
from golf_tracking.pipeline import run_graph  # noqa: E402


def bag_io(src: Path, dst: Path) -> float:
    t = time.perf_counter()
    with BagReader(src) as r, BagWriter(dst) as w:
        n = 0
        for topic, msgtype, stamp, data in r.messages():
            w.write_raw(topic, msgtype, data, stamp)
            n += topic == "/camera/image_raw"
    return n / (time.perf_counter() - t)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    os.environ.setdefault("ROS_DOMAIN_ID", "17")
    modes = (("in-process single", {"executor": "single"}),
             ("in-process events", {"executor": "events"}),
             ("processes", {"processes": True}))
    whole: dict[str, list[float]] = {m: [] for m, _ in modes}
    stream: dict[str, list[float]] = {m: [] for m, _ in modes}
    io: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        bag = make_bag(Path(tmp) / "in", n=a.frames, h=h, w=w)
        for k in range(a.repeat):  # modes interleaved so that load changes hit all of them
            io.append(bag_io(bag, Path(tmp) / f"io{k}"))
            for label, kw in modes:
                res = run_graph(bag, Path(tmp) / f"{label.replace(' ', '_')}{k}", nodes=[],
                                progress=False, **kw)
                assert res.counts["/camera/image_raw"] == a.frames, res.counts  # lossless
                whole[label].append(res.fps)
                stream[label].append(res.stream_fps)

    def fmt(vals: list[float]) -> str:
        return f"{max(vals):.0f} ({', '.join(f'{v:.0f}' for v in vals)})"

    print(f"player -> recorder, {a.frames} bgr8 images {w}x{h}, images/s, best (all {a.repeat} "
          f"runs); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| path | whole run (start-up included) | stream (first publish -> last record) |")
    print("| --- | --- | --- |")
    print(f"| bag I/O only (BagReader -> BagWriter, no ROS) | {fmt(io)} | - |")
    for label, _ in modes:
        print(f"| {label} | {fmt(whole[label])} | {fmt(stream[label])} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
