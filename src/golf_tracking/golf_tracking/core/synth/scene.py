"""Seeded outdoor-like background for the synthetic golf videos, seen through the actual camera.

The static plate is ray-cast in the ``golfer`` world frame: a ground plane z = 0 (mown grass with
perspective-correct multi-scale texture and mowing stripes), a sky above the horizon (gradient plus soft
clouds), a tree line on the horizon and a few trees and a bag stand around the golfer (ellipsoids drawn
with :class:`golf_tracking.core.geometry.render.Renderer`). The scene is deliberately not static:

* a person walking far away across the view and a flag fluttering on a pin (the moving distractors,
  placed relative to the camera so every view azimuth sees them);
* slow illumination drift (a global gain ``1 + a sin(2 pi t / P + phi)``), applied to the whole frame
  as a passing cloud would;
* sensor noise: zero-mean Gaussian, standard deviation ``noise`` grey levels (8-bit), per pixel and
  channel, drawn from a seeded bank with random offsets (cheap enough for real time).

The clean plate (:attr:`Scene.plate`) is the static scene at gain 1 without distractors or noise: what
``/camera/background`` carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from golf_tracking.core.arrays import FloatArray
from golf_tracking.core.geometry.camera import CameraPose, PinholeCamera
from golf_tracking.core.geometry.render import Appearance, Ellipsoids, Lighting, Renderer
from golf_tracking.core.synth.errors import SynthError

__all__ = ["SUN_DIRECTION", "Scene", "SceneConfig", "golfer_appearance"]


@dataclass(frozen=True)
class SceneConfig:
    """Scene options. ``noise``: sensor noise std, grey levels (0 = none); ``drift``: relative amplitude
    of the illumination drift; ``drift_period``: s; ``distractors``: draw the walker and the flag."""

    seed: int = 0
    noise: float = 2.0
    drift: float = 0.04
    drift_period: float = 7.0
    distractors: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.noise) and 0.0 <= self.noise <= 50.0):
            raise SynthError(f"noise level must be in [0, 50] grey levels, got {self.noise}")
        if not (math.isfinite(self.drift) and 0.0 <= self.drift < 0.5):
            raise SynthError(f"illumination drift must be in [0, 0.5), got {self.drift}")
        if not self.drift_period > 0:
            raise SynthError(f"drift period must be positive, got {self.drift_period}")


def _value_noise(rng: np.random.Generator, n: int = 256) -> NDArray[np.float32]:
    """(n, n) float32 smooth-ish noise in [-1, 1] that wraps around (for BORDER_WRAP lookups)."""
    base = rng.uniform(-1.0, 1.0, (n, n)).astype(np.float32)
    tiled = np.tile(base, (3, 3))  # blur a 3x3 tiling so the centre tile wraps seamlessly
    return np.ascontiguousarray(cv2.GaussianBlur(tiled, (0, 0), 1.0)[n : 2 * n, n : 2 * n] * 2.5)


def _sample(table: NDArray[np.float32], x: FloatArray, y: FloatArray, cell: float) -> FloatArray:
    """Bilinear wrap-around lookup of ``table`` at world coordinates / cell."""
    n = table.shape[0]
    mx = np.mod(x / cell, n).astype(np.float32)
    my = np.mod(y / cell, n).astype(np.float32)
    return cv2.remap(table, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP).astype(np.float64)


class Scene:
    """Background for one camera: the static plate plus per-frame distractors, drift and noise.

    ``camera``/``pose``: intrinsics and world -> camera extrinsics. Use :meth:`background` for the
    frame's background before the golfer is drawn and :meth:`finish` afterwards.
    """

    def __init__(self, camera: PinholeCamera, pose: CameraPose, config: SceneConfig | None = None) -> None:
        self.camera = camera
        self.pose = pose
        self.config = config if config is not None else SceneConfig()
        rng = np.random.default_rng([self.config.seed, 7])
        self._drift_phase = float(rng.uniform(0, 2 * math.pi))
        self._renderer = Renderer(
            camera, Lighting(direction=tuple(pose.rotation @ _SUN)), seed=self.config.seed + 11
        )
        self.plate = self._static_plate(rng)
        self._place_distractors(rng)
        h, w = camera.height, camera.width
        self._pad = 32
        self._noise_bank = (
            [
                np.clip(
                    np.round(rng.standard_normal((h + self._pad, w + self._pad, 3)) * self.config.noise),
                    -127,
                    127,
                ).astype(np.int16)
                for _ in range(3)
            ]
            if self.config.noise > 0
            else []
        )
        # sign-flipped copies double the bank for free at run time
        self._noise_bank += [np.negative(b) for b in self._noise_bank]
        self._noise_rng = np.random.default_rng([self.config.seed, 8])

    # -- static plate -----------------------------------------------------------------------------
    def _static_plate(self, rng: np.random.Generator) -> NDArray[np.uint8]:
        cam, pose = self.camera, self.pose
        rays_c = cam.rays(cam.pixel_grid())
        d = rays_c @ pose.rotation  # world directions (H, W, 3)
        eye = pose.center
        img = np.zeros((cam.height, cam.width, 3))
        # sky: gradient with elevation, soft clouds from direction-based noise
        elev = np.arcsin(np.clip(d[..., 2], -1.0, 1.0))
        azim = np.arctan2(d[..., 1], d[..., 0])
        horizon = np.array([235.0, 222.0, 205.0])
        zenith = np.array([205.0, 150.0, 90.0])
        sk = np.clip(elev / 0.6, 0.0, 1.0)[..., None]
        sky = horizon * (1 - sk) + zenith * sk
        clouds = _value_noise(rng, 128)
        cl = _sample(clouds, azim * 40.0, np.maximum(elev, 0.0) * 90.0, 1.0)
        cl = np.clip(cl * 0.8 + 0.2, 0.0, 1.0)[..., None] * np.clip(elev / 0.05, 0.0, 1.0)[..., None]
        sky = sky * (1 - 0.6 * cl) + np.array([245.0, 245.0, 245.0]) * 0.6 * cl
        img[:] = sky
        # tree line: irregular band a few degrees above the horizon
        prof = _value_noise(rng, 64)
        tl_h = 0.035 + 0.018 * _sample(prof, azim * 20.0, np.zeros_like(azim), 1.0)
        trees = (elev < tl_h) & (elev > -0.02)
        leaf = _value_noise(rng, 256)
        tt = 0.8 + 0.2 * _sample(leaf, azim * 400.0, elev * 400.0, 1.0)
        img[trees] = np.array([45.0, 85.0, 55.0])[None, :] * tt[trees][:, None]
        # ground plane z = 0
        down = d[..., 2] < -1e-4
        t = np.where(down, -eye[2] / np.where(down, d[..., 2], -1.0), np.inf)
        tz = np.where(down, t, 0.0)
        gx = eye[0] + tz * d[..., 0]
        gy = eye[1] + tz * d[..., 1]
        dist = np.where(down, np.hypot(gx - eye[0], gy - eye[1]), np.inf)
        fine = _value_noise(rng, 256)
        coarse = _value_noise(rng, 256)
        g_fine = _sample(fine, gx, gy, 0.012)
        g_mid = _sample(fine, gy, gx, 0.09)
        g_coarse = _sample(coarse, gx, gy, 0.8)
        # fade the fine scale out where a pixel covers several texture cells (avoids aliasing far away)
        footprint = np.where(down, t / cam.fx, 1.0)
        w_fine = np.clip(1.5 - footprint / 0.012, 0.0, 1.0)
        stripes = np.where(np.mod(np.floor((gx - 0.7) / 3.0), 2) == 0, 1.06, 0.94)
        tex = 1.0 + 0.12 * w_fine * g_fine + 0.08 * g_mid + 0.1 * g_coarse
        grass = np.array([55.0, 140.0, 75.0])[None, None, :] * (tex * stripes)[..., None]
        haze = np.clip((dist - 30.0) / 120.0, 0.0, 0.8)[..., None]
        ground = grass * (1 - haze) + horizon * haze
        gmask = down & (~trees | (dist < 80.0))
        img[gmask] = ground[gmask]
        plate = np.clip(img, 0, 255).astype(np.uint8)
        # a few static objects around the golfer (ellipsoids in the world)
        objs = self._static_objects(rng)
        if objs is not None:
            ell, app = objs
            plate = self._renderer.render(ell, app, plate).image
        return plate

    def _to_camera(
        self, centers: FloatArray, radii: FloatArray, colors: FloatArray, tex: float
    ) -> tuple[Ellipsoids, Appearance] | None:
        rot = np.broadcast_to(np.eye(3), (len(centers), 3, 3))
        cc = self.pose.world_to_camera(centers)
        ok = cc[:, 2] - radii.max(axis=1) > 0.3
        if not ok.any():
            return None
        ell = Ellipsoids(cc[ok], self.pose.rotate_to_camera(rot[ok]), radii[ok])
        k = int(ok.sum())
        return ell, Appearance(colors[ok], np.full(k, tex), np.zeros(k), cell=0.3)

    def _static_objects(self, rng: np.random.Generator) -> tuple[Ellipsoids, Appearance] | None:
        centers, radii, colors = [], [], []
        for _ in range(9):  # trees in a ring 18..40 m away
            a = rng.uniform(0, 2 * math.pi)
            r = rng.uniform(18.0, 40.0)
            x, y = r * math.cos(a), r * math.sin(a)
            hgt = rng.uniform(5.0, 9.0)
            centers += [(x, y, hgt * 0.3), (x, y, hgt * 0.7)]
            radii += [(0.25, 0.25, hgt * 0.3), (hgt * 0.3, hgt * 0.3, hgt * 0.35)]
            g = rng.uniform(0.8, 1.2)
            colors += [(40.0, 60.0, 85.0), (40.0 * g, 95.0 * g, 50.0 * g)]
        # a golf bag standing 2.5 m behind the golfer's back, slightly off to the side
        centers.append((-2.6, 3.0, 0.45))
        radii.append((0.13, 0.13, 0.45))
        colors.append((40.0, 40.0, 150.0))
        return self._to_camera(np.array(centers), np.array(radii), np.array(colors), 0.15)

    # -- distractors ------------------------------------------------------------------------------
    def _place_distractors(self, rng: np.random.Generator) -> None:
        # axes of the camera's view projected on the ground: forward f, right r
        fwd = self.pose.rotation[2].copy()
        fwd[2] = 0.0
        fwd /= max(np.linalg.norm(fwd), 1e-9)
        right = self.pose.rotation[0].copy()
        right[2] = 0.0
        right /= max(np.linalg.norm(right), 1e-9)
        eye = self.pose.center * np.array([1.0, 1.0, 0.0])
        dist = rng.uniform(22.0, 30.0)
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        self._walk_origin = eye + fwd * dist - sign * right * rng.uniform(4.0, 8.0)
        self._walk_dir = sign * right
        self._walk_speed = rng.uniform(1.1, 1.5)
        self._walker_color = rng.uniform(60, 200, 3)
        self._flag_pos = eye + fwd * rng.uniform(35.0, 45.0) + right * rng.uniform(5.0, 10.0)
        self._flag_phase = rng.uniform(0, 2 * math.pi)

    def _distractors(self, t: float) -> tuple[Ellipsoids, Appearance] | None:
        p = self._walk_origin + self._walk_dir * (self._walk_speed * t)
        bob = 0.03 * abs(math.sin(2 * math.pi * 0.9 * t))
        swing = 0.15 * math.sin(2 * math.pi * 0.9 * t)
        w = self._walk_dir
        centers = [
            p + (0, 0, 1.15 + bob),  # torso
            p + (0, 0, 1.62 + bob),  # head
            p + w * swing + (0, 0, 0.45),  # legs
            p - w * swing + (0, 0, 0.45),
        ]
        radii = [(0.2, 0.2, 0.33), (0.11, 0.11, 0.13), (0.09, 0.09, 0.45), (0.09, 0.09, 0.45)]
        colors = [self._walker_color, (120.0, 150.0, 200.0), (60.0, 50.0, 45.0), (60.0, 50.0, 45.0)]
        # flagstick + a flag that flutters (its width and offset oscillate)
        f = self._flag_pos
        flut = 0.5 + 0.5 * math.sin(2 * math.pi * 1.7 * t + self._flag_phase)
        centers += [f + (0, 0, 1.1), f + (0.25 + 0.05 * flut, 0.0, 2.05)]
        radii += [(0.02, 0.02, 1.1), (0.25 + 0.05 * flut, 0.02 + 0.08 * flut, 0.15)]
        colors += [(230.0, 230.0, 230.0), (40.0, 40.0, 220.0)]
        return self._to_camera(np.array(centers), np.array(radii), np.array(colors, dtype=np.float64), 0.05)

    # -- per frame --------------------------------------------------------------------------------
    def gain(self, t: float) -> float:
        """Illumination gain at time t (s)."""
        c = self.config
        return 1.0 + c.drift * math.sin(2 * math.pi * t / c.drift_period + self._drift_phase)

    def background(self, t: float) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 BGR background at time t (s): plate + distractors, before drift and noise."""
        if not self.config.distractors:
            return self.plate.copy()
        d = self._distractors(t)
        if d is None:
            return self.plate.copy()
        return self._renderer.render(d[0], d[1], self.plate).image

    def finish(self, image: NDArray[np.uint8], t: float) -> NDArray[np.uint8]:
        """Apply the illumination drift and the sensor noise at time t (s) to a rendered frame."""
        out = cv2.convertScaleAbs(image, alpha=self.gain(t)) if self.config.drift > 0 else image.copy()
        if self._noise_bank:
            r = self._noise_rng
            bank = self._noise_bank[int(r.integers(len(self._noise_bank)))]
            dy, dx = (int(x) for x in r.integers(0, self._pad, 2))
            n = bank[dy : dy + self.camera.height, dx : dx + self.camera.width]
            out = cv2.add(out, n, dtype=cv2.CV_8U)
        return np.asarray(out, dtype=np.uint8)


