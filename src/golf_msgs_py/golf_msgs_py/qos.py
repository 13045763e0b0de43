"""rclpy QoS profiles (and the matching rosbag2 metadata QoS) for the contract's QoS classes.

* SENSOR  -- best effort, keep last 5, volatile: live camera images (drop rather than lag).
* LATCHED -- reliable, transient local, keep last 1: camera info, background plate; a late subscriber
  still receives the last message.
* RESULT  -- reliable, volatile, keep last 100: everything the graph computes.

Offline runs (replaying a bag) must be lossless, so the image topic is then published and subscribed
with :func:`offline_image_qos` (reliable, transient local, keep last 100) instead of SENSOR; every
image-consuming node has an ``offline`` parameter that selects it via ``qos_for(topic, offline=True)``.
A reliable (or transient-local) subscription does not match a best-effort (volatile) publisher, so
both ends of the image topic must agree.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from golf_msgs_py.contract import QosProfile, Topic

SENSOR_DEPTH = 5
RESULT_DEPTH = 100


def profile(kind: QosProfile) -> QoSProfile:
    """rclpy profile of a contract QoS class."""
    if kind is QosProfile.SENSOR:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SENSOR_DEPTH,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    if kind is QosProfile.LATCHED:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    if kind is QosProfile.RESULT:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RESULT_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    raise ValueError(f"unknown contract QoS class {kind!r}")


def offline_image_qos() -> QoSProfile:
    """Image QoS for lossless offline (bag) runs: reliable, transient local, keep last 100.

    Transient local lets a subscriber that matched a little late (discovery) still receive the
    images already published; the player's pacing keeps far fewer than 100 in flight."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RESULT_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_for(topic: Topic, *, offline: bool = False) -> QoSProfile:
    """rclpy profile for a contract topic; ``offline`` turns SENSOR topics reliable (lossless)."""
    if offline and topic.qos is QosProfile.SENSOR:
        return offline_image_qos()
    return profile(topic.qos)


# RMW_DURATION_INFINITE (INT64_MAX ns) as Jazzy's rosbag2 writes it in metadata.yaml.
_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def bag_qos(topic: Topic) -> Qos:
    """rosbags Qos (for metadata.yaml ``offered_qos_profiles``) of a contract topic's live profile."""
    p = profile(topic.qos)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=p.depth,
        reliability=(QosReliability.RELIABLE if p.reliability == ReliabilityPolicy.RELIABLE
                     else QosReliability.BEST_EFFORT),
        durability=(QosDurability.TRANSIENT_LOCAL
                    if p.durability == DurabilityPolicy.TRANSIENT_LOCAL else QosDurability.VOLATILE),
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )
