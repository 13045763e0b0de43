"""The error type of the model package."""

from __future__ import annotations

__all__ = ["ModelError"]


class ModelError(ValueError):
    """Invalid input to the body or motion model: an unreadable model file, wrong shapes or counts, key
    times out of order."""