#: Sun direction in the world (toward the light): high, from behind the face-on camera's left.
_SUN = np.array([-0.35, -0.55, 0.76]) / np.linalg.norm([-0.35, -0.55, 0.76])
SUN_DIRECTION: FloatArray = _SUN


# BGR colours per body region; textures give the WSL tracker something to hold on to
_REGION_STYLE: dict[str, tuple[tuple[float, float, float], float, float]] = {
    "skin": ((120.0, 155.0, 205.0), 0.03, 0.0),
    "shirt": ((170.0, 95.0, 45.0), 0.10, 9.0),
    "trousers": ((70.0, 70.0, 80.0), 0.10, 0.0),
    "shoe": ((235.0, 235.0, 235.0), 0.05, 0.0),
}


def _region(name: str) -> str:
    n = name.lower()
    if "head" in n or "neck" in n or "hand" in n or "wrist" in n or "forearm" in n or "elbow" in n:
        return "skin"
    if "toe" in n or "foot" in n or "ankle" in n:
        return "shoe"
    if "knee" in n or "hip" in n or "thigh" in n or "shin" in n or "pelvis" in n or "leg" in n:
        return "trousers"
    return "shirt"


def golfer_appearance(part_names: tuple[str, ...], seed: int) -> Appearance:
    """Appearance for named body parts (colour by region, seeded slight colour jitter)."""
    rng = np.random.default_rng([seed, 5])
    jitter = rng.uniform(0.85, 1.15, 3)
    colors, tex, stripes = [], [], []
    for n in part_names:
        c, t, s = _REGION_STYLE[_region(n)]
        colors.append(np.asarray(c) * (jitter if _region(n) in ("shirt", "trousers") else 1.0))
        tex.append(t)
        stripes.append(s)
    return Appearance(np.clip(np.array(colors), 0, 255), np.array(tex), np.array(stripes), seed=seed)
