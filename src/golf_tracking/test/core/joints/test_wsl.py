"""Tests of the WSL robust online appearance tracker on textured synthetic patches."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from golf_msgs_py.types import Keypoints
from golf_tracking.core.config import settings_of
from golf_tracking.core.joints import FilterBankConfig, MultiJointTracker, WSLConfig, WSLTracker, to_gray
from golf_tracking.evaluation.joints2d import joint_metrics

H, W = 240, 320
CENTER = np.array([160.0, 120.0])


def _texture(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.random((H, W)).astype(np.float32), (0, 0), 2.0)
    return 128.0 + 40.0 * (tex - tex.mean()) / tex.std()


def _warp(img: np.ndarray, t: tuple[float, float], angle: float = 0.0, scale: float = 1.0) -> np.ndarray:
    """Image of ``img`` rotated by ``angle`` (rad, image x toward y), scaled about CENTER, shifted by t."""
    c, s = scale * np.cos(angle), scale * np.sin(angle)
    m = np.array([[c, -s, 0.0], [s, c, 0.0]])
    m[:, 2] = CENTER + np.asarray(t) - m[:, :2] @ CENTER
    return cv2.warpAffine(img.astype(np.float32), m, (W, H), flags=cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_REFLECT)


@pytest.mark.parametrize(
    ("t", "angle", "scale"),
    [((3.3, -2.1), 0.0, 1.0), ((0.4, 0.7), 0.08, 1.0), ((0.0, 0.0), 0.0, 1.08), ((5.5, 4.2), -0.05, 0.95)],
)
def test_recovers_similarity_warp_subpixel(t: tuple[float, float], angle: float, scale: float) -> None:
    base = _texture()
    tr = WSLTracker(1)
    tr.initialize(base, CENTER[None])
    est = tr.track(_warp(base, t, angle, scale))
    np.testing.assert_allclose(est.center[0], CENTER + t, atol=0.15)
    assert est.rotation[0] == pytest.approx(angle, abs=0.01)
    assert est.scale[0] == pytest.approx(scale, abs=0.01)
    assert not est.lost[0]


def test_vectorised_patches_are_independent() -> None:
    base = _texture(1)
    centers = np.array([[60.0, 60.0], [160.0, 120.0], [250.0, 180.0]])
    tr = WSLTracker(3)
    tr.initialize(base, centers)
    est = tr.track(_warp(base, (2.0, -1.5)))
    # A pure shift of the image moves every patch by the same amount.
    np.testing.assert_allclose(est.center, centers + [2.0, -1.5], atol=0.15)


def test_long_sequence_drift_free() -> None:
    base = _texture(2)
    tr = WSLTracker(1)
    tr.initialize(base, CENTER[None])
    for k in range(1, 31):
        t = (0.6 * k, 0.25 * k)
        est = tr.track(_warp(base, t, 0.003 * k))
    np.testing.assert_allclose(est.center[0], CENTER + t, atol=0.2)
    assert est.confidence[0] > 0.6  # the stable component has taken over


def test_occluder_passes_over_patch_and_track_returns() -> None:
    base = _texture(3)
    tr = WSLTracker(1)
    tr.initialize(base, CENTER[None])
    errs, confs = [], []
    rows = np.arange(H)[:, None]
    for k in range(1, 60):
        t = (0.3 * k, 0.1 * k)
        img = _warp(base, t)
        if 15 <= k <= 40:  # a textured 16 px bar sweeps across the patch
            x0 = int(120 + (k - 15) * 3)
            img[:, x0:x0 + 16] = 60.0 + 30.0 * np.sin(rows / 3.0)
        est = tr.track(img)
        errs.append(np.linalg.norm(est.center[0] - CENTER - t))
        confs.append(est.confidence[0])
    errs_a = np.array(errs)
    confs_a = np.array(confs)
    assert errs_a.max() < 3.0  # the bar covers up to 2/3 of the patch
    assert errs_a[-10:].max() < 0.15
    # Ownership moves away from the stable component under the occluder and comes back.
    assert confs_a[20:35].min() < 0.75 * confs_a[5:12].mean()
    assert confs_a[-5:].mean() > 0.8


def test_illumination_change_is_ignored() -> None:
    base = _texture(4)
    tr = WSLTracker(1)
    tr.initialize(base, CENTER[None])
    for k in range(1, 31):
        t = (0.5 * k, -0.2 * k)
        gain = 1.0 + 0.04 * k  # contrast up 2.2x, brightness ramp, plus a lighting gradient
        ramp = np.linspace(0.0, 30.0, W)[None, :]
        est = tr.track(gain * _warp(base, t) - 2.0 * k + ramp)
    np.testing.assert_allclose(est.center[0], CENTER + t, atol=0.2)
    assert est.confidence[0] > 0.6


def test_full_occlusion_flags_lost_then_reacquires() -> None:
    base = _texture(5)
    cfg = WSLConfig(lost_frames=3)
    tr = WSLTracker(1, cfg)
    tr.initialize(base, CENTER[None])
    for _ in range(10):  # let the stable component build up
        tr.track(base)
    rng = np.random.default_rng(9)
    lost_seen = False
    for _ in range(8):  # a fresh random texture over the whole patch region
        img = base.copy()
        img[80:160, 110:210] = 128.0 + 40.0 * rng.standard_normal((80, 100))
        est = tr.track(cv2.GaussianBlur(img, (0, 0), 1.0))
        lost_seen |= bool(est.lost[0])
    assert lost_seen
    assert np.isnan(est.center[0]).all() and est.confidence[0] == 0.0
    shifted = _warp(base, (6.0, -4.0))
    est = tr.track(shifted)
    assert not est.lost[0]
    np.testing.assert_allclose(est.center[0], CENTER + (6.0, -4.0), atol=0.3)


def test_search_finds_template_translation() -> None:
    base = _texture(6)
    tr = WSLTracker(1)
    tr.initialize(base, CENTER[None])
    best, score = tr.search(_warp(base, (-9.0, 7.0)), 0, CENTER, 20.0)
    np.testing.assert_allclose(best, CENTER + (-9.0, 7.0), atol=1.01)
    assert score > 0.8
    _, bad = tr.search(_texture(7), 0, CENTER, 20.0)
    assert bad < 0.5 * score


def test_bad_input() -> None:
    tr = WSLTracker(2)
    with pytest.raises(RuntimeError, match="before initialize"):
        tr.track(_texture())
    with pytest.raises(ValueError, match="shape"):
        tr.initialize(_texture(), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="outside"):
        tr.initialize(_texture(), np.array([[10.0, 10.0], [400.0, 10.0]]))
    tr.initialize(_texture(), np.array([[50.0, 50.0], [np.nan, np.nan]]))
    est = tr.track(_texture())
    assert est.lost[1] and np.isnan(est.center[1]).all()  # uninitialised patch reports nothing
    with pytest.raises(ValueError, match="differs"):
        tr.track(np.zeros((100, 100), np.float32))
    with pytest.raises(ValueError, match="background size"):
        tr.set_background(np.zeros((100, 100), np.float32))
    with pytest.raises(ValueError, match="WSLConfig: forgetting"):
        WSLConfig(forgetting=1.5)
    with pytest.raises(ValueError, match="image"):
        to_gray(np.zeros((4, 4, 2)))


def test_multi_joint_tracker_names_and_bgr_input() -> None:
    base = _texture(8).clip(0, 255).astype(np.uint8)
    bgr = cv2.cvtColor(base, cv2.COLOR_GRAY2BGR)
    names = ("head", "left_knee")
    mt = MultiJointTracker(names)
    assert not mt.initialized
    mt.initialize(bgr, np.array([[100.0, 80.0], [200.0, 150.0]]))
    obs = mt.step(cv2.cvtColor(_warp(base, (1.5, 1.0)).clip(0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR))
    assert obs.names == names
    np.testing.assert_allclose(obs.uv, [[101.5, 81.0], [201.5, 151.0]], atol=0.2)
    assert obs.confidence.shape == (2,) and not obs.lost.any()
    with pytest.raises(ValueError, match="unique"):
        MultiJointTracker(("a", "a"))


def test_background_plate_keeps_patch_on_moving_object() -> None:
    """A patch on the edge of a weakly textured object moving over a static textured scene sticks to
    the scene without the plate; with it, the scene's data are ignored and the patch follows."""
    bg = _texture(11)
    fg = _texture(12) * 0.2 + 40.0
    xs = np.arange(W, dtype=np.float64)[None, :]

    def frame(k: int) -> np.ndarray:
        x0 = 100.0 + 0.6 * k
        moved = _warp(fg, (0.6 * k, 0.0))
        alpha = np.broadcast_to(np.clip(x0 + 60 - xs, 0, 1) * np.clip(xs - x0 + 1, 0, 1), (H, W))
        return alpha * moved + (1 - alpha) * bg  # object spans [x0, x0 + 60]

    start = np.array([[160.0, 120.0]])  # on the object's right edge
    errs = []
    for plate in (None, bg):
        tr = WSLTracker(1)
        tr.set_background(plate)
        tr.initialize(frame(0), start)
        for k in range(1, 31):
            est = tr.track(frame(k))
        errs.append(float(np.linalg.norm(est.center[0] - start[0] - [0.6 * 30, 0.0])))
    without, with_plate = errs
    assert with_plate < 1.0 and with_plate < 0.5 * without, errs


