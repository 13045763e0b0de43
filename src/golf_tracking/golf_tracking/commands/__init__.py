"""Sub-commands of ``golf-swing`` (see golf_tracking.cli.COMMANDS): one module each, with
``add_arguments(parser)`` and ``run(args) -> int``."""

from golf_tracking.commands.errors import fail

__all__ = ["fail"]
