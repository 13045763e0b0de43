"""Synthetic swing videos: ground truth agrees with what is rendered."""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import synth_configs
from scipy.spatial.transform import Rotation

from golf_tracking.core.geometry.camera import PinholeCamera
from golf_tracking.core.geometry.render import Appearance, Ellipsoids, Renderer
from golf_tracking.core.mocap.keyposes import KEY_POSTURES
from golf_tracking.core.mocap.skeleton import JOINT_INDEX, JOINT_NAMES
from golf_tracking.core.mocap.swings import Swing, load_swing
from golf_tracking.core.paths import data_path
from golf_tracking.core.synth.errors import SynthError
from golf_tracking.core.synth.synthesis import (
    SynthConfig,
    Synthesizer,
    parse_range,
    parse_size,
    sample_clip,
    synthesize,
)

DATA = data_path("cmu_golf")
SWING_FILE = DATA / "64_08.bvh"


@pytest.fixture(scope="module")
def swing() -> Swing:
    return load_swing(SWING_FILE)


quiet = partial(synth_configs.quiet, width=320, height=240)


def test_sample_clip_hits_frames_and_slerps(swing: Swing) -> None:
    clip = swing.clip
    k = np.array([10, 11, 100])
    pos, root, joints = sample_clip(clip, k / clip.frame_rate)
    np.testing.assert_allclose(pos, clip.root_positions[k], atol=1e-12)
    np.testing.assert_allclose(joints, clip.joint_rotations[k], atol=1e-9)
    np.testing.assert_allclose(root, clip.root_rotations[k], atol=1e-9)
    # half-way: geodesic midpoint, equal angles to both neighbours
    _, _, mid = sample_clip(clip, np.array([10.5]) / clip.frame_rate)
    j = JOINT_INDEX["left_elbow"]
    r0, r1, rm = (
        Rotation.from_matrix(m) for m in (clip.joint_rotations[10, j], clip.joint_rotations[11, j], mid[0, j])
    )
    a0, a1 = (r0.inv() * rm).magnitude(), (rm.inv() * r1).magnitude()
    assert a0 == pytest.approx(a1, abs=1e-9) and a0 == pytest.approx(
        0.5 * (r0.inv() * r1).magnitude(), abs=1e-9
    )


def test_joint_projection_matches_rendered_spheres(swing: Swing) -> None:
    """The 2-D ground truth equals what the renderer draws at the 3-D joints (within 0.5 px)."""
    syn = Synthesizer(swing, quiet(width=640, height=480, frames_range=(150, 160)))
    frame = next(iter(syn.frames()))
    cam: PinholeCamera = syn.camera
    r = Renderer(cam)
    bg = np.zeros((cam.height, cam.width, 3), np.uint8)
    errs = []
    for j in range(len(JOINT_NAMES)):
        ell = Ellipsoids(frame.joints_cam[j : j + 1], np.eye(3)[None], np.full((1, 3), 0.03))
        m = r.render(ell, Appearance.uniform(1, texture=0.0), bg).mask
        vs, us = np.nonzero(m)
        assert us.size > 20
        errs.append(np.hypot(us.mean() - frame.joints_px[j, 0], vs.mean() - frame.joints_px[j, 1]))
    assert max(errs) < 0.5
    assert frame.joints_visible.all()


def test_mask_matches_rendered_golfer(swing: Swing) -> None:
    res = synthesize(swing, quiet(frames_range=(180, 200)))
    assert len(res.frames) == int(np.floor((199 - 180) / swing.clip.frame_rate * 30 + 1e-9)) + 1
    for f in res.frames:
        diff = np.any(f.image != res.background, axis=2)
        assert f.mask.sum() > 1500
        # everything the golfer covers looks different from the plate, and outside the silhouette
        # only the club's motion-blur trail and anti-aliased edge pixels differ
        assert diff[f.mask].mean() > 0.97
        extra = diff & ~f.mask
        assert extra.sum() < 0.25 * f.mask.sum()
        # hands and club head keypoints fall on the silhouette (or right next to it)
        for uv in f.club_px:
            u, v = int(round(uv[0])), int(round(uv[1]))
            if 0 <= u < 320 and 0 <= v < 240:
                assert f.mask[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3].any()


def test_phases_mu_scale_and_nominal_focal(swing: Swing) -> None:
    syn = Synthesizer(swing, quiet(body_scale=0.9, focal=280.0, focal_error=0.05))
    assert list(syn.phase_frames) == list(KEY_POSTURES)
    pf = list(syn.phase_frames.values())
    assert pf == sorted(pf) and pf[0] >= 0.3 * 30 - 1 and syn.num_frames - 1 - pf[-1] >= 0.3 * 30 - 1
    # ground-truth mu at the key frames is the key time (to within a video frame's worth of mu)
    mus = syn.mu_at(syn.times[pf])
    np.testing.assert_allclose(mus, syn.key_times, atol=0.03)
    assert syn.camera.fx == 280.0 and syn.nominal_camera.fx == pytest.approx(294.0)
    # body scale shrinks the performer about the ground origin
    full = Synthesizer(swing, quiet())
    f9 = next(iter(syn.frames()))
    f10 = next(iter(full.frames()))
    h9 = syn.pose.camera_to_world(f9.joints_cam)[:, 2]
    h10 = full.pose.camera_to_world(f10.joints_cam)[:, 2]
    np.testing.assert_allclose(h9, 0.9 * h10, atol=1e-9)