def _separating_legs(k: int) -> np.ndarray:
    """Frame ``k`` of two textured vertical bands of the same mean grey on a light background: the
    near one (drawn on top, static, faint horizontal crease at CENTER) spans x in [CENTER - 10,
    CENTER + 6]; the far one starts 2 px beyond its right edge and moves right 0.5 px per frame, as
    the far leg emerges behind the near knee down the line. The near band's right edge is invisible
    against the far one: the right edge the patch sees at the start belongs to the far band."""
    xs = np.arange(W, dtype=np.float64)[None, :]
    ys = np.arange(H, dtype=np.float64)[:, None]

    def band(x0: float, x1: float) -> np.ndarray:
        return np.broadcast_to(np.clip(xs - x0 + 0.5, 0, 1) * np.clip(x1 - xs + 0.5, 0, 1), (H, W))

    cx, cy = CENTER
    bg = 200.0 + 0.2 * (_texture(21) - 128.0)
    near_tex = 60.0 + 0.1 * (_texture(22) - 128.0) - 8.0 * np.exp(-0.5 * ((ys - cy) / 2.0) ** 2)
    far_tex = _warp(60.0 + 0.25 * (_texture(23) - 128.0), (0.5 * k, 0.0))
    far = band(cx - 4 + 0.5 * k, cx + 8 + 0.5 * k)
    near = band(cx - 10, cx + 6)
    img = bg * (1 - far) + far_tex * far
    out: np.ndarray = img * (1 - near) + near_tex * near
    return out


