"""``golf-swing``: the suite's command line, one sub-command per module in golf_tracking.commands.

Each command module exposes ``add_arguments(parser)`` and ``run(args) -> int`` and its docstring's
first line is its help.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType, ModuleType

from golf_tracking.commands import bench, compare, ingest, model, report, synth, track
from golf_tracking.commands import eval as evaluate

#: Sub-commands in the order of the help text.
COMMANDS: dict[str, ModuleType] = {"ingest": ingest, "synth": synth, "track": track, "eval": evaluate,
                                   "model": model, "bench": bench, "report": report,
                                   "compare": compare}


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, ModuleType]]:
    """The argument parser and the command module of each sub-command."""
    parser = argparse.ArgumentParser(
        prog="golf-swing", description="Monocular 3-D tracking of the golf swing (ROS 2 suite).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, mod in COMMANDS.items():
        doc = (mod.__doc__ or name).strip().splitlines()[0]
        p = sub.add_parser(name, help=doc, description=(mod.__doc__ or doc).strip(),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(p)
    return parser, dict(COMMANDS)


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt  # SIGTERM takes the same orderly path as Ctrl-C


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``golf-swing ARGV``; returns the exit code (2 without a command, 130 when interrupted)."""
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
