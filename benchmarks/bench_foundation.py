"""Foundation benchmark: bag_player -> bag_recorder throughput, in-process executors vs processes.

Side by side in one run (these machines are noisy), for N bgr8 images of W x H:
  * in-process, SingleThreadedExecutor        (run_graph with an empty graph, executor="single")
  * in-process, rclpy.experimental.EventsExecutor                                 ("events")
  * one process per node (--processes)
  * the raw bag I/O floor: BagReader.messages + BagWriter.write_raw, no ROS.
Each figure is images/s over the whole replay (start-up excluded where stated); best of --repeat.

    python benchmarks/bench_foundation.py --frames 150 --size 640x480 --repeat 3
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
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    os.environ.setdefault("ROS_DOMAIN_ID", "17")
    results: dict[str, list[float]] = {"bag I/O only": [], "in-process single": [],
                                       "in-process events": [], "processes": []}
    replay: dict[str, list[float]] = {k: [] for k in results}
    with tempfile.TemporaryDirectory() as tmp:
        src = make_bag(Path(tmp) / "in", n=a.frames, h=h, w=w)
        for k in range(a.repeat):
            results["bag I/O only"].append(bag_io(src, Path(tmp) / f"io{k}"))
            for label, kw in (("in-process single", {"executor": "single"}),
                              ("in-process events", {"executor": "events"}),
                              ("processes", {"processes": True})):
                res = run_graph(src, Path(tmp) / f"{label.replace(' ', '_')}{k}", nodes=[],
                                progress=False, **kw)  # type: ignore[arg-type]
                assert res.counts["/camera/image_raw"] == a.frames, res.counts
                results[label].append(res.fps)
                player = res.extra.get("player", {})
                if player:
                    replay[label].append(a.frames / player["seconds"])
    print(f"{a.frames} bgr8 images {w}x{h}, best of {a.repeat} (all runs), images/s "
          f"(load average {os.getloadavg()[0]:.1f}):")
    print("| path | images/s, whole run incl. start-up | images/s, player only |")
    print("| --- | --- | --- |")
    for label, vals in results.items():
        rp = replay[label]
        rps = f"{max(rp):.0f} ({', '.join(f'{v:.0f}' for v in rp)})" if rp else "-"
        print(f"| {label} | {max(vals):.0f} ({', '.join(f'{v:.0f}' for v in vals)}) | {rps} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
