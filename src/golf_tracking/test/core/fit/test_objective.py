"""Tests for the window objective with the shipped body + motion model: residuals, Jacobians per term,
and (through the fitter) recovery of a known state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.fit.correspondences import MatchConfig, match_points
from golf_tracking.core.fit.fitter import MotionFitter
from golf_tracking.core.fit.initialise import LEVEL_FACE_ON, rot_z
from golf_tracking.core.fit.objective import ObjectiveWeights, WindowObjective
from golf_tracking.core.fit.observations import FrameInput, ObservationBuilder
from golf_tracking.core.fit.poser import default_poser, default_table
from golf_tracking.core.fit.priors import PriorContext
from golf_tracking.core.fit.window import FrameObservation, StateLayout
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.render import Appearance, Ellipsoids, Renderer
from golf_tracking.core.geometry.so3 import exp_so3, log_so3

CAM = PinholeCamera.centered(320, 240, 300.0)


@pytest.fixture(scope="module")
def scene() -> dict:
    """A short known motion of the shipped model, rendered with its own body (noise-free)."""
    poser = default_poser()
    table = default_table(poser)
    alpha = np.resize(np.array([0.6, -0.4, 0.3, 0.2, -0.2]), poser.n_alpha)
    mus = np.array([0.30, 0.32, 0.34, 0.36, 0.38])
    rot = exp_so3(np.array([0.05, -0.04, 0.02])) @ LEVEL_FACE_ON @ rot_z(0.3)
    pos = np.array([0.05, 0.85, 3.6])
    ren = Renderer(CAM)
    bg = np.full((CAM.height, CAM.width, 3), 60, np.uint8)
    app = Appearance.uniform(21, texture=0.6, seed=2)
    frames = []
    for mu in mus:
        b = poser(alpha[None], np.array([mu]), pos[None], rot[None], np.ones(1))
        rr = ren.render(Ellipsoids(b.centers[0], b.rotations[0], b.radii[0]), app, bg)
        uv = CAM.project(table.mixing(b.joints.shape[1]) @ b.joints[0])
        frames.append(FrameInput(int(mu * 1e9), rr.image, rr.mask, uv, np.ones(len(table.names)), None, mu))
    return {
        "poser": poser,
        "table": table,
        "alpha": alpha,
        "mus": mus,
        "rot": rot,
        "pos": pos,
        "frames": frames,
        "bodies": [poser(alpha[None], np.array([m]), pos[None], rot[None], np.ones(1)) for m in mus],
    }


def _window(
    scene: dict, n: int = 2, with_corr: bool = True, drop: str = ""
) -> tuple[WindowObjective, np.ndarray]:
    """Objective over the first n frames and the true state x*."""
    poser, table = scene["poser"], scene["table"]
    observe = ObservationBuilder(CAM, FitConfig(refine_scale=True))
    obs = []
    prev = None
    for i, fin in enumerate(scene["frames"][:n]):
        if drop == "joints":
            fin = FrameInput(
                fin.stamp_ns,
                fin.image,
                fin.mask,
                fin.joint_uv,
                np.zeros_like(fin.joint_conf),
                None,
                fin.mu_init,
            )
        if drop == "mask":
            fin = FrameInput(fin.stamp_ns, fin.image, None, fin.joint_uv, fin.joint_conf, None, fin.mu_init)
        b = scene["bodies"][i - 1] if i else None
        body = None if b is None else type(b)(b.joints[0], b.centers[0], b.rotations[0], b.radii[0])
        o = observe.observe(fin, body if with_corr else None, 0.0)
        obs.append(o)
        prev = o
    assert prev is not None
    layout = StateLayout(poser.n_alpha, n, refine_scale=True)
    r_ref = scene["rot"]
    x_true = layout.pack(scene["alpha"], scene["mus"][:n], np.zeros((n, 6)), 0.0)
    for t in range(n):
        x_true[layout.g(t).start : layout.g(t).start + 3] = scene["pos"]
    priors = PriorContext(None, np.zeros(0), np.zeros((0, 6)))
    obj = WindowObjective(poser, CAM, table, ObjectiveWeights(), layout, obs, r_ref, priors, x0=x_true)
    return obj, x_true


def test_residuals_vanish_at_the_true_state(scene: dict) -> None:
    obj, x = _window(scene)
    r = obj.data_residuals(x[None])[0]
    norms = obj.term_norms(np.concatenate([r, obj.lin_a @ x - obj.lin_b]))
    assert norms["joints"] < 0.05  # projections are exact
    assert norms["silhouette"] < 0.5  # every mask pixel's ray meets the body (pixel-centre rays)
    assert (
        len(scene["frames"][1].image)
        and obj.term_rows["correspondences"].stop > obj.term_rows["correspondences"].start
    )
    # correspondences found by NCC on the rendered texture agree with the true motion to ~1 px
    rc = r[obj.term_rows["correspondences"]].reshape(-1, 2)
    rc = rc[np.abs(rc).sum(axis=1) > 0]
    assert rc.shape[0] >= 5 and np.median(np.linalg.norm(rc, axis=1)) * 3.0 < 1.5
    # a perturbed state is worse in every data term that sees it
    x2 = x.copy()
    x2[obj.layout.g(1).start] += 0.05
    r2 = obj.data_residuals(x2[None])[0]
    assert np.linalg.norm(r2) > 3 * np.linalg.norm(r)


@pytest.mark.parametrize("term", ["silhouette", "outside", "joints", "correspondences"])
def test_each_term_jacobian_matches_central_differences(scene: dict, term: str) -> None:
    obj, x = _window(scene, n=3)
    x = x + np.random.default_rng(0).normal(size=x.size) * 0.01
    prob = obj.problem(np.full(x.size, 0.01))
    jac = prob.jacobian(x, None, 1e-4)[: obj.n_data]
    rows = obj.term_rows[term]
    assert rows.stop > rows.start
    dense = np.empty((rows.stop - rows.start, x.size))
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = 1e-6
        dense[:, j] = (
            obj.data_residuals((x + e)[None])[0, rows] - obj.data_residuals((x - e)[None])[0, rows]
        ) / 2e-6
    err = np.abs(jac[rows] - dense)
    # hinge kinks (silhouette) and bilinear cell edges (outside) make a few entries disagree
    assert np.median(err) < 1e-3 * max(1.0, np.abs(dense).max())
    assert np.mean(err < 1e-2 * (1 + np.abs(dense))) > 0.97
    # the structural sparsity holds: no entry outside the declared pattern
    assert not np.any(dense[~obj.sparsity[rows]] != 0)


def test_fitter_recovers_known_motion(scene: dict) -> None:
    poser, table = scene["poser"], scene["table"]
    cfg = FitConfig(
        root_override=tuple(
            np.concatenate(
                [
                    scene["pos"] + [0.04, -0.03, 0.1],
                    log_so3(exp_so3(np.array([0.0, 0.08, 0.0])) @ scene["rot"]),
                ]
            )
        ),
        refine_scale=False,
    )
    fit = MotionFitter(poser, CAM, table, cfg)
    for i, fin in enumerate(scene["frames"]):
        res = fit.process(fin)
        truth = scene["bodies"][i].joints[0, : res.joints.shape[0]]
        err = np.linalg.norm(res.joints - truth, axis=1).mean()
        assert err < 0.03, f"frame {i}: mean joint error {err:.3f} m"
    assert abs(res.mu - scene["mus"][-1]) < 0.03
    np.testing.assert_allclose(res.g_position, scene["pos"], atol=0.05)


@pytest.mark.parametrize("drop", ["joints", "mask"])
def test_frame_without_joints_or_mask_is_still_fitted(scene: dict, drop: str) -> None:
    poser, table = scene["poser"], scene["table"]
    fit = MotionFitter(
        poser,
        CAM,
        table,
        FitConfig(
            refine_scale=False,
            root_override=tuple(np.concatenate([scene["pos"], log_so3(scene["rot"])])),
        ),
    )
    for i, fin in enumerate(scene["frames"]):
        if i == 3:
            if drop == "joints":
                fin = FrameInput(
                    fin.stamp_ns,
                    fin.image,
                    fin.mask,
                    np.full_like(fin.joint_uv, np.nan),
                    np.zeros_like(fin.joint_conf),
                    None,
                    fin.mu_init,
                )
            else:
                fin = FrameInput(
                    fin.stamp_ns, fin.image, None, fin.joint_uv, fin.joint_conf, None, fin.mu_init
                )
        res = fit.process(fin)
        if i == 3:
            seen = fit.window_frames[-1]
            assert seen.stamp_ns == fin.stamp_ns
            assert (seen.joint_conf.sum() if drop == "joints" else seen.sil_px.shape[0]) == 0
            truth = scene["bodies"][i].joints[0, : res.joints.shape[0]]
            assert np.linalg.norm(res.joints - truth, axis=1).mean() < 0.04


def test_bad_input_is_a_clear_error(scene: dict) -> None:
    poser, table = scene["poser"], scene["table"]
    fit = MotionFitter(poser, CAM, table, FitConfig())
    fit.process(scene["frames"][1])
    with pytest.raises(ValueError, match="not after the previous"):
        fit.process(scene["frames"][0])
    with pytest.raises(ValueError, match="window"):
        FitConfig(window=0)
    with pytest.raises(ValueError, match="mu_init_tol"):
        FitConfig(mu_init_tol=0.2)
    with pytest.raises(ValueError, match="mu_init_fractions"):
        FitConfig(mu_init_fractions=(0.5, 1.5))
    with pytest.raises(ValueError, match="joint_conf"):
        FrameObservation(0, np.zeros((3, 2)), np.zeros(2), np.zeros((0, 2)))
    assert (
        match_points(
            np.zeros((20, 20), np.uint8),
            np.zeros((20, 20), np.uint8),
            np.zeros((20, 20), bool),
            CAM,
            np.zeros((1, 3)),
            np.eye(3)[None],
            np.ones((1, 3)),
            MatchConfig(),
        ).part.size
        == 0
    )


def test_rotvec_roundtrip_and_layout() -> None:
    rng = np.random.default_rng(5)
    w = rng.normal(size=(50, 3))
    w *= (rng.uniform(0, np.pi * 0.999, 50) / np.linalg.norm(w, axis=1))[:, None]
    np.testing.assert_allclose(log_so3(exp_so3(w)), w, atol=1e-9)
    np.testing.assert_allclose(exp_so3(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
    lay = StateLayout(3, 2, refine_scale=True)
    x = lay.pack(np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2]), np.arange(12.0).reshape(2, 6), 0.5)
    a, mu, g, ls, lf = lay.unpack(x[None])
    assert a.tolist() == [[1, 2, 3]] and mu.tolist() == [[0.1, 0.2]] and g[0, 1, 0] == 6.0 and ls[0] == 0.5
    assert lf[0] == 0.0 and lay.n == 3 + 2 + 12 + 1


def test_bench_command_prints_figures(capsys: pytest.CaptureFixture[str], tmp_path: object) -> None:
    import argparse

    from golf_tracking.commands import bench

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    assert bench.run(p.parse_args(["--size", "160x120", "--repeat", "1", "--fps", "8"])) == 0
    out = capsys.readouterr().out
    assert "ms/frame CPU" in out and "MPJPE" in out
    assert bench.run(p.parse_args(["--mocap", "/nonexistent.bvh"])) == 1
    assert bench.run(p.parse_args(["--size", "10x"])) == 1


def _synthetic_fit_mpjpe_mm(video: str, model: str) -> float:
    """Fit of a synthetic swing of a ``video``-handed golfer (CMU 64_08 face-on, mirrored for 'left';
    320x240, 10 fps, ground-truth observations with 2 px noise) by the ``model``-handed motion model;
    MPJPE (mm) after root alignment."""
    from golf_tracking.commands.bench import DEFAULT_MOCAP
    from golf_tracking.core.metrics import pose3d as m3
    from golf_tracking.core.mocap.skeleton import JOINT_INDEX
    from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

    syn = Synthesizer(DEFAULT_MOCAP, SynthConfig(width=320, height=240, fps=10.0, seed=3, handedness=video))
    poser = default_poser(model)
    table = default_table(poser)
    rng = np.random.default_rng(4)
    fit = MotionFitter(poser, syn.nominal_camera, table, FitConfig())
    pred, truth = [], []
    for f in syn.frames():
        point = {"hands": f.club_px[0], "club_head": f.club_px[1]}
        uv = np.array([point[n] if n in point else f.joints_px[JOINT_INDEX[n]] for n in table.names])
        uv = uv + rng.normal(size=uv.shape) * 2.0
        res = fit.process(FrameInput(f.stamp_ns, f.image, f.mask, uv, np.ones(len(uv)), f.club_px, f.mu))
        pred.append(res.joints)
        truth.append(f.joints_cam)
    return 1000 * m3.mpjpe(np.array(pred), np.array(truth))


def test_left_handed_swing_is_fitted_as_well_as_the_right_handed_one() -> None:
    # The left-handed video is the right-handed capture mirrored, fitted by the mirrored model.
    right = _synthetic_fit_mpjpe_mm("right", "right")  # measured 14.4 mm
    left = _synthetic_fit_mpjpe_mm("left", "left")  # measured 14.9 mm
    assert right < 25.0 and left < 25.0, (right, left)
    assert abs(left - right) < 3.0, (right, left)
    # the right-handed model cannot follow a left-handed golfer (measured 130 mm): handedness matters
    assert _synthetic_fit_mpjpe_mm("left", "right") > 4 * left


def _jump_frames(scene: dict, mus: np.ndarray, mu_inits: np.ndarray) -> list[FrameInput]:
    """The scene's motion rendered at the normalised times ``mus`` with the given mu_init per frame."""
    poser, table = scene["poser"], scene["table"]
    ren = Renderer(CAM)
    bg = np.full((CAM.height, CAM.width, 3), 60, np.uint8)
    app = Appearance.uniform(21, texture=0.6, seed=2)
    out = []
    for i, (mu, mi) in enumerate(zip(mus, mu_inits)):
        b = poser(scene["alpha"][None], np.array([mu]), scene["pos"][None], scene["rot"][None], np.ones(1))
        rr = ren.render(Ellipsoids(b.centers[0], b.rotations[0], b.radii[0]), app, bg)
        uv = CAM.project(table.mixing(b.joints.shape[1]) @ b.joints[0])
        out.append(FrameInput((i + 1) * 33_000_000, rr.image, rr.mask, uv, np.ones(len(uv)), None, float(mi)))
    return out


