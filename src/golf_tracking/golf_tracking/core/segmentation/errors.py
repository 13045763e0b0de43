"""The error type of the segmentation package."""

from __future__ import annotations

__all__ = ["SegmentationError"]


class SegmentationError(ValueError):
    """A frame, plate or mask that the foreground model cannot use (wrong shape, dtype or size)."""
