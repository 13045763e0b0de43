"""swing_metrics node: fitted 3-D joints + swing phases -> coaching metrics per frame.

Subscribes ``/golf/joints_3d`` (the motion optimizer's fit, camera frame, m) and ``/golf/swing_phase``
(the club tracker's key-posture events); publishes ``/golf/swing_metrics`` (named scalars, SI units,
names in :data:`golf_tracking.core.metrics.swing.METRIC_NAMES`) -- exactly one message per joints_3d
message, with its stamp, NaN for what is not known yet. The last message of a swing therefore holds
the whole swing's tempo, hand speeds and turns (swing.json's ``metrics``). The algorithm is
:func:`golf_tracking.core.metrics.swing.compute_metrics`, evaluated on the history so far.

Lead and trail sides follow the golfer's handedness on the latched ``/golf/stroke`` (the motion
optimizer's choice; right-handed until it comes).

A new address event after a finish starts a new swing: the history and phases before it are dropped,
so a live camera watching several swings reports each on its own. ``max_frames`` bounds the history.
A joints_3d message that is malformed or older than the last one is reported and answered with the
current metrics, so the stream never stalls. The motion optimizer publishes no joints_3d for a frame it
could not fit (its ``/golf/joint_states`` message is then all NaN): such a frame is answered with the
current metrics as soon as that joint_states message arrives, and counted as invalid on /diagnostics,
so the graph never waits for a message that will not come.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.context import Context
from rclpy.parameter import Parameter

from golf_msgs_py import contract
from golf_msgs_py.convert import msg_to_phase, msg_to_points3d, msg_to_scalars, scalars_to_msg, stamp_to_ns
from golf_msgs_py.qos import qos_for
from golf_msgs_py.types import NamedScalars
from golf_msgs_py.typestore import msg_class
from golf_tracking.core.metrics.swing import METRIC_NAMES, compute_metrics
from golf_tracking.core.mocap.skeleton import JOINT_NAMES
from golf_tracking.nodes.base import GolfNode, declare_param, run_node


class SwingMetricsNode(GolfNode):
    """Thin ROS wrapper around :func:`compute_metrics` (see the module docstring)."""

    def __init__(self, *, context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("swing_metrics", context=context, parameter_overrides=parameter_overrides)
        self.max_frames: int = declare_param(
            self, "max_frames", 1800, "Frames of 3-D history kept for one swing (60 s at 30 fps)",
            int_range=(3, 1_000_000, 1), read_only=True)
        self._stamps: deque[int] = deque(maxlen=self.max_frames)
        self._joints: deque[np.ndarray] = deque(maxlen=self.max_frames)
        self._phases: dict[str, int] = {}
        self._metrics = dict.fromkeys(METRIC_NAMES, float("nan"))
        self.handedness = "right"  # lead / trail sides: /golf/stroke's choice once published
        out = contract.METRICS
        self._pub = self.create_publisher(msg_class(out.msgtype), out.name, qos_for(out))
        for topic, cb in ((contract.JOINTS_3D, self._on_joints), (contract.SWING_PHASE, self._on_phase),
                          (contract.JOINT_STATES, self._on_joint_states),
                          (contract.STROKE, self._on_stroke)):
            self.create_subscription(msg_class(topic.msgtype), topic.name, cb, qos_for(topic))

    def _on_stroke(self, msg: Any) -> None:
        """The motion optimizer's choice: its handedness sets the lead side of the metrics."""
        try:
            left = msg_to_scalars(msg).as_dict().get("left_handed", 0.0)
        except ValueError as exc:
            self.get_logger().error(f"{contract.STROKE.name} ignored: {exc}")
            return
        self.handedness = "left" if left > 0.5 else "right"

    @property
    def phases(self) -> dict[str, int]:
        """Key postures of the current swing seen so far: phase name -> image stamp, ns."""
        return dict(self._phases)

    def _on_phase(self, msg: Any) -> None:
        ev = msg_to_phase(msg)
        if ev.phase not in contract.PHASES:
            self.get_logger().warning(f"ignoring unknown swing phase {ev.phase!r}")
            return
        finish = self._phases.get("finish")
        if ev.phase == "address" and finish is not None and ev.event_stamp_ns > finish:
            self._phases.clear()  # the next swing
            while self._stamps and self._stamps[0] < ev.event_stamp_ns:
                self._stamps.popleft()
                self._joints.popleft()
        self._phases[ev.phase] = ev.event_stamp_ns

    def _on_joint_states(self, msg: Any) -> None:
        """An all-NaN joint_states message: the frame was not fitted and has no joints_3d."""
        position = np.asarray(msg.position, dtype=float)
        if position.size and np.isfinite(position).any():
            return  # fitted: its joints_3d message follows
        stamp = stamp_to_ns(msg.header.stamp)
        self._publish(stamp)
        self.diag.invalid(stamp, "frame not fitted by the motion optimizer", level=1)

    def _on_joints(self, msg: Any) -> None:
        t0 = time.perf_counter()
        self.diag.start()
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            pts = msg_to_points3d(msg).positions
            if pts.shape != (len(JOINT_NAMES), 3):
                raise ValueError(f"expected {len(JOINT_NAMES)} joints (skeleton order), got {pts.shape[0]}")
            if self._stamps and stamp <= self._stamps[-1]:
                raise ValueError(f"stamp {stamp} ns is not after the previous {self._stamps[-1]} ns")
        except ValueError as exc:
            self.get_logger().error(f"joints_3d at {stamp} ns ignored: {exc}")
            self.diag.invalid(stamp, str(exc), level=1)
        else:
            self._stamps.append(stamp)
            self._joints.append(pts)
            self._metrics = compute_metrics(np.fromiter(self._stamps, np.int64, len(self._stamps)),
                                            np.stack(self._joints), self._phases,
                                            handedness=self.handedness)
        self._publish(stamp)
        self.diag.record(time.perf_counter() - t0, stamp)

    def _publish(self, stamp: int) -> None:
        """The current metrics, stamped ``stamp`` (ns)."""
        names = tuple(self._metrics)
        self._pub.publish(scalars_to_msg(NamedScalars(
            stamp, contract.METRICS.frame_id, names, np.array([self._metrics[n] for n in names]))))
        self.diag.set("frames", float(len(self._stamps)))

def main(args: Sequence[str] | None = None) -> int:
    return run_node(SwingMetricsNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
