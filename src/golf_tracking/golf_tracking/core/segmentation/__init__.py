"""Foreground segmentation of the golfer against a clean background plate or a learned background
(``foreground``: per-pixel colour difference in noise sigmas, morphological clean-up, largest
blobs), giving ``(H, W)`` bool masks aligned with the frame. Frames or masks it cannot use raise
:class:`SegmentationError`.
"""

from golf_tracking.core.segmentation.errors import SegmentationError
from golf_tracking.core.segmentation.foreground import (
    LEARN_MODES,
    ForegroundConfig,
    ForegroundModel,
    mask_iou,
)

__all__ = [
    "LEARN_MODES",
    "ForegroundConfig",
    "ForegroundModel",
    "SegmentationError",
    "mask_iou",
]
