"""`golf-swing synth`: render a synthetic swing bag with ground truth from a mocap file.

Python use (benchmarks, tests)::

    from golf_tracking.commands.synth import synthesize_to_bag
    from golf_tracking.core.synth.synthesis import SynthConfig
    summary = synthesize_to_bag("swing.bvh", "out/bag", SynthConfig(view="down-the-line", fps=60))

Topics written (see golf_msgs_py.contract): /camera/image_raw (bgr8), /camera/camera_info (NOMINAL
intrinsics: the true focal times 1 + focal_error), /camera/background (clean plate), and ground truth:
/ground_truth/joints_3d, joint_states, root_pose, joints_2d, club, mask, swing_phase; and four
synthetic-only ground-truth topics: /ground_truth/camera_info (TRUE intrinsics, once),
/ground_truth/camera_pose (the golfer -> camera_optical transform: position = translation, orientation
= rotation, once), /ground_truth/synth (named scalars: body_scale, focal_px, nominal_focal_px, fps,
azimuth_deg, distance_m, camera_height_m, tilt_deg, noise, seed, exposure_s, and the rendered swing's timing
tempo, backswing_s, downswing_s, follow_s; once) and /ground_truth/model_state (named
scalars per frame: 'mu', the true normalised swing time).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    intrinsics_to_msg,
    joint_angles_to_msg,
    keypoints_to_msg,
    phase_to_msg,
    points3d_to_msg,
    pose_to_msg,
    rotation_to_quaternion,
    scalars_to_msg,
)
from golf_msgs_py.image import array_to_image
from golf_msgs_py.types import (
    CameraIntrinsics,
    JointAngles,
    Keypoints,
    NamedScalars,
    PhaseEvent,
    Points3D,
    Pose,
)
from golf_tracking.bagio import BagWriter
from golf_tracking.core.geometry.camera import PinholeCamera, placement_of, view_azimuth
from golf_tracking.core.mocap.proportions import SEGMENTS, parse_proportions
from golf_tracking.core.mocap.skeleton import JOINT_NAMES
from golf_tracking.core.mocap.swings import Swing
from golf_tracking.core.model.timewarp import SwingTiming
from golf_tracking.core.model.urdf import URDF_JOINT_NAMES, rotations_to_joint_angles
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer, SynthFrame, parse_range, parse_size

CAM = contract.CAMERA_FRAME
GT_CAMERA_INFO = contract.GT_CAMERA_INFO.name
GT_CAMERA_POSE = contract.GT_CAMERA_POSE.name
GT_SYNTH = contract.GT_SYNTH.name
GT_MODEL_STATE = contract.GT_MODEL_STATE.name


@dataclass(frozen=True)
class SynthSummary:
    """What :func:`synthesize_to_bag` wrote."""

    path: Path
    frames: int
    phase_frames: dict[str, int]
    source: str
    size_bytes: int
    timing: SwingTiming


def _intrinsics(cam: PinholeCamera) -> CameraIntrinsics:
    return CameraIntrinsics(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, CAM)


def joint_angles(frame: SynthFrame) -> tuple[tuple[str, ...], np.ndarray]:
    """URDF joint names and angles (rad, intrinsic XYZ per ball joint) of a frame's pose."""
    return URDF_JOINT_NAMES, rotations_to_joint_angles(frame.joint_rotations)


def _write_frame(bag: BagWriter, f: SynthFrame) -> None:
    st = f.stamp_ns
    bag.write(contract.IMAGE.name, array_to_image(f.image, "bgr8", st, CAM), st)
    quats = rotation_to_quaternion(f.joint_frames_cam)
    bag.write(contract.GT_JOINTS_3D.name, points3d_to_msg(Points3D(st, CAM, f.joints_cam, quats)), st)
    names, values = joint_angles(f)
    bag.write(
        contract.GT_JOINT_STATES.name,
        joint_angles_to_msg(JointAngles(st, contract.GOLFER_FRAME, names, values)),
        st,
    )
    bag.write(contract.GT_ROOT_POSE.name, pose_to_msg(Pose(st, CAM, f.joints_cam[0], quats[0])), st)
    conf = f.joints_visible.astype(np.float64)
    bag.write(
        contract.GT_JOINTS_2D.name, keypoints_to_msg(Keypoints(st, CAM, JOINT_NAMES, f.joints_px, conf)), st
    )
    club_conf = np.asarray(np.isfinite(f.club_px).all(axis=1), dtype=np.float64)
    bag.write(
        contract.GT_CLUB.name,
        keypoints_to_msg(Keypoints(st, CAM, contract.CLUB_KEYPOINTS, f.club_px, club_conf)),
        st,
    )
    bag.write(contract.GT_MASK.name, array_to_image(f.mask.astype(np.uint8) * 255, "mono8", st, CAM), st)
    bag.write(GT_MODEL_STATE, scalars_to_msg(NamedScalars(st, CAM, ("mu",), np.array([f.mu]))), st)


