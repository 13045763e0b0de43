"""How a sub-command reports a failure."""

from __future__ import annotations

import sys

__all__ = ["fail"]


def fail(message: str, code: int = 1) -> int:
    """Print one clear error line on stderr and return the exit code."""
    print(f"golf-swing: error: {message}", file=sys.stderr)
    return code
