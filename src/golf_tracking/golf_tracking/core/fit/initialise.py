"""Where the track starts: candidate poses of the model's world frame for the first frame.

Without clicks: orientations of a camera at ``init_yaws`` azimuths about the model's vertical (level, or
pitched by ``camera_tilt`` when the scene gave it; :func:`camera_rotation`), each
placed so that the model's image (alpha = 0, at the first mu) covers the silhouette (or the 2-D joints):
depth from the model's image height vs the silhouette's, image position re-centred. ``root_override``
replaces the guesses when given. G is the pose of the model's world (``golfer``) frame in
``camera_optical``: translation (3,) m, rotation (3, 3).
"""

from __future__ import annotations

import numpy as np

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.poser import Poser
from golf_tracking.core.fit.window import FrameObservation
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.so3 import exp_so3

__all__ = [
    "LEVEL_FACE_ON",
    "camera_rotation",
    "camera_yaw",
    "place_root",
    "root_guesses",
    "rot_z",
    "tilt_of",
    "view_reference",
]

#: Camera-from-golfer rotation of a level face-on camera (looking along golfer +y); a camera at azimuth
#: theta (see core.geometry.camera: 90 deg = down-the-line) is ``LEVEL_FACE_ON @ rot_z(theta)``.
LEVEL_FACE_ON = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def rot_z(yaw: float) -> FloatArray:
    """(3, 3) rotation by ``yaw`` rad about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def camera_rotation(yaw: float, tilt: float = 0.0) -> FloatArray:
    """(3, 3) golfer -> camera rotation of a camera without roll at azimuth ``yaw`` rad (0 = face-on,
    pi/2 = down the line) whose optical axis is pitched ``tilt`` rad above the horizontal."""
    c, s = np.cos(tilt), np.sin(tilt)
    pitch = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    return pitch @ LEVEL_FACE_ON @ rot_z(yaw)


def camera_yaw(rotation: FloatArray) -> float:
    """Azimuth (rad, :func:`camera_rotation`'s ``yaw``) of the optical axis of a golfer -> camera
    rotation (3, 3): the heading of its horizontal part."""
    axis = np.asarray(rotation, dtype=np.float64)[2]
    return float(np.arctan2(axis[0], axis[1]))


def tilt_of(config: FitConfig) -> float:
    """The camera's pitch (rad) the fit assumes: the scene's (``camera_tilt``), else level."""
    return 0.0 if config.camera_tilt is None else float(config.camera_tilt)


def view_reference(fitted: FloatArray, guess: FloatArray, config: FitConfig) -> FloatArray:
    """(3, 3) G rotation the view prior holds after initialisation: the azimuth of the first frame's fit
    ``fitted`` (any azimuth, not the nearest guess; the guess's own when within ``init_yaw_snap`` of it,
    a tripod square to the line, since one frame's azimuth is noisier than that), without roll, pitched
    by the scene's tilt (:func:`tilt_of`)."""
    yaw, near = camera_yaw(fitted), camera_yaw(guess)
    if abs((yaw - near + np.pi) % (2 * np.pi) - np.pi) <= config.init_yaw_snap:
        yaw = near
    return camera_rotation(yaw, tilt_of(config))


def root_guesses(
    poser: Poser, camera: PinholeCamera, config: FitConfig, obs: FrameObservation, mu: float, log_scale: float
) -> list[tuple[FloatArray, FloatArray]]:
    """Candidate G (translation (3,) m, rotation (3, 3)) for the first frame ``obs`` at time ``mu`` and
    body scale exp(log_scale): ``config.root_override``, else one per ``config.init_yaws`` azimuth."""
    c = config
    if c.root_override is not None:
        g = np.asarray(c.root_override, dtype=np.float64)
        return [(g[:3], exp_so3(g[3:]))]
    out = []
    for k in range(c.init_yaws):
        rot = camera_rotation(2 * np.pi * k / c.init_yaws, tilt_of(c))
        out.append((place_root(poser, obs, mu, rot, camera, log_scale), rot))
    return out


def place_root(
    poser: Poser, obs: FrameObservation, mu: float, rot: FloatArray, cam: PinholeCamera, log_scale: float
) -> FloatArray:
    """G translation (3,) m that puts the model's image over the silhouette (or the joints) at ``rot``:
    depth from the image height of the model vs the silhouette's, then image position re-centred."""
    body = poser(
        np.zeros((1, poser.n_alpha)),
        np.array([mu]),
        np.zeros((1, 3)),
        rot[None],
        np.array([np.exp(log_scale)]),
    )
    nj = body.frames.shape[-3] if body.frames is not None else body.joints.shape[-2]
    rel = body.joints[0, :nj]
    if obs.sil_px.shape[0] >= 10:
        pts = obs.sil_px
    elif (obs.joint_conf > 0).sum() >= 2:
        pts = obs.joint_uv[obs.joint_conf > 0]
    else:
        pts = np.array([[cam.cx, cam.cy - 0.3 * cam.height], [cam.cx, cam.cy + 0.3 * cam.height]])
    v_lo, v_hi = np.percentile(pts[:, 1], [1, 99])
    u_lo, u_hi = np.percentile(pts[:, 0], [1, 99])
    h_px = max(v_hi - v_lo, 10.0)
    h_m = float(np.ptp(rel[:, 1]))
    t = np.array([0.0, 0.0, cam.fy * h_m / h_px])
    for _ in range(4):  # perspective: re-centre and re-scale at the current depth
        uv = cam.project(rel + t)
        du = 0.5 * (u_lo + u_hi) - 0.5 * (uv[:, 0].max() + uv[:, 0].min())
        dv = 0.5 * (v_lo + v_hi) - 0.5 * (uv[:, 1].max() + uv[:, 1].min())
        t[0] += du * t[2] / cam.fx
        t[1] += dv * t[2] / cam.fy
        t[2] *= np.ptp(cam.project(rel + t)[:, 1]) / h_px
    return t