def synthesize_to_bag(
    mocap: str | Path | Swing,
    out: str | Path,
    config: SynthConfig | None = None,
    storage: str = "mcap",
    progress: bool = False,
    **overrides: Any,
) -> SynthSummary:
    """Render ``mocap`` (a file path or a loaded :class:`~golf_tracking.core.mocap.swings.Swing`) with
    ``config`` and write the bag at ``out`` (which must not exist). ``overrides`` replace config
    fields, e.g. ``synthesize_to_bag(path, out, view="down-the-line", fps=60, body_scale=0.9)``.

    Raises FileNotFoundError for a missing mocap file, ValueError for bad settings or an unusable
    mocap file, golf_tracking.bagio.BagError when the bag cannot be written. A bag interrupted by an
    error is closed so that the frames written so far stay readable.
    """
    cfg = config if config is not None else SynthConfig()
    if overrides:
        cfg = replace(cfg, **overrides)
    syn = Synthesizer(mocap, cfg)
    out = Path(out)
    st0 = int(syn.stamps_ns[0])
    # Synthetic frames are large and compress 1.5-3x with zstd.
    with BagWriter(out, storage=storage, compress=storage == "mcap") as bag:  # type: ignore[arg-type]  # argparse choices
        bag.write(contract.CAMERA_INFO.name, intrinsics_to_msg(_intrinsics(syn.nominal_camera), st0), st0)
        bag.write(contract.BACKGROUND.name, array_to_image(syn.background, "bgr8", st0, CAM), st0)
        bag.write(GT_CAMERA_INFO, intrinsics_to_msg(_intrinsics(syn.camera), st0), st0)
        rq = rotation_to_quaternion(syn.pose.rotation)
        bag.write(GT_CAMERA_POSE, pose_to_msg(Pose(st0, CAM, syn.pose.translation, rq)), st0)
        params = {
            "body_scale": cfg.body_scale,
            "focal_px": syn.camera.fx,
            "nominal_focal_px": syn.nominal_camera.fx,
            "fps": cfg.fps,
            "azimuth_deg": view_azimuth(cfg.view),
            "distance_m": cfg.distance,
            "camera_height_m": cfg.camera_height,
            "tilt_deg": placement_of(syn.pose)[2],
            "noise": cfg.noise,
            "seed": float(cfg.seed),
            "exposure_s": min(cfg.exposure, 1.0 / cfg.fps),
            "tempo": syn.timing.tempo,
            "backswing_s": syn.timing.backswing,
            "downswing_s": syn.timing.downswing,
            "follow_s": syn.timing.follow,
        }
        bag.write(
            GT_SYNTH,
            scalars_to_msg(
                NamedScalars(st0, CAM, tuple(params), np.array(list(params.values()), dtype=np.float64))
            ),
            st0,
        )
        phases = sorted(syn.phase_frames.items(), key=lambda kv: kv[1])
        pending = list(phases)
        for f in syn.frames():
            _write_frame(bag, f)
            while pending and pending[0][1] == f.index:
                name, _ = pending.pop(0)
                bag.write(
                    contract.GT_PHASES.name,
                    phase_to_msg(PhaseEvent(f.stamp_ns, name, f.stamp_ns)),
                    f.stamp_ns,
                )
            if progress and f.index % 10 == 0:
                print(f"  frame {f.index + 1}/{syn.num_frames}", file=sys.stderr)
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return SynthSummary(out, syn.num_frames, dict(syn.phase_frames), syn.source, size, syn.timing)


