"""The contract table is consistent and every type resolves in the typestore and in rclpy."""

import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from golf_msgs_py import contract
from golf_msgs_py.qos import bag_qos, offline_image_qos, qos_for
from golf_msgs_py.typestore import check_contract, msg_class, msgtype_of, typestore


def test_names_unique_and_lookup() -> None:
    assert len(contract.BY_NAME) == len(contract.ALL_TOPICS)
    assert contract.topic("/golf/club") is contract.CLUB
    with pytest.raises(KeyError, match="/nope"):
        contract.topic("/nope")


def test_every_type_in_typestore_and_rclpy() -> None:
    check_contract()
    store = typestore()
    for t in contract.ALL_TOPICS:
        assert t.msgtype in store.fielddefs
        assert msgtype_of(msg_class(t.msgtype)) == t.msgtype


def test_msg_class_errors() -> None:
    with pytest.raises(ValueError, match="pkg/msg/Name"):
        msg_class("sensor_msgs/Image")
    with pytest.raises(ValueError, match="'sensor_msgs/msg/Nope'"):
        msg_class("sensor_msgs/msg/Nope")
    with pytest.raises(ValueError, match="'no_such_pkg/msg/X'"):
        msg_class("no_such_pkg/msg/X")


def test_qos_classes() -> None:
    img = qos_for(contract.IMAGE)
    assert img.reliability == ReliabilityPolicy.BEST_EFFORT
    assert qos_for(contract.IMAGE, offline=True).reliability == ReliabilityPolicy.RELIABLE
    assert offline_image_qos().depth >= 50
    info = qos_for(contract.CAMERA_INFO)
    assert info.durability == DurabilityPolicy.TRANSIENT_LOCAL and info.depth == 1
    assert qos_for(contract.CLUB, offline=True).reliability == ReliabilityPolicy.RELIABLE
    assert bag_qos(contract.CAMERA_INFO).durability.name == "TRANSIENT_LOCAL"
    assert bag_qos(contract.IMAGE).reliability.name == "BEST_EFFORT"