def _track_mu(scene: dict, frames: list[FrameInput]) -> np.ndarray:
    cfg = FitConfig(
        root_override=tuple(np.concatenate([scene["pos"], log_so3(scene["rot"])])),
        refine_scale=False,
    )
    fit = MotionFitter(scene["poser"], CAM, scene["table"], cfg)
    return np.array([fit.process(f).mu for f in frames])


# The golfer at 0.02 per frame, then 0.16 ahead of the track's pace (as after a stall: the warm start
# lags by more than the gate), then on at 0.02 per frame.
_JUMP_MUS = np.array([0.30, 0.32, 0.34, 0.36, 0.54, 0.56, 0.58, 0.60])


def test_fit_follows_a_right_mu_init_beyond_the_gate(scene: dict) -> None:
    # mu_init is the truth, 0.16 > gate ahead of the pace prediction. The hypothesis "the track's time
    # is off" shifts the whole window, which holds once the window is past the jump: from frame 6 on the
    # fit is back on the truth (measured error <= 0.001; it stayed at 0.39-0.42 before the two starts).
    mu = _track_mu(scene, _jump_frames(scene, _JUMP_MUS, _JUMP_MUS))
    err = np.abs(mu - _JUMP_MUS)
    assert err[:4].max() < 0.01, np.round(mu, 3)
    assert err[6:].max() < 0.005, np.round(mu, 3)


def test_fit_survives_a_wrong_mu_init_beyond_the_gate(scene: dict) -> None:
    # The golfer keeps the pace, mu_init jumps 0.16 ahead (a phase detected early): the images win.
    mus = np.array([0.30, 0.32, 0.34, 0.36, 0.38, 0.40, 0.42, 0.44])
    mu = _track_mu(scene, _jump_frames(scene, mus, mus + np.where(np.arange(len(mus)) >= 4, 0.16, 0.0)))
    assert np.abs(mu - mus).max() < 0.01, np.round(mu, 3)
