"""Stand-in graph nodes for the pipeline tests (importable by the --processes subprocesses too).

FakeMaskNode publishes, per image, a mono8 mask (channel 0 > 127) on /golf/foreground_mask and a club
Keypoints message whose hands are at the image's brightest-pixel position: deterministic functions of
the input, so tests can recompute them from the input bag.
"""

from __future__ import annotations

import time

import numpy as np
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import Image, JointState

from golf_msgs_py import contract
from golf_msgs_py.convert import keypoints_to_msg, stamp_to_ns
from golf_msgs_py.image import array_to_image, bgr_from_image
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import Keypoints
from golf_tracking.nodes.base import Diagnostics, declare_param, run_node


def expected_outputs(bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mask (H, W) uint8, hands/club_head uv (2, 2)) for one image."""
    mask = np.where(bgr[:, :, 0] > 127, 255, 0).astype(np.uint8)
    v, u = np.unravel_index(int(np.argmax(bgr[:, :, 2])), bgr.shape[:2])
    return mask, np.array([[u, v], [u + 1.5, v - 2.25]], float)


class FakeMaskNode(Node):
    DROP_EVERY = 0
    DELAY_S = 0.0

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("fake_mask", context=context, parameter_overrides=parameter_overrides)
        self.offline = declare_param(self, "offline", False, "reliable image QoS", read_only=True)
        self.delay_s = declare_param(self, "delay_s", self.DELAY_S, "sleep per image (a slow node)",
                                     float_range=(0.0, 10.0, 0.0))
        self.drop_every = declare_param(self, "drop_every", self.DROP_EVERY,
                                        "publish nothing for every n-th image (0 = never)")
        self.exit_after = declare_param(self, "exit_after", 0, "stop cleanly (exit code 0) after n "
                                        "images (a node that quits; 0 = never)")
        self.done: Future = Future()  # run_node spins until it completes
        self.mask_pub = self.create_publisher(Image, contract.FOREGROUND_MASK.name,
                                              qos_for(contract.FOREGROUND_MASK))
        self.club_pub = self.create_publisher(JointState, contract.CLUB.name, qos_for(contract.CLUB))
        self.create_subscription(Image, contract.IMAGE.name, self.on_image,
                                 qos_for(contract.IMAGE, offline=self.offline))
        self.diag = Diagnostics(self)
        self.received: list[int] = []
        self.published = 0

    def on_image(self, msg: Image) -> None:
        t = time.perf_counter()
        stamp = stamp_to_ns(msg.header.stamp)
        self.received.append(stamp)
        if self.delay_s:
            time.sleep(self.delay_s)
        if self.drop_every and len(self.received) % self.drop_every == 0:
            return  # a broken node: the pipeline must report the lost frame
        mask, uv = expected_outputs(bgr_from_image(msg))
        self.mask_pub.publish(array_to_image(mask, "mono8", stamp, msg.header.frame_id))
        self.club_pub.publish(keypoints_to_msg(Keypoints(stamp, msg.header.frame_id,
                                                         contract.CLUB_KEYPOINTS, uv, np.array([1.0, 0.5]))))
        self.published += 1
        self.diag.record(time.perf_counter() - t, stamp)
        if self.exit_after and len(self.received) >= self.exit_after and not self.done.done():
            self.done.set_result(None)


class FakeLossyNode(FakeMaskNode):
    DROP_EVERY = 4


class FakeSlowNode(FakeMaskNode):
    DELAY_S = 0.05


def main(args: list[str] | None = None) -> int:
    return run_node(FakeMaskNode, args)
