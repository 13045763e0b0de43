"""BlazePose across the frames of a video: where to put each frame's crop.

Per frame, :class:`LandmarkTracker.update` tries, in order, until one gives a pose presence of at least
``min_presence``:

1. the crop placed by the previous frame's landmarks (square, centred on BlazePose's auxiliary hip
   centre, side ``2 x roi_scale x`` its body radius -- MediaPipe's own rule, without the rotation:
   a golfer stays upright), when the previous frame was tracked;
2. the crop around the person's mask box (``mask_scale x`` its longer edge), when a mask is given
   (e.g. :class:`golf_tracking.core.segmentation.learned.PersonSegmenter`'s).

The result records which one was used (``source``: ``"previous"``, ``"mask"``, or ``"none"`` when
neither gave a person; the landmarks are then those of the last attempt, with their low confidences,
and the next frame starts from the mask again). Images ``(H, W, 3) uint8`` BGR; px of the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import UInt8Array
from golf_tracking.core.config import setting
from golf_tracking.core.landmarks.blazepose import BlazePose, PoseLandmarks
from golf_tracking.core.segmentation.learned import SquareCrop, mask_box

__all__ = ["LandmarkConfig", "LandmarkTracker", "TrackedPose"]


@dataclass(frozen=True)
class LandmarkConfig:
    """Parameters of :class:`LandmarkTracker`."""

    min_presence: float = setting(0.5, "Pose presence below which a crop is deemed to have lost the person",
                                  lo=0.0, hi=1.0, read_only=False)
    roi_scale: float = setting(1.25, "Crop side / (2 x body radius) when following the previous landmarks",
                               lo=1.0, hi=3.0, read_only=False)
    mask_scale: float = setting(1.25, "Crop side / longer edge of the mask's box when re-finding",
                                lo=1.0, hi=3.0, read_only=False)
    min_side: int = 32  # px: smallest crop


@dataclass(frozen=True, eq=False)
class TrackedPose:
    """One frame: ``landmarks`` (None when no crop could be tried: no previous pose and no mask) and
    ``source`` (``"previous"``, ``"mask"`` or ``"none"``, see the module docstring)."""

    landmarks: PoseLandmarks | None
    source: str

    @property
    def tracked(self) -> bool:
        return self.source != "none"


class LandmarkTracker:
    """Stateful BlazePose tracking over one video; ``reset()`` forgets the previous pose."""

    def __init__(self, config: LandmarkConfig | None = None, model: BlazePose | None = None) -> None:
        self.config = config or LandmarkConfig()
        self.model = model or BlazePose()
        self._previous: PoseLandmarks | None = None

    def reset(self) -> None:
        self._previous = None

    def roi_from_landmarks(self, lm: PoseLandmarks) -> SquareCrop:
        """The next crop after ``lm`` (centre: hip centre; side: 2 x roi_scale x body radius)."""
        cx, cy = lm.hip_centre_px
        side = max(self.config.min_side, int(np.ceil(2.0 * self.config.roi_scale * lm.body_radius_px)))
        return SquareCrop(int(round(cx - side / 2.0)), int(round(cy - side / 2.0)), side)

    def roi_from_mask(self, mask: np.ndarray) -> SquareCrop | None:
        """The crop around the nonzero pixels of ``mask`` (H, W), or None when it is empty."""
        box = mask_box(mask)
        return None if box is None else SquareCrop.around(box, self.config.mask_scale, self.config.min_side)

    def update(self, frame: UInt8Array, mask: np.ndarray | None = None) -> TrackedPose:
        """Landmarks of this frame (``mask``: the person's (H, W) mask, nonzero = person, optional)."""
        crops: list[tuple[str, SquareCrop]] = []
        if self._previous is not None:
            crops.append(("previous", self.roi_from_landmarks(self._previous)))
        if mask is not None:
            roi = self.roi_from_mask(mask)
            if roi is not None:
                crops.append(("mask", roi))
        last: PoseLandmarks | None = None
        for source, crop in crops:
            last = self.model.run(frame, crop)
            if last.pose_presence >= self.config.min_presence:
                self._previous = last
                return TrackedPose(last, source)
        self._previous = None
        return TrackedPose(last, "none")
