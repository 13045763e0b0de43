"""WSL robust online appearance tracker (head, knees, ankles).

Written from Jepson, Fleet & El-Maraghi, "Robust Online Appearance Models for Visual Tracking",
IEEE Transactions on Pattern Analysis and Machine Intelligence 25(10):1296-1311, 2003.

The appearance of a patch is the vector of phases of complex band-pass filter responses
(:mod:`golf_tracking.core.joints.filters`) sampled on a grid of template points, at every level of a
small image pyramid; the responses of each region of interest are computed in demodulated form on a
coarser grid (:func:`~golf_tracking.core.joints.filters.filter_regions_demodulated`: smaller inverse
transforms, better interpolation). Every datum ``d`` (one filter at one template point) has its own three-part
mixture:

* **W** (wandering): ``N(d; d_{t-1}, sigma_w^2)``, explains the data from the previous frame alone;
* **S** (stable): ``N(d; mu_s, sigma_s^2)``, slowly varying, the memory of the patch;
* **L** (lost): uniform on ``[-pi, pi)``, outliers such as occluders.

Ownership probabilities are computed per datum (E-step); mixing weights ``m`` and the stable mean
and variance are updated online with an exponential forgetting factor ``alpha`` (the online EM of the
paper); phase differences are always wrapped. The motion of the patch, a similarity warp
``p = t + A q`` with ``A = [[1 + a, -b], [b, 1 + a]]`` (translation, rotation and scale) mapping
template offsets ``q`` to image points ``p``, is found by maximising the data likelihood with
EM-style reweighted Gauss-Newton steps on the linearised phase constraints (phase gradient times
displacement), coarse to fine over the pyramid, under weak priors (motion, frame-to-frame change,
scale and rotation relative to the initial patch) and a hard bound on the scale (a joint keeps its
size in the image). The stable component dominates the motion estimate (the wandering term's weight
is 0 by default); data whose amplitude is small or whose phase gradient is far from the filter tuning
(near phase singularities) are ignored, as in the paper, and so are data that match a clean
background plate when one is given (:meth:`WSLTracker.set_background`).

Confidence of a track = amplitude-weighted stable ownership of the finest-level data. A track whose
data likelihood (relative to the uniform density) or confidence stays low for several frames, or
whose warp degenerates, is flagged lost; a lost track is re-acquired by searching a neighbourhood
with the frozen stable template (phase correlation at the coarsest level) and accepted when the
refined track is confident again. :class:`~golf_tracking.core.joints.multi_joint.MultiJointTracker`
names the patches and reports a joint declared hidden at initialisation (its patch shows a nearer
joint) as occluded while the patches still coincide.

This module holds the tracker itself; its parts are the settings (:mod:`.wsl_config`), the frames and
regions (:mod:`.frames`), the pyramid levels and model state (:mod:`.levels`), the observations
(:mod:`.observation`), the mixture and its EM update (:mod:`.mixture`), the Gauss-Newton motion
(:mod:`.motion`) and the re-acquisition search (:mod:`.search`), all in ``golf_tracking.core.joints``.

Coordinates: image pixels ``(u, v) = (x, y)``, u right, v down, origin at the centre of the top-left
pixel, float64 px. Images: ``(H, W)`` grey or ``(H, W, 3)`` BGR, uint8 or float.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from golf_tracking.core.arrays import BoolArray, FloatArray
from golf_tracking.core.joints.frames import Frame, crop_source, to_gray
from golf_tracking.core.joints.levels import PatchState, PyramidLevel
from golf_tracking.core.joints.mixture import update_model
from golf_tracking.core.joints.motion import MotionSolver
from golf_tracking.core.joints.observation import Observer
from golf_tracking.core.joints.search import search_template
from golf_tracking.core.joints.wsl_config import WSLConfig

__all__ = ["PatchEstimates", "WSLTracker"]


@dataclass(frozen=True)
class PatchEstimates:
    """One frame's result for ``J`` patches.

    ``center`` (J, 2) float64 px (NaN when lost or never initialised), ``scale`` (J,) and
    ``rotation`` (J,) rad of the warp relative to the initial patch, ``confidence`` (J,) in [0, 1]
    (0 when lost), ``log_likelihood`` (J,) mean log mixture density per reliable datum relative to the
    lost (uniform) density, ``lost`` (J,) bool (also True for never-initialised patches).
    """

    center: FloatArray
    scale: FloatArray
    rotation: FloatArray
    confidence: FloatArray
    log_likelihood: FloatArray
    lost: BoolArray



class WSLTracker:
    """Tracks ``n_patches`` image patches with the WSL mixture model, vectorised over patches.

    Call :meth:`initialize` with the patch centres, then :meth:`track` once per frame.
    """

    def __init__(self, n_patches: int = 1, config: WSLConfig | None = None) -> None:
        if n_patches < 1:
            raise ValueError(f"n_patches must be >= 1, got {n_patches}")
        self.config = config or WSLConfig()
        c = self.config
        self.n_patches = n_patches
        self._levels = [
            PyramidLevel(lv, c, c.search_margin_px if lv == c.n_levels - 1 else 2.0 * 2**lv, n_patches)
            for lv in range(c.n_levels)
        ]
        self._theta = np.zeros((n_patches, 4))  # (tx, ty, a, b) per patch
        self._velocity = np.zeros((n_patches, 2))
        self._active = np.zeros(n_patches, bool)
        self._lost = np.zeros(n_patches, bool)
        self._low_count = np.zeros(n_patches, np.int64)
        self._last_good = np.zeros((n_patches, 2))
        self._image_shape = (0, 0)
        self._observer = Observer(c)
        self._solver = MotionSolver(c, self._observer)


    @property
    def active(self) -> BoolArray:
        """(J,) bool: patch has been initialised."""
        return self._active.copy()

    @property
    def lost(self) -> BoolArray:
        """(J,) bool: patch is currently flagged lost."""
        return self._lost.copy()

    def set_background(self, image: npt.NDArray[np.generic] | None) -> None:
        """Use a clean background plate (same size as the frames) to ignore static scene data.

        A datum whose filter response matches the plate's at the same image point (phase within
        ``background_phase_tolerance``, log amplitude ratio within ``background_amplitude_tolerance``)
        belongs to the static background seen through the patch (e.g. grass beside a knee): it is
        left out of the motion estimate and of the stable model, so the patch cannot stick to the
        scene. ``None`` switches this off.
        """
        if image is None:
            self._observer.set_background(None)
            return
        gray = to_gray(image)
        if self._active.any() and gray.shape != self._image_shape:
            raise ValueError(f"background size {gray.shape} differs from the frames' {self._image_shape}")
        self._observer.set_background(gray)

    # ----------------------------------------------------------------------------------------------
    def initialize(self, image: npt.NDArray[np.generic], centers: npt.ArrayLike) -> None:
        """(Re)start tracks at ``centers`` (J, 2) px in ``image``; rows with NaN are left unchanged."""
        ctr = np.asarray(centers, dtype=np.float64)
        if ctr.shape != (self.n_patches, 2):
            raise ValueError(f"centers must have shape ({self.n_patches}, 2), got {ctr.shape}")
        src = crop_source(image)
        h, w = src.shape[:2]
        if self._active.any() and (h, w) != self._image_shape:
            raise ValueError(f"image size {(h, w)} differs from the tracked {self._image_shape}")
        self._image_shape = (h, w)
        given = np.all(np.isfinite(ctr), axis=1)
        outside = given & ~((ctr[:, 0] >= 0) & (ctr[:, 0] <= w - 1) & (ctr[:, 1] >= 0) & (ctr[:, 1] <= h - 1))
        if outside.any():
            raise ValueError(f"initial centres {ctr[outside].tolist()} are outside the {w}x{h} image")
        idx = np.flatnonzero(given)
        if not len(idx):
            return
        c = self.config
        theta = np.zeros((len(idx), 4))
        theta[:, :2] = ctr[idx]
        for lv in self._levels:
            obs = self._observer.observe(lv, self._observer.region(src, lv, theta[:, :2]), theta)
            shape = obs.phase.shape
            bg = obs.background if obs.background is not None else np.zeros(shape, bool)
            lv.put(idx, PatchState(obs.phase, np.full(shape, c.sigma_stable_init**2),
                                   np.broadcast_to(np.array(c.mix_init)[:, None, None, None], (3,) + shape),
                                   obs.phase, obs.ok, obs.amp * obs.ok, bg))
        self._theta[idx] = theta
        self._velocity[idx] = 0.0
        self._active[idx] = True
        self._lost[idx] = False
        self._low_count[idx] = 0
        self._last_good[idx] = ctr[idx]

    def _degenerate(self, theta: FloatArray) -> BoolArray:
        """(K,) bool: warp not finite or its centre beyond a patch radius off the frame."""
        h, w = self._image_shape
        r = self.config.patch_radius_px
        bad: BoolArray = (~np.all(np.isfinite(theta), axis=1)
                          | (theta[:, 0] < -r) | (theta[:, 1] < -r) | (theta[:, 0] > w - 1 + r)
                          | (theta[:, 1] > h - 1 + r))
        return bad

    def track(self, image: npt.NDArray[np.generic]) -> PatchEstimates:
        """Estimate every active patch in the next frame and update the appearance models."""
        if not self._active.any():
            raise RuntimeError("WSLTracker.track called before initialize")
        src = crop_source(image)
        if src.shape[:2] != self._image_shape:
            raise ValueError(f"image size {src.shape[:2]} differs from the initial {self._image_shape}")
        c = self.config
        nj = self.n_patches
        conf = np.zeros(nj)
        loglik = np.zeros(nj)
        idx = np.flatnonzero(self._active & ~self._lost)
        if len(idx):
            states = [lv.take(idx) for lv in self._levels]
            prior = self._theta[idx].copy()
            prior[:, :2] += c.velocity_damping * self._velocity[idx]
            theta, fits = self._solver.motion(src, self._levels, states, prior, prior)
            bad = self._degenerate(theta)
            theta[bad] = self._theta[idx][bad]
            k_conf, k_ll = update_model(self._levels, states, fits, theta, self._observer, c, learn=True)
            good = idx[~bad]
            for lv, st in zip(self._levels, states):
                if len(good) == nj:  # every patch updated: the new arrays are the state
                    lv.state = st
                    continue
                sub = PatchState(st.mu[~bad], st.var[~bad], st.mix[:, ~bad], st.prev[~bad],
                                 st.prev_ok[~bad], st.amp_ref[~bad], st.bg[~bad])
                lv.put(good, sub)
            self._velocity[good] = theta[~bad, :2] - self._theta[good, :2]
            self._theta[good] = theta[~bad]
            conf[idx] = np.where(bad, 0.0, k_conf)
            loglik[idx] = k_ll
            # Low stable ownership or a likelihood no better than the lost (uniform) density.
            low = (conf[idx] < c.lost_confidence) | (loglik[idx] < c.lost_log_likelihood)
            self._low_count[idx] = np.where(low, self._low_count[idx] + 1, 0)
            self._lost[idx] = bad | (self._low_count[idx] >= c.lost_frames)
            self._last_good[idx[~low]] = self._theta[idx[~low], :2]
        for j in np.flatnonzero(self._active & self._lost):
            if j in idx:
                continue  # lost in this frame: re-acquisition starts with the next one
            conf[j], loglik[j] = self._reacquire(src, int(j))
        center = np.where((self._active & ~self._lost)[:, None], self._theta[:, :2], np.nan)
        conf = np.where(self._active & ~self._lost, conf, 0.0)
        scale = np.hypot(1.0 + self._theta[:, 2], self._theta[:, 3])
        rot = np.arctan2(self._theta[:, 3], 1.0 + self._theta[:, 2])
        return PatchEstimates(center, scale, rot, conf, loglik, self._lost | ~self._active)

    # ----------------------------------------------------------------------------------------------
    def search(self, image: npt.NDArray[np.generic], patch: int, center: npt.ArrayLike,
               radius_px: float) -> tuple[FloatArray, float]:
        """Best translation of patch ``patch``'s stable template within ``radius_px`` of ``center``.

        Phase correlation at the coarsest level: score = sum of ``m_s a cos(phase - mu_s)`` over the
        template divided by ``sum m_s a`` (``a`` the datum's reference amplitude), in [-1, 1].
        Returns ``(center (2,) px, score)``.
        """
        if not self._active[patch]:
            raise ValueError(f"patch {patch} has not been initialised")
        ctr = np.asarray(center, dtype=np.float64).reshape(1, 2)
        return search_template(crop_source(image), self._levels[-1], patch, ctr, radius_px, self.config)

    def _reacquire(self, src: Frame, j: int) -> tuple[float, float]:
        """Try to re-acquire lost patch ``j``; returns (confidence, loglik), 0 if still lost."""
        c = self.config
        best, score = self.search(src, j, self._last_good[j], c.reacquire_radius_px)
        if score < c.reacquire_score:
            return 0.0, 0.0
        idx = np.array([j])
        states = [lv.take(idx) for lv in self._levels]
        start = self._theta[idx].copy()
        start[0, :2] = best
        theta, fits = self._solver.motion(src, self._levels, states, start, start)
        if self._degenerate(theta)[0]:
            return 0.0, 0.0
        conf, loglik = update_model(self._levels, states, fits, theta, self._observer, c, learn=False)
        if conf[0] < c.reacquire_confidence or loglik[0] < c.reacquire_log_likelihood:
            return 0.0, float(loglik[0])
        conf, loglik = update_model(self._levels, states, fits, theta, self._observer, c, learn=True)
        for lv, st in zip(self._levels, states):
            lv.put(idx, st)
        self._theta[j] = theta[0]
        self._velocity[j] = 0.0
        self._lost[j] = False
        self._low_count[j] = 0
        self._last_good[j] = theta[0, :2]
        return float(conf[0]), float(loglik[0])

