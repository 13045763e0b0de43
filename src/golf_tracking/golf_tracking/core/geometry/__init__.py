"""Camera and scene geometry: the pinhole camera and its pose (``camera``: world z up, metres; camera x
right, y down, z forward; pixels ``(u, v)`` float64 px), the ellipsoid body and club renderer that
gives silhouettes, depth and part labels (``render``), and the only SO(3) / quaternion maths of the
project (``so3``: rotation vectors rad, matrices (..., 3, 3), quaternions (x, y, z, w)). Bad camera or
scene input raises :class:`GeometryError`.
"""

from golf_tracking.core.geometry.camera import (
    MIN_DEPTH,
    VIEW_AZIMUTHS,
    CameraPose,
    PinholeCamera,
    look_at,
    placement_of,
    standard_view,
    view_azimuth,
)
from golf_tracking.core.geometry.errors import GeometryError
from golf_tracking.core.geometry.render import (
    CLUB_PART,
    Appearance,
    ClubPose,
    Ellipsoids,
    Lighting,
    Renderer,
    RenderResult,
    ellipsoid_bboxes,
    render,
)
from golf_tracking.core.geometry.so3 import (
    exp_so3,
    log_so3,
    matrix_to_quaternion,
    quaternion_to_matrix,
    slerp,
)

__all__ = [
    "CLUB_PART",
    "MIN_DEPTH",
    "VIEW_AZIMUTHS",
    "Appearance",
    "CameraPose",
    "ClubPose",
    "Ellipsoids",
    "GeometryError",
    "Lighting",
    "PinholeCamera",
    "RenderResult",
    "Renderer",
    "ellipsoid_bboxes",
    "exp_so3",
    "log_so3",
    "look_at",
    "matrix_to_quaternion",
    "placement_of",
    "quaternion_to_matrix",
    "render",
    "slerp",
    "standard_view",
    "view_azimuth",
]
