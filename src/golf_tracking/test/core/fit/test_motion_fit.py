"""The sequential motion fit against synthetic ground truth: a known model motion rendered with the
model's own body (masks, textured images, exact 2-D joints), fitted from a perturbed start; the
injectable minimiser; the node-exposed settings; bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from golf_tracking.core.config import settings_of
from golf_tracking.core.fit import (
    FitConfig,
    FitError,
    FrameInput,
    LeastSquaresProblem,
    MatchConfig,
    MotionFitter,
    ObjectiveWeights,
    SolverConfig,
    SolveResult,
    default_poser,
    default_table,
    solve,
)
from golf_tracking.core.fit.initialise import LEVEL_FACE_ON, rot_z
from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.render import Appearance, Ellipsoids, Renderer
from golf_tracking.core.geometry.so3 import exp_so3, log_so3

CAM = PinholeCamera.centered(320, 240, 300.0)
#: the true motion: whitened PCA weights, normalised times (a backswing, 0.02 per frame), G
ALPHA = np.array([0.5, -0.3, 0.2])
MUS = np.array([0.20, 0.22, 0.24, 0.26, 0.28, 0.30])
ROT = exp_so3(np.array([0.03, -0.02, 0.01])) @ LEVEL_FACE_ON @ rot_z(0.2)
POS = np.array([0.02, 0.8, 3.5])


@pytest.fixture(scope="module")
def truth() -> dict:
    """The true motion rendered (noise-free), with mu_init biased by +0.02 (a lagging/early tracker)."""
    poser = default_poser()
    table = default_table(poser)
    alpha = np.resize(ALPHA, poser.n_alpha) * (np.arange(poser.n_alpha) < ALPHA.size)
    ren = Renderer(CAM)
    bg = np.full((CAM.height, CAM.width, 3), 50, np.uint8)
    app = Appearance.uniform(21, texture=0.6, seed=4)
    frames, bodies = [], []
    for i, mu in enumerate(MUS):
        b = poser(alpha[None], np.array([mu]), POS[None], ROT[None], np.ones(1))
        rr = ren.render(Ellipsoids(b.centers[0], b.rotations[0], b.radii[0]), app, bg)
        uv = CAM.project(table.mixing(b.joints.shape[1]) @ b.joints[0])
        frames.append(
            FrameInput((i + 1) * 33_333_333, rr.image, rr.mask, uv, np.ones(len(uv)), None, float(mu) + 0.02)
        )
        bodies.append(b)
    return {"poser": poser, "table": table, "frames": frames, "bodies": bodies}


def _config() -> FitConfig:
    """Start 6 cm and 0.06 rad away from the true G; body scale known."""
    start_rot = exp_so3(np.array([0.0, 0.06, 0.0])) @ ROT
    return FitConfig(
        root_override=tuple(np.concatenate([POS + [0.03, -0.02, 0.05], log_so3(start_rot)])),
        refine_scale=False,
    )


def test_fit_recovers_mu_and_the_root_pose_of_a_known_motion(truth: dict) -> None:
    # measured over the six frames: |mu err| <= 0.006, G <= 3 mm and <= 0.02 rad off, mean joint error
    # <= 15 mm, joint term <= 0.4 sigma; the bounds leave about a factor of two
    fit = MotionFitter(truth["poser"], CAM, truth["table"], _config())
    for i, fin in enumerate(truth["frames"]):
        res = fit.process(fin)
        assert res.initialised == (i == 0)
        assert abs(res.mu - MUS[i]) < 0.012, f"frame {i}: mu {res.mu:.4f}, truth {MUS[i]:.3f}"
        assert np.linalg.norm(res.g_position - POS) < 0.01, f"frame {i}: G at {res.g_position}"
        angle = np.linalg.norm(log_so3(res.g_rotation @ ROT.T))
        assert angle < 0.04, f"frame {i}: G rotation off by {angle:.3f} rad"
        joints = truth["bodies"][i].joints[0, : res.joints.shape[0]]
        assert np.linalg.norm(res.joints - joints, axis=1).mean() < 0.03
        assert res.terms["joints"] < 1.0, res.terms
    # every data term saw its observations
    assert all(res.terms[t] > 0 for t in ("silhouette", "outside", "joints", "correspondences"))


class _Recording:
    """A minimiser that delegates to :func:`solve` and counts its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, problem: LeastSquaresProblem, x0: np.ndarray, config: SolverConfig) -> SolveResult:
        self.calls += 1
        return solve(problem, x0, config)


