"""Sub-commands of ``golf-swing`` (see golf_tracking.cli.COMMANDS)."""

from __future__ import annotations

import sys


def fail(message: str, code: int = 1) -> int:
    """Print one clear error line on stderr and return the exit code."""
    print(f"golf-swing: error: {message}", file=sys.stderr)
    return code
