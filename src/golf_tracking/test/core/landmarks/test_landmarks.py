"""BlazePose landmarks on OpenCV DNN: runner, mapping to the skeleton, tracking across frames."""

from __future__ import annotations

import numpy as np
import pytest

from golf_tracking.core.landmarks import (
    JOINT_LANDMARKS,
    LANDMARK_NAMES,
    MAPPED_JOINTS,
    BlazePose,
    LandmarkTracker,
    PoseLandmarks,
    fastest_downswing,
    hands_point,
    joints_2d,
    joints_world,
    top_from_hands,
)
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES
from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import mask_iou
from golf_tracking.core.segmentation.learned import SquareCrop, mask_box
from golf_tracking.core.synth.synthesis import SynthConfig, SynthResult, synthesize

SWING_FILE = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def render() -> SynthResult:
    """Three 320 x 240 frames of the downswing, no distractors."""
    return synthesize(SWING_FILE, SynthConfig(width=320, height=240, frames_range=(330, 342),
                                              distractors=False, seed=7))


@pytest.fixture(scope="module")
def model() -> BlazePose:
    return BlazePose()


def fake_landmarks(uv: np.ndarray, conf: np.ndarray) -> PoseLandmarks:
    n = len(LANDMARK_NAMES)
    return PoseLandmarks(uv=uv, depth=np.zeros(n), visibility=conf, presence=np.ones(n),
                         world=np.c_[uv, np.zeros(n)] / 100.0, pose_presence=1.0,
                         crop=SquareCrop(0, 0, 256), hip_centre_px=np.array([50.0, 60.0]),
                         body_radius_px=40.0, segmentation=np.zeros((256, 256)))


def test_mapping_names_and_rules() -> None:
    assert set(MAPPED_JOINTS) == set(JOINT_LANDMARKS) and set(MAPPED_JOINTS) <= set(JOINT_NAMES)
    assert list(MAPPED_JOINTS) == sorted(MAPPED_JOINTS, key=JOINT_INDEX.__getitem__)
    assert all(set(v) <= set(LANDMARK_NAMES) for v in JOINT_LANDMARKS.values())
    for side in ("left", "right"):
        for j in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"):
            assert JOINT_LANDMARKS[f"{side}_{j}"] == (f"{side}_{j}",)
    n = len(LANDMARK_NAMES)
    rng = np.random.default_rng(0)
    uv = rng.uniform(0, 200, (n, 2))
    conf = rng.uniform(0.2, 1.0, n)
    lm = fake_landmarks(uv, conf)
    got, c = joints_2d(lm, ["head", "left_knee"])
    head = [LANDMARK_NAMES.index(x) for x in JOINT_LANDMARKS["head"]]
    np.testing.assert_allclose(got[0], uv[head].mean(axis=0))
    assert c[0] == pytest.approx(conf[head].min())
    np.testing.assert_allclose(got[1], uv[LANDMARK_NAMES.index("left_knee")])
    assert joints_world(lm).shape == (len(MAPPED_JOINTS), 3)
    p, pc = hands_point(lm)
    assert p.shape == (2,) and 0.2 <= pc <= 1.0
    with pytest.raises(KeyError):
        joints_2d(lm, ["pelvis"])


def test_runner_on_a_render(render: SynthResult, model: BlazePose) -> None:
    f = render.frames[0]
    box = mask_box(f.mask)
    assert box is not None
    lm = model.run(f.image, SquareCrop.around(box, 1.25))
    assert lm.uv.shape == (33, 2) and lm.world.shape == (33, 3) and lm.depth.shape == (33,)
    for p in (lm.visibility, lm.presence, lm.confidence):
        assert np.all((p >= 0) & (p <= 1))
    assert lm.pose_presence > 0.9
    names = list(MAPPED_JOINTS)
    uv, conf = joints_2d(lm, names)
    err = np.linalg.norm(uv - f.joints_px[[JOINT_INDEX[n] for n in names]], axis=1)
    assert np.median(err) < 8.0 and np.median(conf) > 0.5, (np.median(err), np.median(conf))
    assert np.linalg.norm(hands_point(lm)[0] - f.club_px[0]) < 12.0
    # world landmarks: metres, hip-centred, y down (head above the ankles by about a body height)
    w = joints_world(lm, ["head", "left_ankle", "left_hip", "right_hip"])
    assert np.linalg.norm(w[2:].mean(axis=0)) < 0.05
    assert 1.0 < w[1, 1] - w[0, 1] < 2.0
    # its person segmentation, pasted at image size, matches the true silhouette
    prob = lm.person_probability(f.mask.shape)
    assert prob.shape == f.mask.shape
    assert mask_iou(prob > 0.5, f.mask) > 0.8
    box_lm = lm.box()
    assert box_lm is not None and box_lm[0] < f.joints_px[:, 0].mean() < box_lm[2]


def test_tracker_follows_then_refinds(render: SynthResult, model: BlazePose) -> None:
    tracker = LandmarkTracker(model=model)
    sources = []
    for k, f in enumerate(render.frames):
        pose = tracker.update(f.image, f.mask if k == 0 else None)
        sources.append(pose.source)
        assert pose.landmarks is not None and pose.tracked
        uv, _ = joints_2d(pose.landmarks, ["head"])
        assert np.linalg.norm(uv[0] - f.joints_px[JOINT_INDEX["head"]]) < 10.0
    assert sources == ["mask"] + ["previous"] * (len(render.frames) - 1)
    # a frame without the golfer: the previous crop and the mask's both fail, the tracker lets go
    empty = np.full_like(render.frames[0].image, 90)
    lost = tracker.update(empty, render.frames[0].mask)
    assert lost.source == "none" and not lost.tracked and lost.landmarks is not None
    assert lost.landmarks.pose_presence < 0.5
    nothing = tracker.update(empty)
    assert nothing.source == "none" and nothing.landmarks is None
    back = tracker.update(render.frames[0].image, render.frames[0].mask)
    assert back.source == "mask"


def test_top_from_the_hands_path() -> None:
    # grip y (px, down) over a swing: address 300, top 100 at frame 20, impact 300 at frame 30,
    # finish high again (80) at frame 45: the finish must not be taken for the top
    t = np.arange(50, dtype=np.float64)
    y = np.interp(t, [0, 5, 20, 30, 45, 49], [300, 300, 100, 300, 80, 80])
    y += np.random.default_rng(3).normal(0, 1.0, t.size)
    path = np.c_[np.full(t.size, 200.0), y]
    path[10, :] = np.nan  # a frame without an estimate
    assert fastest_downswing(path) in range(21, 30)
    assert top_from_hands(path) == 20
    with pytest.raises(ValueError):
        top_from_hands(path[:2])
    with pytest.raises(ValueError):
        top_from_hands(np.full((5, 2), np.nan))
