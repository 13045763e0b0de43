"""PCA motion model: exact reconstruction, interpolation, mirroring, save/load, shipped library."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from golf_tracking.core.geometry.so3 import exp_so3, log_so3
from golf_tracking.core.mocap.skeleton import (
    ARTICULATED_INDEX,
    JOINT_INDEX,
    JOINT_NAMES,
    MIRROR_WORLD,
    NUM_JOINTS,
    forward_kinematics,
)
from golf_tracking.core.mocap.swings import load_swing
from golf_tracking.core.model.errors import ModelError
from golf_tracking.core.model.motion_model import (
    NUM_ROT,
    SAMPLE_DIM,
    MotionModel,
    build_model,
    leave_one_out_mpjpe,
    load_default_model,
    swing_psi,
)
from golf_tracking.core.paths import data_path

FILES = ("64_08.bvh", "variant_rig/64_04.bvh", "variant_rig/64_05.bvh", "variant_rig/64_07.bvh")


@pytest.fixture(scope="module")
def swings() -> list:
    return [load_swing(data_path("cmu_golf", *f.split("/"))) for f in FILES]


@pytest.fixture(scope="module")
def model(swings: list) -> MotionModel:
    return build_model(swings, "full_swing", n_samples=60)


def test_exp_log_roundtrip() -> None:
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 3))
    v *= (rng.uniform(0, 3.0, size=(50, 1)) / np.linalg.norm(v, axis=1, keepdims=True))
    v[0] = 0.0
    np.testing.assert_allclose(log_so3(exp_so3(v)), v, atol=1e-9)


def test_all_components_reconstruct_training_swings(swings: list, model: MotionModel) -> None:
    assert model.num_components == len(swings) - 1
    for i, s in enumerate(swings):
        psi = swing_psi(s, model.key_times, model.reference, model.n_samples)
        a = model.project(psi.reshape(-1), model.num_components)
        np.testing.assert_allclose(a, model.train_alpha[i], atol=1e-9)
        np.testing.assert_allclose(model.psi(a), psi, atol=1e-9)
        # and the postures themselves: model rotations at the sample times equal the resampled swing's
        mu = np.linspace(0.0, 1.0, model.n_samples)
        p, r, j = model.full_pose(a, mu)
        np.testing.assert_allclose(p, psi[:, :3] * 0.1, atol=1e-9)
        rots = model.reference @ exp_so3(psi[:, 3:].reshape(-1, NUM_ROT, 3))
        np.testing.assert_allclose(j[:, ARTICULATED_INDEX], rots[:, 1:], atol=1e-9)
        np.testing.assert_allclose(r, rots[:, 0], atol=1e-9)


def test_pose_interpolates_and_vectorises(model: MotionModel) -> None:
    a = model.train_alpha[1, :2]
    n = model.n_samples
    mu0, mu1 = 10 / (n - 1), 11 / (n - 1)
    mid = model.psi(a)[10:12].mean(axis=0)
    jr = model.pose(a, 0.5 * (mu0 + mu1))
    expect = model.reference[1:] @ exp_so3(mid[6:].reshape(-1, 3))
    np.testing.assert_allclose(jr[ARTICULATED_INDEX], expect, atol=1e-12)
    assert jr.shape == (NUM_JOINTS, 3, 3)
    np.testing.assert_allclose(jr[0], np.eye(3))
    mus = np.array([[0.1, 0.5, 0.9], [0.2, 0.3, 0.4]])
    batch = model.pose(a, mus)
    assert batch.shape == (2, 3, NUM_JOINTS, 3, 3)
    np.testing.assert_allclose(batch[1, 2], model.pose(a, 0.4), atol=1e-12)
    alphas = np.stack([a, 2 * a])
    pair = model.pose(alphas, np.array([0.3, 0.3]))
    np.testing.assert_allclose(pair[1], model.pose(2 * a, 0.3), atol=1e-12)
    with pytest.raises(ModelError, match="components"):
        model.pose(np.zeros(model.num_components + 1), 0.5)


def test_model_swing_looks_like_a_swing(model: MotionModel) -> None:
    z = {k: model.joint_positions(np.zeros(0), model.key_time(k))[JOINT_INDEX["left_hand"], 2]
         for k in ("address", "top", "impact", "finish")}
    assert z["address"] < 1.1 and z["impact"] < 1.2 and z["top"] > 1.35 and z["finish"] > 1.4


def test_mirrored_model_is_mirror_image(model: MotionModel) -> None:
    left = model.mirrored()
    assert left.handedness == "left"
    a = model.train_alpha[2]
    mu = np.linspace(0, 1, 7)
    p = model.joint_positions(a, mu)
    q = left.joint_positions(a, mu)
    swap = [JOINT_INDEX[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
            for n in JOINT_NAMES]
    np.testing.assert_allclose(q, p[:, swap] @ MIRROR_WORLD, atol=1e-9)


def test_save_load_roundtrip(model: MotionModel, tmp_path: Path) -> None:
    f = tmp_path / "m.npz"
    model.save(f)
    back = MotionModel.load(f)
    assert back.kind == model.kind and back.sources == model.sources and back.n_samples == model.n_samples
    np.testing.assert_array_equal(back.components, model.components)
    a0 = model.train_alpha[0]
    np.testing.assert_array_equal(back.pose(a0, 0.37), model.pose(a0, 0.37))
    z = dict(np.load(f))
    z["format_version"] = np.int64(99)
    np.savez(tmp_path / "v99.npz", **z)
    with pytest.raises(ModelError, match="version 99"):
        MotionModel.load(tmp_path / "v99.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelError, match="not a motion model"):
        MotionModel.load(tmp_path / "junk.npz")


@pytest.mark.parametrize("kind", ["full_swing", "putt"])
@pytest.mark.parametrize("hand", ["right", "left"])
def test_shipped_models(kind: str, hand: str) -> None:
    m = load_default_model(kind, hand)
    assert m.kind == kind and m.handedness == hand and m.n_samples == 200
    assert m.mean.shape == (200 * SAMPLE_DIM,) and m.num_components >= 1
    pos, _ = forward_kinematics(m.skeleton, *m.full_pose(np.zeros(1), 0.0))
    assert np.isfinite(pos).all() and abs(pos[:, 2].min()) < 0.03  # toes on the floor at address
    with pytest.raises(ModelError, match="unknown model kind"):
        load_default_model("chip")


def test_leave_one_out_uses_n_minus_2_components(swings: list) -> None:
    err = leave_one_out_mpjpe(swings[:3], ms=(1, 2, 3), n_samples=40)
    assert err[2] == err[3]  # a 2-swing model has one non-trivial component
    # 39.8 mm measured. Upper bound: the accuracy target of the 3-D fit, MPJPE <= 60 mm (docs/BENCHMARKS.md,
    # requirement 6): a model whose own floor on an unseen swing exceeds it could not meet it. Lower bound:
    # half the measured value (50 % margin for sampling changes), far from the ~0 mm of a swing kept in
    # its own model (test_all_components_reconstruct_training_swings), so a held-out swing leaking into
    # its model fails.
    assert 0.5 * 39.8 < err[1] <= 60.0
