"""The error type of the metrics package."""

from __future__ import annotations

__all__ = ["MetricsError"]


class MetricsError(ValueError):
    """Input the metrics cannot be computed from (wrong shapes, stamps out of order)."""