def test_scale_limit_keeps_patch_on_near_band_when_far_one_separates() -> None:
    """Without a bound on the warp's scale the patch stretches to span the static left edge and the
    moving right edge (scale 1.65, 7 px off after 30 frames: the down-the-line near knee's drift);
    held within 10 % the far band's data become outliers and the patch stays on the near band."""
    errs = {}
    for lim in (0.1, 0.99):
        tr = WSLTracker(1, WSLConfig(scale_limit=lim))
        tr.initialize(_separating_legs(0), CENTER[None])
        err = []
        for k in range(1, 31):
            est = tr.track(_separating_legs(k))
            assert not est.lost[0]
            err.append(float(np.linalg.norm(est.center[0] - CENTER)))
        errs[lim] = (max(err), err[-1], float(est.scale[0]))
    worst, last, scale = errs[0.1]
    assert worst < 2.0 and last < 0.6 and abs(scale - 1.0) <= 0.1 + 1e-9, errs
    assert errs[0.99][1] > 5.0 and errs[0.99][2] > 1.4, errs  # the stretch the bound prevents


def test_hidden_joint_reports_zero_confidence_until_its_patch_separates() -> None:
    """Two joints initialised 5 px apart (one hidden behind the other) on a texture: while their
    patches coincide the hidden one is occluded with confidence 0; when its patch is moved away from
    the other (re-initialised elsewhere, as after separating) it reports its own confidence."""
    base = _texture(13)
    names = ("near", "far", "other")
    mt = MultiJointTracker(names)
    start = np.array([[150.0, 120.0], [155.0, 120.0], [250.0, 60.0]])
    mt.initialize(base, start, hidden=[False, True, False])
    assert mt.shared_radius_px == 1.5 * mt.config.patch_radius_px
    obs = mt.step(_warp(base, (1.0, 0.5)))
    np.testing.assert_allclose(obs.uv, start + [1.0, 0.5], atol=0.2)  # tracked all the same
    assert obs.occluded.tolist() == [False, True, False]
    assert obs.confidence[1] == 0.0 and obs.confidence[0] > 0.3 and obs.confidence[2] > 0.3
    # Still declared hidden, but its patch now holds structure of its own (far from every other).
    mt.initialize(base, np.array([[np.nan, np.nan], [200.0, 180.0], [np.nan, np.nan]]),
                  hidden=[False, True, False])
    obs = mt.step(base)
    assert not obs.occluded.any() and obs.confidence[1] > 0.3
    assert mt.occluded(np.array([[0.0, 0.0], [10.0, 0.0], [100.0, 0.0]])).tolist() == [False, True, False]
    with pytest.raises(ValueError, match="hidden"):
        mt.initialize(base, start, hidden=[True])


