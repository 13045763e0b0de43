"""Term weights and expected error sizes of the window objective (:mod:`golf_tracking.core.fit.objective`).

A residual is ``sqrt(weight) * error / sigma``: sigmas are in the term's unit (m, px, rad, or normalised
time), weights are dimensionless. The four data-term weights are node parameters (``weight_<term>``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from golf_tracking.core.config import setting
from golf_tracking.core.fit.errors import FitError

__all__ = ["ObjectiveWeights"]


def _weight(name: str) -> Any:
    """A data-term weight exposed as the node parameter ``weight_<name>``."""
    desc = f"Weight of the {name} term (0 = off)"
    return setting(1.0, desc, lo=0.0, hi=1000.0, read_only=False, param=f"weight_{name}")


@dataclass(frozen=True)
class ObjectiveWeights:
    """Term weights and expected error sizes (sigmas); see the module docstring.

    A residual is ``sqrt(weight) * error / sigma``. Sigmas are in the term's unit (m, px, rad, or
    normalised time); weights are dimensionless. ``*_robust`` = c > 0 bounds that term's normalised
    residuals smoothly, ``e -> c atan(e / c)`` (about e below c, at most c pi / 2 beyond): a stray
    foreground blob or a 2-D tracker that jumped to the wrong limb cannot drag the whole fit; 0 = off.
    """

    silhouette: float = _weight("silhouette")
    silhouette_sigma_m: float = 0.03
    silhouette_robust: float = 1.0
    joints_robust: float = 4.0
    correspondences_robust: float = 2.0
    outside: float = _weight("outside")
    outside_sigma_px: float = 6.0
    joints: float = _weight("joints")
    correspondences: float = _weight("correspondences")
    correspondence_sigma_px: float = 4.0
    alpha_prev_sigma: float = 0.5
    alpha_zero_sigma: float = 3.0
    mu_accel_sigma: float = 0.01
    mu_init_sigma: float = 0.15
    root_vel_sigma_m: float = 0.01
    root_vel_sigma_rad: float = 0.01
    log_scale_sigma: float = 0.1
    view_yaw_sigma_rad: float = 0.1
    view_tilt_sigma_rad: float = 0.05
    log_focal_sigma: float = 0.2

    def __post_init__(self) -> None:
        for name, v in self.__dict__.items():
            ok = (
                v >= 0
                if name
                in (
                    "silhouette",
                    "outside",
                    "joints",
                    "correspondences",
                    "silhouette_robust",
                    "joints_robust",
                )
                else v > 0
            )
            if not (np.isfinite(v) and ok):
                raise FitError(
                    f"ObjectiveWeights.{name} must be {'>= 0' if 'sigma' not in name else '> 0'} "
                    f"and finite, got {v}"
                )
