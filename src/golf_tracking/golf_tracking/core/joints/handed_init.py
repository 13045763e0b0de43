"""Automatic joint initialisation for either handedness: the address fit with both golfers' templates.

A left-handed golfer seen from azimuth a and a right-handed one seen from a + 180 deg cast nearly the
same silhouette, but their left and right joints fall on opposite sides of it, so the choice of
template decides the joints' labels. The address posture is fitted with the right-handed and the
left-handed (mirrored model) templates of :func:`golf_tracking.core.joints.address_init.address_templates`;
when the two winners are such a mirror pair -- one camera in front of the golfer, one behind
(``|cos azimuth| >= pair_cos`` with opposite signs) -- the camera is taken to be in front (golf is
filmed from the front and down the line, seldom from behind); otherwise the left-handed fit replaces
the right-handed one only when its IoU is higher by ``margin`` (elsewhere both put the joints within a
few px of each other, and a right-handed golfer keeps exactly the right-handed fit).

``fit_address_handed(mask, templates, ...)`` -> :class:`HandedFit` (handedness, fit, the IoU of each).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from golf_tracking.core.joints.address_init import AddressFit, AddressTemplate, fit_address

__all__ = ["HandedFit", "fit_address_handed"]


@dataclass(frozen=True)
class HandedFit:
    """The address fit kept (``fit``), the template handedness it came from ('right' | 'left') and
    the best IoU of each handedness tried (``ious``)."""

    handedness: str
    fit: AddressFit
    ious: dict[str, float]


def fit_address_handed(mask: npt.NDArray[np.generic], templates: Mapping[str, Sequence[AddressTemplate]],
                       *, margin: float = 0.02, pair_cos: float = 0.7) -> HandedFit:
    """Fit the address posture with the templates of each handedness ({'right' | 'left': templates};
    one or both) and keep one fit (module docstring). Raises ValueError as
    :func:`~golf_tracking.core.joints.address_init.fit_address` does, or without templates."""
    if not templates or any(h not in ("right", "left") for h in templates):
        raise ValueError(f"templates must be keyed by 'right' and / or 'left', got {sorted(templates)}")
    fits = {h: fit_address(mask, t) for h, t in templates.items()}
    ious = {h: float(f.iou) for h, f in fits.items()}
    if len(fits) == 1:
        (h, f), = fits.items()
        return HandedFit(h, f, ious)
    right, left = fits["right"], fits["left"]
    cr, cl = (float(np.cos(np.radians(f.azimuth_deg))) for f in (right, left))
    if abs(cr) >= pair_cos and abs(cl) >= pair_cos and cr * cl < 0:
        keep = "right" if cr > 0 else "left"
    else:
        keep = "left" if left.iou > right.iou + margin else "right"
    return HandedFit(keep, fits[keep], ious)
