"""Stream plumbing without ROS: the join of a node's per-frame inputs by exact stamp."""

from golf_tracking.core.streams.joiner import FrameJoiner, JoinConfig, JoinedFrame, JoinStats

__all__ = ["FrameJoiner", "JoinConfig", "JoinStats", "JoinedFrame"]
