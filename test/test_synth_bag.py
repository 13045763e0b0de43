"""A synthetic bag from `golf-swing synth` holds the contract topics and replays through bag_player."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import (
    msg_to_intrinsics,
    msg_to_joint_angles,
    msg_to_keypoints,
    msg_to_phase,
    msg_to_points3d,
    stamp_to_ns,
)
from golf_msgs_py.image import bgr_from_image, image_to_array
from golf_tracking.bagio import BagReader
from golf_tracking.commands.synth import GT_CAMERA_INFO, GT_SYNTH, synthesize_to_bag
from golf_tracking.core.mocap.skeleton import ARTICULATED_INDEX
from golf_tracking.core.model.urdf import URDF_JOINT_NAMES, joint_angles_to_rotations
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer

MOCAP = Path(__file__).resolve().parents[1] / "src/golf_tracking/golf_tracking/data/cmu_golf/64_08.bvh"
CFG = SynthConfig(width=96, height=72, frames_range=(200, 260), seed=2)  # top .. past impact


@pytest.fixture(scope="module")
def synth_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "bag"
    summary = synthesize_to_bag(MOCAP, out, CFG)
    assert summary.frames == 15 and summary.size_bytes > 0
    return out


def test_bag_contents_match_the_generator(synth_bag: Path) -> None:
    syn = Synthesizer(MOCAP, CFG)
    frames = list(syn.frames())
    with BagReader(synth_bag) as bag:
        topics = bag.topics()
        for t in (
            contract.IMAGE,
            contract.GT_JOINTS_3D,
            contract.GT_ROOT_POSE,
            contract.GT_JOINTS_2D,
            contract.GT_CLUB,
            contract.GT_MASK,
            contract.GT_JOINT_STATES,
        ):
            assert topics[t.name] == (t.msgtype, len(frames)), t.name
        assert topics[contract.CAMERA_INFO.name][1] == 1 and topics[contract.BACKGROUND.name][1] == 1
        nominal = msg_to_intrinsics(bag.read(contract.CAMERA_INFO.name)[0][1])
        true = msg_to_intrinsics(bag.read(GT_CAMERA_INFO)[0][1])
        assert nominal.fx == pytest.approx(1.05 * true.fx) and true.fx == pytest.approx(0.94 * 96)
        synth = dict(zip(bag.read(GT_SYNTH)[0][1].name, bag.read(GT_SYNTH)[0][1].position, strict=True))
        assert synth["body_scale"] == 1.0 and synth["focal_px"] == pytest.approx(true.fx)
        images = bag.read(contract.IMAGE.name)
        masks = bag.read(contract.GT_MASK.name)
        j2d = bag.read(contract.GT_JOINTS_2D.name)
        j3d = bag.read(contract.GT_JOINTS_3D.name)
        js = bag.read(contract.GT_JOINT_STATES.name)
        for f, (_, m) in zip(frames, js, strict=True):
            ja = msg_to_joint_angles(m)
            assert ja.names == URDF_JOINT_NAMES and ja.frame_id == contract.GOLFER_FRAME
            # the angles reproduce the rendered pose's local rotations
            np.testing.assert_allclose(
                joint_angles_to_rotations(ja.positions)[ARTICULATED_INDEX],
                f.joint_rotations[ARTICULATED_INDEX],
                atol=1e-9,
            )
        for f, (st, im), (_, mk), (_, kp), (_, p3) in zip(frames, images, masks, j2d, j3d, strict=True):
            assert st == f.stamp_ns == stamp_to_ns(im.header.stamp)
            assert im.encoding == "bgr8" and im.header.frame_id == contract.CAMERA_FRAME
            assert np.array_equal(bgr_from_image(im), f.image)
            assert np.array_equal(np.greater(image_to_array(mk), 0), f.mask)
            np.testing.assert_allclose(msg_to_keypoints(kp).uv, f.joints_px)
            np.testing.assert_allclose(msg_to_points3d(p3).positions, f.joints_cam)
        if contract.GT_PHASES.name in topics:
            for _, m in bag.read(contract.GT_PHASES.name):
                ev = msg_to_phase(m)
                assert ev.event_stamp_ns == syn.phase_stamps_ns[ev.phase]


def _stamps_into(out: list[int]) -> Callable[[Image | JointState], None]:
    """A subscription callback appending each message's header stamp (ns) to ``out``."""
    return lambda m: out.append(stamp_to_ns(m.header.stamp))


@pytest.mark.dds
def test_replays_through_bag_player(synth_bag: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from golf_msgs_py.qos import qos_for
    from golf_tracking.nodes.bag_player import BagPlayerNode

    monkeypatch.setenv("ROS_DOMAIN_ID", "31")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    got: dict[str, list[int]] = {"img": [], "mask": [], "club": []}
    try:
        sink = rclpy.create_node("synth_sink", context=ctx)
        sink.create_subscription(
            Image,
            contract.IMAGE.name,
            _stamps_into(got["img"]),
            qos_for(contract.IMAGE, offline=True),
        )
        sink.create_subscription(
            Image,
            contract.GT_MASK.name,
            _stamps_into(got["mask"]),
            qos_for(contract.GT_MASK),
        )
        sink.create_subscription(
            JointState,
            contract.GT_CLUB.name,
            _stamps_into(got["club"]),
            qos_for(contract.GT_CLUB),
        )
        player = BagPlayerNode(
            context=ctx,
            parameter_overrides=[
                Parameter("bag", value=str(synth_bag)),
                Parameter("rate", value=0.0),
                Parameter("offline", value=True),
                Parameter("wait_subscribers", value=1),
            ],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(sink)
        ex.add_node(player)
        ex.spin_until_future_complete(player.done, timeout_sec=300.0)
        assert player.done.done()
        stats = player.done.result()
        assert stats["images"] == 15
        with BagReader(synth_bag) as bag:
            want = [s for s, _ in bag.read(contract.IMAGE.name)]
        end = time.monotonic() + 300.0  # drain what is in flight; only a hang reaches the bound
        while min(len(v) for v in got.values()) < len(want) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert got["img"] == want
        assert got["mask"] == want and got["club"] == want
        ex.shutdown()
        player.destroy_node()
        sink.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
