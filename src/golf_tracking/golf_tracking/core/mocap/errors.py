"""The error type of the mocap package."""

from __future__ import annotations

__all__ = ["MocapError"]


class MocapError(ValueError):
    """A mocap file or clip that cannot be used: unreadable or malformed file, unknown rig or marker set,
    inconsistent skeleton or clip data. The message names the source."""
