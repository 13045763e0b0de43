"""Which foreground mask a run uses: the background plate's, the learned person segmentation's, or both
fused -- decided once per run from what arrives, by frame count (no wall clock), so that a replay
gives the same choice however loaded the machine.

Modes (:data:`MASK_MODES`):

* ``plate``: background subtraction against the plate (or a background learned from the frames, the
  ``learn`` setting of :class:`~golf_tracking.core.segmentation.foreground.ForegroundConfig`);
* ``learned``: :class:`~golf_tracking.core.segmentation.learned.PersonSegmenter`'s mask, no plate needed;
* ``fused``: the plate mask's components that touch the person, plus the confident person pixels
  (:func:`~golf_tracking.core.segmentation.learned.fuse`); needs the plate;
* ``auto``: ``plate`` when a plate is known before the first image (or the background is learned from
  the frames), or arrives while at most ``wait_frames`` images are held for it; ``learned`` otherwise.
"""

from __future__ import annotations

__all__ = ["MASK_MODES", "choose_mode"]

#: Values of the foreground node's ``mode`` parameter.
MASK_MODES: tuple[str, ...] = ("auto", "plate", "learned", "fused")


def choose_mode(requested: str, plate_known: bool, learns_background: bool, held: int,
                wait_frames: int) -> str | None:
    """The mask mode to use (``plate``, ``learned`` or ``fused``), or None to hold the images a little
    longer (``auto`` only, while ``held`` <= ``wait_frames`` images wait and no plate is known).

    requested: one of :data:`MASK_MODES`; plate_known: a plate has arrived; learns_background: the
    plate model learns its background from the frames (``learn`` is not ``none``); held: images
    waiting for the decision, the newest included. ``plate`` and ``fused`` are returned as requested
    (their own wait for the plate is the caller's)."""
    if requested not in MASK_MODES:
        raise ValueError(f"mask mode must be one of {MASK_MODES}, got {requested!r}")
    if requested != "auto":
        return requested
    if plate_known or learns_background:
        return "plate"
    return None if held <= wait_frames else "learned"
