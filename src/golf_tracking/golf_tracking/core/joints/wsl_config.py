"""Settings of the WSL appearance tracker (:mod:`golf_tracking.core.joints.wsl`).

The fields made with :func:`~golf_tracking.core.config.setting` are the ones the joint tracker node
exposes as ROS parameters (``n_levels`` is the parameter ``pyramid_levels``); the rest are internal
constants. Phases in rad, sizes in full-resolution px, ``forgetting`` = alpha per frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from golf_tracking.core.config import setting
from golf_tracking.core.joints.filters import FilterBankConfig

__all__ = ["WSLConfig"]


@dataclass(frozen=True)
class WSLConfig:
    """Parameters of one WSL patch tracker (shared by all joints).

    Phases in rad, sizes in full-resolution px, ``forgetting`` = alpha per frame.
    """

    patch_radius_px: int = setting(12, "Half side of the tracked patch, px", lo=4, hi=64)
    grid_step_px: int = 2
    n_levels: int = setting(2, "Coarse-to-fine pyramid levels", lo=1, hi=4, param="pyramid_levels")
    filters: FilterBankConfig = field(default_factory=FilterBankConfig)
    iterations: int = setting(4, "Gauss-Newton iterations per pyramid level", lo=1, hi=50)
    search_margin_px: int = setting(16, "Largest unpredicted motion per frame the coarse level covers, px",
                                    lo=0, hi=128)
    forgetting: float = setting(0.05, "Online EM forgetting factor alpha per frame", lo=0.001, hi=0.5)
    sigma_wander: float = 0.6
    sigma_stable_init: float = 0.5
    sigma_stable_min: float = 0.15
    mix_init: tuple[float, float, float] = (0.3, 0.4, 0.3)  # (W, S, L)
    stable_restart: float = 0.1
    wander_weight: float = 0.0
    amplitude_threshold: float = 0.15
    frequency_tolerance: float = 0.6
    prior_sigma_translation_px: float = 6.0
    prior_sigma_similarity: float = 0.03
    prior_sigma_scale: float = 0.05
    prior_sigma_rotation: float = 0.35
    # Constant-velocity prediction gain; 0 = constant position. Head, knees and ankles move a few px
    # per frame at most, and momentum let a patch ride off with the club shaft that covers the knee
    # at address (face-on), so the default predicts no motion.
    velocity_damping: float = 0.0
    # Hard bound on the warp's scale relative to the initial patch. A joint keeps its size in the
    # image (fixed camera: the synthetic swings' perspective scale stays within 5 %), but the data
    # outweigh the soft scale prior: down the line the near knee's patch, whose template holds the far
    # leg's edge, stretched to 1.5 to span both legs as they separated (10 px off, flagged lost).
    scale_limit: float = 0.1
    lost_confidence: float = 0.0
    lost_log_likelihood: float = 0.1
    lost_frames: int = setting(6, "Frames of collapsed likelihood before a joint is flagged lost", lo=1,
                               hi=1000)
    reacquire_radius_px: int = setting(24, "Search radius around the last good position for "
                                       "re-acquisition, px", lo=1, hi=256)
    reacquire_score: float = 0.35
    reacquire_confidence: float = 0.3
    reacquire_log_likelihood: float = 0.5
    background_phase_tolerance: float = 0.5
    background_amplitude_tolerance: float = 0.4
    # Patches whose centres are closer than this many patch radii share most of their pixels
    # (MultiJointTracker: a hidden joint's patch there is no evidence of it).
    shared_radius: float = 1.5

    def __post_init__(self) -> None:
        checks: list[tuple[bool, str]] = [
            (4 <= self.patch_radius_px <= 64, "patch_radius_px must be in [4, 64]"),
            (1 <= self.grid_step_px <= 4, "grid_step_px must be in [1, 4]"),
            (1 <= self.n_levels <= 4, "n_levels must be in [1, 4]"),
            (self.patch_radius_px >> (self.n_levels - 1) >= 2,
             "patch_radius_px / 2^(n_levels-1) must be >= 2 (coarsest template too small)"),
            (1 <= self.iterations <= 50, "iterations must be in [1, 50]"),
            (0 <= self.search_margin_px <= 128, "search_margin_px must be in [0, 128]"),
            (0.0 < self.forgetting < 1.0, "forgetting must be in (0, 1)"),
            (0.0 < self.sigma_stable_min <= self.sigma_stable_init, "need 0 < sigma_stable_min <= init"),
            (self.sigma_wander > 0.0, "sigma_wander must be > 0"),
            (len(self.mix_init) == 3 and min(self.mix_init) > 0.0
             and abs(sum(self.mix_init) - 1.0) < 1e-6, "mix_init must be 3 positive weights summing to 1"),
            (0.0 <= self.stable_restart < 1.0, "stable_restart must be in [0, 1)"),
            (self.wander_weight >= 0.0, "wander_weight must be >= 0"),
            (0.0 <= self.amplitude_threshold < 1.0, "amplitude_threshold must be in [0, 1)"),
            (self.frequency_tolerance > 0.0, "frequency_tolerance must be > 0"),
            (self.prior_sigma_translation_px > 0.0 and self.prior_sigma_similarity > 0.0
             and self.prior_sigma_scale > 0.0 and self.prior_sigma_rotation > 0.0,
             "prior sigmas must be > 0"),
            (0.0 <= self.velocity_damping <= 1.0, "velocity_damping must be in [0, 1]"),
            (0.0 < self.scale_limit < 1.0, "scale_limit must be in (0, 1)"),
            (0.0 <= self.lost_confidence < 1.0, "lost_confidence must be in [0, 1)"),
            (self.lost_frames >= 1, "lost_frames must be >= 1"),
            (self.reacquire_radius_px >= 1, "reacquire_radius_px must be >= 1"),
            (-1.0 <= self.reacquire_score <= 1.0, "reacquire_score must be in [-1, 1]"),
            (0.0 <= self.reacquire_confidence <= 1.0, "reacquire_confidence must be in [0, 1]"),
            (0.0 <= self.background_phase_tolerance <= np.pi,
             "background_phase_tolerance must be in [0, pi]"),
            (self.background_amplitude_tolerance >= 0.0, "background_amplitude_tolerance must be >= 0"),
            (self.shared_radius > 0.0, "shared_radius must be > 0"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"WSLConfig: {msg}")