# -- CLI -------------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of `golf-swing synth`."""
    d = SynthConfig()
    parser.add_argument(
        "--mocap", required=True, metavar="FILE", help="mocap swing (.bvh either CMU rig, or .c3d GEARS)"
    )
    parser.add_argument("--out", required=True, metavar="BAG", help="output bag directory (must not exist)")
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--view", default="face-on", metavar="VIEW", help="face-on (default) or down-the-line")
    g.add_argument(
        "--azimuth", type=float, metavar="DEG", help="camera azimuth about z: 0 face-on, 90 down-the-line"
    )
    parser.add_argument(
        "--fps", type=float, default=d.fps, help="video rate, Hz (30 or 60 typical; default %(default)s)"
    )
    parser.add_argument(
        "--size", default=f"{d.width}x{d.height}", metavar="WxH", help="image size (default %(default)s)"
    )
    parser.add_argument(
        "--focal", type=float, metavar="PX", help="TRUE focal length, px (default 0.94 x width)"
    )
    parser.add_argument(
        "--focal-error",
        type=float,
        default=d.focal_error,
        metavar="FRAC",
        help="relative error of the focal written to CameraInfo (default %(default)s)",
    )
    parser.add_argument(
        "--body-scale",
        type=float,
        default=d.body_scale,
        metavar="S",
        help="golfer size relative to the mocap performer (default %(default)s)",
    )
    parser.add_argument(
        "--height",
        type=float,
        metavar="M",
        help="golfer's standing height, m (1.0-2.3; sets the body scale, overriding --body-scale)",
    )
    parser.add_argument(
        "--proportions",
        default="",
        metavar="SPEC",
        help="per-segment length factors, e.g. forearm=1.1,thigh=0.95 (segments: "
        + ", ".join(SEGMENTS)
        + "), or random:SEED (each segment log-normal, sd 4 %% of its length)",
    )
    parser.add_argument(
        "--seed", type=int, default=d.seed, metavar="N", help="scene / noise seed (default %(default)s)"
    )
    parser.add_argument(
        "--noise",
        type=float,
        default=d.noise,
        metavar="LEVEL",
        help="sensor noise std, 8-bit grey levels (default %(default)s)",
    )
    parser.add_argument(
        "--distance",
        type=float,
        default=d.distance,
        metavar="M",
        help="camera distance, m (default %(default)s)",
    )
    parser.add_argument(
        "--camera-height",
        type=float,
        default=d.camera_height,
        metavar="M",
        help="camera height above the ground, m (default %(default)s)",
    )
    parser.add_argument(
        "--tilt",
        type=float,
        metavar="DEG",
        help="pitch of the optical axis above the horizontal, degrees, positive = up (default: aimed "
        "at the golfer's hips)",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=d.margin,
        metavar="S",
        help="video before address and after finish, s (default %(default)s)",
    )
    parser.add_argument(
        "--handedness",
        choices=("right", "left"),
        default="right",
        help="golfer handedness (default %(default)s)",
    )
    parser.add_argument(
        "--frames-range",
        metavar="START:STOP",
        help="mocap frames to render (default: address - 0.3 s to finish + 0.3 s)",
    )
    parser.add_argument(
        "--tempo",
        type=float,
        metavar="R",
        help="re-time the swing: backswing / downswing duration ratio (tour ~3; default: the mocap's)",
    )
    parser.add_argument(
        "--downswing-s",
        type=float,
        metavar="S",
        help="re-time the swing: top -> impact duration, s (tour 0.25-0.3; default: the mocap's)",
    )
    parser.add_argument(
        "--follow-s",
        type=float,
        metavar="S",
        help="re-time the swing: impact -> finish duration, s (default: scaled like the backswing)",
    )
    parser.add_argument(
        "--shutter-s",
        type=float,
        default=d.exposure,
        metavar="S",
        help="shutter time, s: motion blur (default %(default)s, a phone outdoors; indoors 1/60-1/30)",
    )
    parser.add_argument(
        "--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage (default %(default)s)"
    )


def config_from_args(args: argparse.Namespace) -> SynthConfig:
    """SynthConfig from parsed arguments; raises ValueError naming the bad argument."""
    width, height = parse_size(args.size)
    view: str | float = args.azimuth if args.azimuth is not None else args.view
    view_azimuth(view)
    return SynthConfig(
        view=view,
        fps=args.fps,
        width=width,
        height=height,
        focal=args.focal,
        focal_error=args.focal_error,
        body_scale=args.body_scale,
        golfer_height=args.height,
        proportions=tuple(parse_proportions(args.proportions).items()),
        seed=args.seed,
        noise=args.noise,
        distance=args.distance,
        camera_height=args.camera_height,
        tilt=args.tilt,
        margin=args.margin,
        handedness=args.handedness,
        frames_range=parse_range(args.frames_range) if args.frames_range else None,
        exposure=args.shutter_s,
        tempo=args.tempo,
        downswing_s=args.downswing_s,
        follow_s=args.follow_s,
    )


def run(args: argparse.Namespace) -> int:
    """Run `golf-swing synth`; returns the exit code (2 for bad arguments or input)."""
    try:
        cfg = config_from_args(args)
        if not Path(args.mocap).is_file():
            raise FileNotFoundError(f"mocap file not found: {args.mocap}")
        if Path(args.out).exists():
            raise ValueError(f"output bag {args.out} exists already; refusing to overwrite it")
        summary = synthesize_to_bag(args.mocap, args.out, cfg, storage=args.storage, progress=True)
    except (ValueError, FileNotFoundError) as exc:
        print(f"golf-swing synth: error: {exc}", file=sys.stderr)
        return 2
    phases = ", ".join(f"{k} {v}" for k, v in summary.phase_frames.items())
    print(
        f"wrote {summary.path}: {summary.frames} frames ({cfg.width}x{cfg.height} @ {cfg.fps:g} fps), "
        f"{summary.size_bytes / 1e6:.1f} MB; key frames: {phases}; tempo {summary.timing.tempo:.2f}, "
        f"downswing {summary.timing.downswing:.3f} s"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (the `golf-swing` dispatcher calls add_arguments / run)."""
    parser = argparse.ArgumentParser(prog="golf-swing synth", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
