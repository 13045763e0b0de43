"""``golf-swing``: the suite's command line, one sub-command per module in golf_tracking.commands.

Each command module exposes ``add_arguments(parser)`` and ``run(args) -> int`` and its docstring's
first line is its help. The list is fixed; a module that is not there yet is left out.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType, ModuleType

COMMANDS: tuple[str, ...] = ("ingest", "synth", "track", "eval", "model", "bench", "report", "compare")


def _load(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(f"golf_tracking.commands.{name}")
    except ModuleNotFoundError as exc:
        if exc.name == f"golf_tracking.commands.{name}":
            return None  # not written yet
        raise


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, ModuleType]]:
    parser = argparse.ArgumentParser(
        prog="golf-swing", description="Monocular 3-D tracking of the golf swing (ROS 2 suite).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules: dict[str, ModuleType] = {}
    for name in COMMANDS:
        mod = _load(name)
        if mod is None:
            continue
        doc = (mod.__doc__ or name).strip().splitlines()[0]
        p = sub.add_parser(name, help=doc, description=(mod.__doc__ or doc).strip(),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(p)
        modules[name] = mod
    return parser, modules


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt  # SIGTERM takes the same orderly path as Ctrl-C


def main(argv: Sequence[str] | None = None) -> int:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    parser, modules = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args))
    except KeyboardInterrupt:
        print("golf-swing: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
