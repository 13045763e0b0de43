"""The error type of the geometry package."""

from __future__ import annotations

__all__ = ["GeometryError"]


class GeometryError(ValueError):
    """Invalid camera, pose or scene input (non-finite or out-of-range values, wrong shapes)."""
