"""2-D joint tracking (head, knees, ankles): the WSL robust online appearance tracker of Jepson, Fleet &
El-Maraghi (PAMI 2003) on quadrature-filter phase, and the joints' initial positions. ``filters`` is
the complex Gabor bank and its phase data; ``wsl`` the patch tracker, built from ``wsl_config`` (its
settings), ``frames`` (grey conversion, level regions), ``levels`` (pyramid levels, model state),
``observation`` (phase data at warped template points), ``mixture`` (the W/S/L densities and online
EM), ``motion`` (Gauss-Newton warp estimation) and ``search`` (re-acquisition); ``multi_joint`` names
the patches and reports hidden joints; ``address_init`` finds the joints at address from the
silhouette or reads them from explicit positions. Image points are ``(u, v)`` float64 px, u right,
v down, origin at the centre of the top-left pixel.
"""

from golf_tracking.core.joints.address_init import (
    AddressFit,
    AddressTemplate,
    JointInitError,
    address_templates,
    fit_address,
    hidden_at_address,
)
from golf_tracking.core.joints.filters import FilterBankConfig
from golf_tracking.core.joints.frames import to_gray
from golf_tracking.core.joints.multi_joint import JointObservations, MultiJointTracker
from golf_tracking.core.joints.wsl import PatchEstimates, WSLTracker
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = [
    "AddressFit",
    "AddressTemplate",
    "FilterBankConfig",
    "JointInitError",
    "JointObservations",
    "MultiJointTracker",
    "PatchEstimates",
    "WSLConfig",
    "WSLTracker",
    "address_templates",
    "fit_address",
    "hidden_at_address",
    "to_gray",
]
