"""BlazePose full (MediaPipe ``pose_landmark_full.tflite``) on OpenCV DNN: 33 body landmarks of one
person in a square crop of the image.

The model takes a ``256 x 256`` RGB crop in [0, 1] centred on the person (MediaPipe finds it with a
person detector that does not load in OpenCV 5.1; here the crop comes from a segmentation mask or the
previous frame's landmarks, see :mod:`golf_tracking.core.landmarks.tracker`). Outputs, for the crop:

* 39 landmarks x (x, y, z, visibility, presence): x, y in crop-input pixels (0..256), z in the same
  scale relative to the hips (smaller = nearer the camera), visibility / presence logits. The first 33
  are the body (:data:`LANDMARK_NAMES`); 33 and 34 are the auxiliary hip centre and a point one
  body radius away (what MediaPipe uses to place the next crop); 35..38 are further auxiliaries.
* pose presence, a probability (is a person in the crop at all);
* a person segmentation of the crop (logits, 256 x 256), sharper than the selfie segmentation's
  (``benchmarks/bench_learned.py``: median IoU 0.931 / 0.903 / 0.921 against 0.911 / 0.854 / 0.899 on the
  example bags' renders) and it keeps light trousers the selfie model drops on real clips;
* 39 world landmarks, metres, origin at the hip centre, axes aligned with the image (x right, y down,
  z away from the camera).

:class:`PoseLandmarks` holds one frame's result in image pixels; probabilities are the sigmoid of the
logits. Image pixels: x right, y down, pixel centres at integer coordinates (``SquareCrop.to_image``
converts from the model's corner-origin crop pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from golf_tracking.core.arrays import FloatArray, UInt8Array
from golf_tracking.core.segmentation.learned import SquareCrop, load_tflite, model_input

__all__ = [
    "INPUT_SIZE",
    "LANDMARK_INDEX",
    "LANDMARK_NAMES",
    "MODEL_FILE",
    "BlazePose",
    "PoseLandmarks",
]

MODEL_FILE = "pose_landmark_full.tflite"
#: Side of the square model input, px.
INPUT_SIZE = 256
#: The 33 BlazePose body landmarks, in model order (left / right are the person's own).
LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
    "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
    "left_pinky", "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb",
    "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
    "left_heel", "right_heel", "left_foot_index", "right_foot_index",
)
LANDMARK_INDEX: dict[str, int] = {n: i for i, n in enumerate(LANDMARK_NAMES)}
_N_ALL = 39  # landmarks in the model output, body + auxiliary
_HIP_CENTRE, _BODY_RADIUS = 33, 34


def _sigmoid(x: np.ndarray) -> FloatArray:
    return 1.0 / (1.0 + np.exp(-np.clip(np.asarray(x, dtype=np.float64), -60.0, 60.0)))


@dataclass(frozen=True, eq=False)
class PoseLandmarks:
    """BlazePose output for one frame.

    uv: (33, 2) float64 image px; depth: (33,) float64 relative depth in image px (scale of uv,
    smaller = nearer); visibility, presence: (33,) float64 probabilities (in view and not occluded /
    inside the crop); world: (33, 3) float64 metres, hip-centred, image-aligned axes (x right, y down,
    z away); pose_presence: probability that the crop holds a person; crop: the crop the model saw;
    hip_centre_px, body_radius_px: the auxiliary ROI landmarks (image px), to place the next crop;
    segmentation: (256, 256) float64 person probability over the crop (model input pixels).
    """

    uv: FloatArray
    depth: FloatArray
    visibility: FloatArray
    presence: FloatArray
    world: FloatArray
    pose_presence: float
    crop: SquareCrop
    hip_centre_px: FloatArray
    body_radius_px: float
    segmentation: FloatArray

    def person_probability(self, shape: tuple[int, int]) -> FloatArray:
        """The segmentation as an image-size ``shape`` = (H, W) float64 map (0 outside the crop)."""
        return self.crop.paste(self.segmentation, shape)

    @property
    def confidence(self) -> FloatArray:
        """(33,) float64: pose presence x visibility x presence of each landmark, in [0, 1]."""
        return self.pose_presence * self.visibility * self.presence

    def box(self, min_confidence: float = 0.5) -> tuple[float, float, float, float] | None:
        """Bounding box (x0, y0, x1, y1) image px of the landmarks at least this confident."""
        ok = self.confidence >= min_confidence
        if not np.any(ok):
            return None
        lo, hi = self.uv[ok].min(axis=0), self.uv[ok].max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


class BlazePose:
    """The BlazePose full landmark model (one thread); ``run(frame, crop)`` -> :class:`PoseLandmarks`."""

    def __init__(self) -> None:
        self._net = load_tflite(MODEL_FILE)
        self._outs = list(self._net.getUnconnectedOutLayersNames())

    def run(self, frame: UInt8Array, crop: SquareCrop) -> PoseLandmarks:
        """Landmarks of the person in ``crop`` of ``frame`` ((H, W, 3) uint8 BGR or (H, W) mono)."""
        self._net.setInput(model_input(crop.extract(frame), (INPUT_SIZE, INPUT_SIZE)))
        outs = dict(zip(self._outs, self._net.forward(self._outs)))
        by_size = {int(np.asarray(v).size): np.asarray(v, dtype=np.float64).ravel() for v in outs.values()}
        raw = by_size[_N_ALL * 5].reshape(_N_ALL, 5)
        world = by_size[_N_ALL * 3].reshape(_N_ALL, 3)
        presence = float(by_size[1][0])
        seg = _sigmoid(by_size[INPUT_SIZE * INPUT_SIZE].reshape(INPUT_SIZE, INPUT_SIZE))
        uv_all = crop.to_image(raw[:, :2], INPUT_SIZE)
        scale = crop.side / INPUT_SIZE
        hip = uv_all[_HIP_CENTRE]
        return PoseLandmarks(
            uv=uv_all[:33].copy(),
            depth=raw[:33, 2] * scale,
            visibility=_sigmoid(raw[:33, 3]),
            presence=_sigmoid(raw[:33, 4]),
            world=world[:33].copy(),
            pose_presence=presence,
            crop=crop,
            hip_centre_px=hip.copy(),
            body_radius_px=float(np.linalg.norm(uv_all[_BODY_RADIUS] - hip)),
            segmentation=seg,
        )