def test_joint_metrics_split_confident_and_occluded_estimates() -> None:
    """The visible keys count only confident estimates, the occluded ones the rest; the overall keys
    keep counting every estimate."""
    names = ("a", "b")
    truth = {s: Keypoints(s, "c", names, np.zeros((2, 2)), np.ones(2)) for s in range(10)}
    est = {}
    for s in range(10):
        uv = np.array([[1.0, 0.0], [0.0, 10.0 + s]])  # b is 10-19 px off ...
        conf = np.array([0.7, 0.0 if s < 6 else 0.5])  # ... and reported hidden in frames 0-5
        est[s] = Keypoints(s, "c", names, uv, conf)
    m = joint_metrics(est, truth, names)
    assert m["joint_occluded_frames"] == 6.0
    vis = np.r_[np.ones(10), 16.0 + np.arange(4)]
    assert m["joint_err_px_p90_visible"] == pytest.approx(np.percentile(vis, 90))
    assert m["joint_err_px_median_visible"] == pytest.approx(1.0)
    assert m["joint_err_px_p90_occluded"] == pytest.approx(np.percentile(10.0 + np.arange(6), 90))
    every = np.r_[np.ones(10), 10.0 + np.arange(10)]
    assert m["joint_err_px_p90"] == pytest.approx(np.percentile(every, 90))
    assert m["joint_losses"] == 0.0


def test_exposed_settings_name_the_node_parameters() -> None:
    wsl = {st.param_name: st for st in settings_of(WSLConfig)}
    bank = {st.param_name: st for st in settings_of(FilterBankConfig)}
    assert set(wsl) == {"patch_radius_px", "pyramid_levels", "iterations", "search_margin_px", "forgetting",
                        "lost_frames", "reacquire_radius_px"}
    assert set(bank) == {"wavelength_px", "orientations"}
    assert wsl["pyramid_levels"].name == "n_levels" and bank["orientations"].name == "n_orientations"
    defaults = WSLConfig()
    for st in wsl.values():
        assert st.default == getattr(defaults, st.name) and st.description and st.read_only
        st.check(st.default)  # the default lies in its own range
    with pytest.raises(ValueError, match="pyramid_levels"):
        wsl["pyramid_levels"].check(5)
    for st in bank.values():
        st.check(st.default)
