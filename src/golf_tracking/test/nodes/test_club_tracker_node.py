"""club_tracker node over DDS (in-process, private context, domain 42): a rendered swing's images,
masks and plate in; one /golf/club and one /golf/mu_init per image with the source stamps, the
bounded latency, the four phase events, bad masks answered with NaN, parameter validation."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_harness import NodeHarness, private_context, run_node
from rclpy.context import Context
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, JointState, TimeReference

from golf_msgs_py import contract
from golf_msgs_py.convert import diagnostics_msg, msg_to_keypoints, msg_to_phase, msg_to_scalars
from golf_msgs_py.image import array_to_image
from golf_msgs_py.qos import qos_for
from golf_tracking.core.paths import data_path
from golf_tracking.core.segmentation.foreground import ForegroundModel
from golf_tracking.core.synth.synthesis import SynthConfig, Synthesizer
from golf_tracking.nodes.club_tracker import ClubTrackerNode

pytestmark = pytest.mark.dds
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
MOCAP = data_path("cmu_golf", "64_08.bvh")


@pytest.fixture(scope="module")
def swing() -> tuple[np.ndarray, list, list[np.ndarray], dict[str, int]]:
    syn = Synthesizer(MOCAP, SynthConfig(view="face-on", width=640, height=480, seed=7))
    frames = list(syn.frames())
    fg = ForegroundModel(background=syn.background)
    masks = [fg.apply(fr.image) for fr in frames]
    return syn.background, frames, masks, dict(syn.phase_frames)


class _Harness(NodeHarness[ClubTrackerNode]):
    def __init__(self, ctx: Context, node: ClubTrackerNode) -> None:
        super().__init__(ctx, node, "club_test_io")
        self.pub_img = self.io.create_publisher(
            Image, contract.IMAGE.name, qos_for(contract.IMAGE, offline=True)
        )
        self.pub_mask = self.io.create_publisher(
            Image, contract.FOREGROUND_MASK.name, qos_for(contract.FOREGROUND_MASK)
        )
        self.pub_bg = self.io.create_publisher(Image, contract.BACKGROUND.name, qos_for(contract.BACKGROUND))
        self.pub_diag = self.io.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS.name, qos_for(contract.DIAGNOSTICS)
        )
        self.club: list = []
        self.mu: list = []
        self.phases: list = []
        self.io.create_subscription(
            JointState,
            contract.CLUB.name,
            lambda m: self.club.append(msg_to_keypoints(m)),
            qos_for(contract.CLUB),
        )
        self.io.create_subscription(
            JointState,
            contract.MU_INIT.name,
            lambda m: self.mu.append(msg_to_scalars(m)),
            qos_for(contract.MU_INIT),
        )
        self.io.create_subscription(
            TimeReference,
            contract.SWING_PHASE.name,
            lambda m: self.phases.append(msg_to_phase(m)),
            qos_for(contract.SWING_PHASE),
        )
        self.start(lambda: self.pub_img.get_subscription_count() >= 1
                   and self.pub_mask.get_subscription_count() >= 1
                   and self.io.count_publishers(contract.CLUB.name) >= 1)

    def end_of_stream(self, images: int, last_stamp: int) -> None:
        """bag_player's end-of-stream marker."""
        self.pub_diag.publish(
            diagnostics_msg(
                last_stamp, contract.END_OF_STREAM, 0, "end of stream",
                {"images": images, "last_image_stamp_ns": str(last_stamp)},
            )
        )



def test_swing_through_the_node(swing: tuple[np.ndarray, list, list[np.ndarray], dict[str, int]]) -> None:
    plate, frames, masks, _ = swing

    def body(h: _Harness) -> None:
        node = h.node
        h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
        h.spin_until_true(lambda: node.has_plate)
        for k, (fr, m) in enumerate(zip(frames, masks, strict=True)):
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
            h.pub_mask.publish(array_to_image(m, "mono8", fr.stamp_ns, contract.CAMERA_FRAME))
            if k == 5:  # latency: images 0..5 sent, estimates final for 0..2 only (lookahead 3)
                h.spin_until_true(lambda: len(h.club) == 3)
                h.ex.spin_once(timeout_sec=0.1)
                assert len(h.club) == 3
        # offline, the end of the stream is the player's marker, not silence: nothing is flushed
        # before it (however long the wait), everything right after it
        h.spin_until_true(lambda: len(h.club) == len(frames) - 3)
        t_end = time.monotonic() + 2.0 * node.flush_timeout
        while time.monotonic() < t_end:
            h.ex.spin_once(timeout_sec=0.05)
        assert len(h.club) == len(frames) - 3  # the look-ahead is still held
        h.end_of_stream(len(frames), frames[-1].stamp_ns)
        h.spin_until_true(lambda: len(h.club) == len(frames) == len(h.mu) and len(h.phases) == 4)
        stamps = [fr.stamp_ns for fr in frames]
        assert [c.stamp_ns for c in h.club] == stamps
        assert [m.stamp_ns for m in h.mu] == stamps
        mu = np.array([m.values[0] for m in h.mu])
        assert np.all((mu >= 0) & (mu <= 1)) and mu[0] == 0.0 and mu[-1] > 0.95
        ang, hands = [], []
        for c, fr in zip(h.club, frames, strict=True):
            assert c.names == contract.CLUB_KEYPOINTS
            if c.confidence[0] <= 0:
                continue
            g = fr.club_px
            d = math.atan2(*(c.uv[1] - c.uv[0])[::-1]) - math.atan2(*(g[1] - g[0])[::-1])
            ang.append(abs(math.degrees((d + math.pi) % (2 * math.pi) - math.pi)))
            hands.append(float(np.linalg.norm(c.uv[0] - g[0])))
        assert len(ang) >= 0.95 * len(frames)
        assert np.median(ang) <= 3.0 and np.median(hands) <= 6.0
        got = {p.phase: stamps.index(p.event_stamp_ns) for p in h.phases}
        assert sorted(got) == sorted(contract.PHASES)
        assert got["address"] < got["top"] < got["impact"] < got["finish"]
        # (the phases' accuracy on tracked hands is measured by benchmarks/bench_club.py; on true hands
        # by test_phases.py)
        for p in h.phases:
            assert p.stamp_ns >= p.event_stamp_ns  # decided at or after the posture

    run_node(42, ClubTrackerNode, _Harness, {}, body)


