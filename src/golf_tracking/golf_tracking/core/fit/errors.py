"""The motion fit's one error type: bad input to any part of :mod:`golf_tracking.core.fit`."""

from __future__ import annotations

__all__ = ["FitError"]


class FitError(ValueError):
    """Bad input to the motion fit (a shape, a count, a setting out of range, frames out of order).

    A ``ValueError``, so callers that catch ``ValueError`` keep working; the message names the
    offending argument and what was expected.
    """