def test_seeded_and_noise(swing: Swing) -> None:
    a = synthesize(swing, SynthConfig(width=160, height=120, frames_range=(100, 110), seed=5))
    b = synthesize(swing, SynthConfig(width=160, height=120, frames_range=(100, 110), seed=5))
    c = synthesize(swing, SynthConfig(width=160, height=120, frames_range=(100, 110), seed=6))
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a.frames, b.frames, strict=True))
    assert not np.array_equal(a.frames[0].image, c.frames[0].image)
    np.testing.assert_allclose(a.frames[0].joints_px, c.frames[0].joints_px)  # same motion


def test_sixty_fps_and_views(swing: Swing) -> None:
    s30 = Synthesizer(swing, quiet(width=64, height=48))
    s60 = Synthesizer(swing, quiet(width=64, height=48, fps=60.0, view="down-the-line"))
    assert abs(s60.num_frames - 2 * s30.num_frames) <= 2
    assert np.all(np.abs(np.diff(s60.stamps_ns) - 1e9 / 60) <= 1)
    np.testing.assert_allclose(s60.pose.center[:2], [-4.0, 0.0], atol=1e-9)


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(SynthError, match="bad size '640x'"):
        parse_size("640x")
    with pytest.raises(SynthError, match="bad size 'axb'"):
        parse_size("axb")
    with pytest.raises(SynthError, match="bad frames range"):
        parse_range("10-20")
    with pytest.raises(ValueError, match="unknown view 'top-down'"):
        SynthConfig(view="top-down")
    with pytest.raises(SynthError, match="body scale"):
        SynthConfig(body_scale=3.0)
    with pytest.raises(SynthError, match="noise level"):
        SynthConfig(noise=-2.0)
    with pytest.raises(FileNotFoundError, match="mocap file not found"):
        Synthesizer(tmp_path / "nope.bvh")
    with pytest.raises(SynthError, match="outside the mocap clip"):
        Synthesizer(SWING_FILE, quiet(frames_range=(0, 100000)))


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from golf_tracking.commands import synth as cmd

    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    cases = [
        (["--mocap", str(tmp_path / "missing.bvh"), "--out", str(tmp_path / "b")], "mocap file not found"),
        (["--mocap", str(SWING_FILE), "--out", str(tmp_path / "b"), "--view", "side"], "unknown view 'side'"),
        (
            ["--mocap", str(SWING_FILE), "--out", str(tmp_path / "b"), "--size", "640by480"],
            "bad size '640by480'",
        ),
    ]
    for argv, msg in cases:
        assert cmd.run(parser.parse_args(argv)) == 2
        assert msg in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
    with pytest.raises(SystemExit):
        parser.parse_args(["--mocap", "x", "--out", "y", "--view", "face-on", "--azimuth", "30"])


def test_left_handed_golfer_is_the_mirror_image(swing: Swing) -> None:
    right = Synthesizer(swing, quiet(width=64, height=48, frames_range=(200, 210)))
    left = Synthesizer(swing, quiet(width=64, height=48, frames_range=(200, 210), handedness="left"))
    fr, fl = next(iter(right.frames())), next(iter(left.frames()))
    wr = right.pose.camera_to_world(fr.joints_cam)
    wl = left.pose.camera_to_world(fl.joints_cam)
    flip = np.array([-1.0, 1.0, 1.0])
    for a, b in (("left_wrist", "right_wrist"), ("left_knee", "right_knee"), ("head", "head")):
        np.testing.assert_allclose(wl[JOINT_INDEX[a]], wr[JOINT_INDEX[b]] * flip, atol=1e-9)
    # the club is mirrored with the hands
    cr = right.pose.camera_to_world(fr.club_cam)
    cl = left.pose.camera_to_world(fl.club_cam)
    np.testing.assert_allclose(cl, cr * flip, atol=1e-6)


def test_c3d_capture_uses_its_measured_club() -> None:
    c3d = DATA.parent / "gears" / "C3D_TA_Iron.c3d"
    swing = load_swing(c3d)
    assert swing.clip.club is not None
    syn = Synthesizer(swing, quiet(width=64, height=48, frames_range=(60, 100), body_scale=1.0))
    rate = swing.clip.frame_rate
    club = swing.clip.club
    checked = 0
    for f in syn.frames():
        x = (syn.t_start + f.time) * rate  # fractional mocap frame (the GEARS iron is 119.67 Hz)
        k = int(np.floor(x))
        a = x - k
        expect = club[k] * (1 - a) + club[k + 1] * a
        np.testing.assert_allclose(f.club_cam, syn.pose.world_to_camera(expect), atol=1e-9)
        checked += 1
    assert checked >= 4


def test_golf_swing_dispatcher_runs_synth(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from golf_tracking.cli import main

    out = tmp_path / "bag"
    argv = [
        "synth",
        "--mocap",
        str(SWING_FILE),
        "--out",
        str(out),
        "--size",
        "64x48",
        "--frames-range",
        "200:215",
    ]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out and (out / "metadata.yaml").is_file()
    assert main(argv) == 2  # refuses to overwrite
    assert "exists already" in capsys.readouterr().err
