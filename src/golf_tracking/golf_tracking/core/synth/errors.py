"""The error type of the synth package."""

from __future__ import annotations

__all__ = ["SynthError"]


class SynthError(ValueError):
    """Invalid synthesis input: bad size or frame-range strings, settings out of range, a mocap span
    too short or outside the clip."""