def test_the_window_minimiser_is_injectable(truth: dict) -> None:
    frames = truth["frames"][:3]
    plain = MotionFitter(truth["poser"], CAM, truth["table"], _config())
    track, init = _Recording(), _Recording()
    custom = MotionFitter(
        truth["poser"], CAM, truth["table"], _config(), minimiser=track, init_minimiser=init
    )
    first = [plain.process(f) for f in frames]
    second = [custom.process(f) for f in frames]
    # root_override: one orientation probe, then the full initial fit; then >= 1 solve per window
    assert init.calls == 2
    assert track.calls >= len(frames) - 1
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a.joints, b.joints)
        assert a.mu == b.mu and a.cost == b.cost

    # a minimiser that does not move: the fit keeps its warm start (the minimiser decides the state):
    # G by constant velocity (no velocity yet), mu from the mu_init just ahead of the pace
    def frozen(problem: LeastSquaresProblem, x0: np.ndarray, config: SolverConfig) -> SolveResult:
        r = problem.residuals(x0)
        return SolveResult(x0, 0.5 * float(r @ r), r, 1, 0, True, "frozen", 0.0)

    still = MotionFitter(truth["poser"], CAM, truth["table"], _config(), minimiser=frozen)
    r0, r1 = still.process(frames[0]), still.process(frames[1])
    np.testing.assert_array_equal(r1.g_position, r0.g_position)
    assert r1.mu == frames[1].mu_init and r1.nfev == 1


#: Parameters of the motion_optimizer node that the fit's configs declare, and their ranges.
_NODE_SETTINGS = {
    "window": (1, 10),
    "silhouette_samples": (0, 2000),
    "refine_scale": (None, None),
    "refine_focal": (None, None),
    "refine_windows": (0, 10000),
    "scale_guess": (0.5, 2.0),
    "height": (0.0, 2.5),
    "club_head_reach": (0.5, 1.0),
    "club_head_sigma_px": (0.0, 100.0),
    "init_yaws": (1, 72),
    "default_mu": (0.0, 1.0),
    "root_override": (None, None),
}


def test_node_parameters_are_settings_of_the_configs() -> None:
    fit = {s.param_name: s for s in settings_of(FitConfig)}
    assert {k: (s.lo, s.hi) for k, s in fit.items()} == _NODE_SETTINGS
    solver = {s.param_name: s for s in settings_of(SolverConfig)}
    assert list(solver) == ["max_jacobians"]
    assert (solver["max_jacobians"].lo, solver["max_jacobians"].hi) == (1, 100)
    weights = {s.param_name for s in settings_of(ObjectiveWeights)}
    assert weights == {f"weight_{t}" for t in ("silhouette", "outside", "joints", "correspondences")}
    assert [s.param_name for s in settings_of(MatchConfig)] == ["correspondence_points"]
    for cls in (FitConfig, SolverConfig, ObjectiveWeights, MatchConfig):
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        for s in settings_of(cls):
            assert s.description and s.default == defaults[s.name]
            s.check(s.default)


def test_bad_input_raises_the_fit_error(truth: dict) -> None:
    fin = truth["frames"][0]
    uv, conf = fin.joint_uv, fin.joint_conf
    with pytest.raises(FitError, match=r"joint_uv must be \(Q, 2\)"):
        FrameInput(0, None, None, np.zeros((7, 3)), conf)
    with pytest.raises(FitError, match="joint_conf"):
        FrameInput(0, None, None, uv, conf[:-1])
    with pytest.raises(FitError, match="club_px"):
        FrameInput(0, None, None, uv, conf, np.zeros(4))
    with pytest.raises(FitError, match="differ in size"):
        FrameInput(0, fin.image, fin.mask[:-1], uv, conf)
    fit = MotionFitter(truth["poser"], CAM, truth["table"], _config())
    with pytest.raises(FitError, match="observation table 7"):
        fit.process(FrameInput(1, None, None, uv[:5], conf[:5]))
    fit.process(truth["frames"][1])
    with pytest.raises(FitError, match="not after the previous"):
        fit.process(fin)
    with pytest.raises(FitError, match="FitConfig.window"):
        FitConfig(window=0)
    with pytest.raises(FitError, match="max_njev"):
        SolverConfig(max_njev=0)
    # a NaN camera cannot even be made: the camera checks its intrinsics
    with pytest.raises(ValueError, match="focal lengths"):
        PinholeCamera(float("nan"), 300.0, 160.0, 120.0, 320, 240)