def test_bad_mask_gives_nan_and_the_stream_goes_on(
    swing: tuple[np.ndarray, list, list[np.ndarray], dict[str, int]],
) -> None:
    plate, frames, masks, _ = swing

    def body(h: _Harness) -> None:
        node = h.node
        for k, (fr, m) in enumerate(zip(frames[:6], masks[:6], strict=True)):
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
            if k == 2:
                m = np.zeros((10, 10), np.uint8)  # wrong size for this image
            h.pub_mask.publish(array_to_image(m, "mono8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin_until_true(lambda: len(h.club) == 3)
        h.end_of_stream(6, frames[5].stamp_ns)
        h.spin_until_true(lambda: len(h.club) == 6)
        assert [c.stamp_ns for c in h.club] == [fr.stamp_ns for fr in frames[:6]]
        bad = h.club[2]
        assert np.isnan(bad.uv).all() and (bad.confidence == 0).all()
        assert node.errors == 1

    run_node(42, ClubTrackerNode, _Harness, {"use_background": False}, body)


def test_parameter_validation() -> None:
    with private_context(42) as ctx:
        with pytest.raises(ValueError, match="key_times"):
            ClubTrackerNode(context=ctx, parameter_overrides=[Parameter("key_times", value=[0.0, 0.5, 1.0])])
        with pytest.raises(ValueError, match="key_times"):
            ClubTrackerNode(
                context=ctx, parameter_overrides=[Parameter("key_times", value=[0.0, 0.8, 0.5, 1.0])]
            )
        with pytest.raises(ValueError, match="lookahead"):
            ClubTrackerNode(context=ctx, parameter_overrides=[Parameter("lookahead", value=-2)])


def test_offline_slow_masks_are_waited_for(
    swing: tuple[np.ndarray, list, list[np.ndarray], dict[str, int]],
) -> None:
    """Offline, a foreground node that is slow to deliver its first masks (a loaded machine) is waited
    for: the images keep waiting for their masks however long the silence, so the estimates are those
    of a run where every mask came at once."""
    plate, frames, masks, _ = swing
    n = 10

    def run(delay_s: float) -> list:
        got: list = []

        def body(h: _Harness) -> None:
            h.pub_bg.publish(array_to_image(plate, "bgr8", 0, contract.CAMERA_FRAME))
            h.spin_until_true(lambda: h.node.has_plate)
            for fr in frames[:n]:
                h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
            t_end = time.monotonic() + delay_s
            while time.monotonic() < t_end:
                h.ex.spin_once(timeout_sec=0.02)
            assert h.club == [] and h.node.mask_wait is None  # still waiting for the masks
            for fr, m in zip(frames[:n], masks[:n], strict=True):
                h.pub_mask.publish(array_to_image(m, "mono8", fr.stamp_ns, contract.CAMERA_FRAME))
            h.end_of_stream(n, frames[n - 1].stamp_ns)
            h.spin_until_true(lambda: len(h.club) == n)
            got.extend(h.club)

        run_node(43, ClubTrackerNode, _Harness, {"flush_timeout_s": 0.1}, body)
        return got

    slow, prompt = run(0.6), run(0.0)
    for a, b in zip(slow, prompt, strict=True):
        np.testing.assert_array_equal(a.uv, b.uv)
        np.testing.assert_array_equal(a.confidence, b.confidence)


def test_missing_masks_and_plate_do_not_stall_an_offline_run(
    swing: tuple[np.ndarray, list, list[np.ndarray], dict[str, int]],
) -> None:
    _, frames, _, _ = swing

    def body(h: _Harness) -> None:
        node = h.node
        t0 = time.monotonic()
        # images only: no foreground node, no plate in this "bag" (nobody publishes them)
        h.io.destroy_publisher(h.pub_mask)
        h.io.destroy_publisher(h.pub_bg)
        for fr in frames[:12]:
            h.pub_img.publish(array_to_image(fr.image, "bgr8", fr.stamp_ns, contract.CAMERA_FRAME))
        h.spin_until_true(lambda: len(h.club) == 12 - 3)  # processed without masks after one timeout
        assert time.monotonic() - t0 < 10.0  # one flush timeout, then no more waiting
        assert node.mask_wait == 2
        h.end_of_stream(12, frames[11].stamp_ns)
        h.spin_until_true(lambda: len(h.club) == 12 == len(h.mu))
        assert [c.stamp_ns for c in h.club] == [fr.stamp_ns for fr in frames[:12]]

    run_node(42, ClubTrackerNode, _Harness, {}, body)
