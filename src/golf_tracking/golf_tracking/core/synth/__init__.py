"""Synthetic swings with ground truth: a mocap clip resampled at the video rate, dressed in the body and
club models and rendered from a chosen view (``synthesis``), over a textured scene with grass, sky,
moving distractors, illumination drift and sensor noise (``scene``). Stamps in ns from
:data:`STAMP_BASE_NS`, images BGR uint8, ground truth in world metres and image px. Bad synthesis input
raises :class:`SynthError`.
"""

from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.scene import SUN_DIRECTION, Scene, SceneConfig, golfer_appearance
from golf_tracking.core.synth.synthesis import (
    STAMP_BASE_NS,
    SWING_SPEEDS,
    ClipSampler,
    FrameGeometry,
    SynthConfig,
    Synthesizer,
    SynthFrame,
    SynthResult,
    parse_range,
    parse_size,
    sample_clip,
    synthesize,
)

__all__ = [
    "STAMP_BASE_NS",
    "SUN_DIRECTION",
    "SWING_SPEEDS",
    "ClipSampler",
    "FrameGeometry",
    "Scene",
    "SceneConfig",
    "SynthConfig",
    "SynthError",
    "SynthFrame",
    "SynthResult",
    "Synthesizer",
    "golfer_appearance",
    "parse_range",
    "parse_size",
    "sample_clip",
    "synthesize",
]
