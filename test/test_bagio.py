"""bagio: both storages round-trip, metadata is what rosbag2 reads, and bad bags fail clearly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from bagfixtures import frame, image_stamp, make_bag

from golf_msgs_py import contract
from golf_msgs_py.convert import stamp_to_ns
from golf_msgs_py.image import image_to_array
from golf_tracking.bagio import (
    BagError,
    BagNotFoundError,
    BagReader,
    BagWriter,
    UnknownTopicError,
    cdr_header_stamp,
)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip(tmp_path: Path, storage: str) -> None:
    bag = make_bag(tmp_path / "b", n=5, storage=storage)
    with BagReader(bag) as r:
        assert r.storage == storage
        assert r.topics() == {contract.IMAGE.name: ("sensor_msgs/msg/Image", 5),
                              contract.CAMERA_INFO.name: ("sensor_msgs/msg/CameraInfo", 1),
                              contract.BACKGROUND.name: ("sensor_msgs/msg/Image", 1)}
        images = r.read(contract.IMAGE.name)
        assert [s for s, _ in images] == [image_stamp(i) for i in range(5)]
        for i, (_, msg) in enumerate(images):
            assert stamp_to_ns(msg.header.stamp) == image_stamp(i)
            np.testing.assert_array_equal(image_to_array(msg), frame(i))
        raw = list(r.messages([contract.IMAGE.name]))
        assert [cdr_header_stamp(d) for *_, d in raw] == [image_stamp(i) for i in range(5)]
        later = list(r.messages([contract.IMAGE.name], start_ns=image_stamp(3)))
        assert len(later) == 2
        stamps = [s for _, _, s, _ in r.messages()]
        assert stamps == sorted(stamps)


def test_metadata_for_ros2_bag_info(tmp_path: Path) -> None:
    meta = yaml.safe_load((make_bag(tmp_path / "b", n=3) / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["custom_data"] == {}
    assert info["message_count"] == 5 and info["relative_file_paths"] == ["b.mcap"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    img = topics[contract.IMAGE.name]
    assert img["message_count"] == 3 and img["topic_metadata"]["serialization_format"] == "cdr"
    qos = img["topic_metadata"]["offered_qos_profiles"][0]
    assert (qos["reliability"], qos["durability"], qos["depth"]) == ("best_effort", "volatile", 5)
    latched = topics[contract.CAMERA_INFO.name]["topic_metadata"]["offered_qos_profiles"][0]
    assert (latched["reliability"], latched["durability"]) == ("reliable", "transient_local")
    assert img["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    text = (tmp_path / "b" / "metadata.yaml").read_text()
    assert all(line.strip() != "" for line in text.splitlines())
    assert any(line.strip().startswith("type_description_hash: RIHS01_") for line in text.splitlines())


def test_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError, match="nope.*does not exist"):
        BagReader(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no metadata.yaml"):
        BagReader(tmp_path / "empty")


def test_corrupt_metadata(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "b", n=2)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, mapping\n")
    with pytest.raises(BagError, match=f"bag {bag} cannot be read"):
        BagReader(bag)


def test_corrupt_storage_file(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "b", n=4)
    f = bag / "b.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 3])  # truncated recording
    with pytest.raises(BagError, match=str(bag)):
        with BagReader(bag) as r:
            list(r.messages())


def test_unknown_topic(tmp_path: Path) -> None:
    with BagReader(make_bag(tmp_path / "b", n=1)) as r:
        with pytest.raises(UnknownTopicError, match="no topic /golf/club.*it has: /camera"):
            r.read("/golf/club")
        with pytest.raises(UnknownTopicError, match="/x"):
            list(r.messages(["/x"]))


def test_writer_refuses_overwrite_and_wrong_type(tmp_path: Path) -> None:
    bag = make_bag(tmp_path / "b", n=1)
    with pytest.raises(BagError, match="exists already"):
        BagWriter(bag)
    with pytest.raises(BagError, match="storage must be one of"):
        BagWriter(tmp_path / "c", storage="zip")  # type: ignore[arg-type]  # the wrong value under test
    from sensor_msgs.msg import JointState

    with BagWriter(tmp_path / "d") as w:
        with pytest.raises(BagError, match="carries sensor_msgs/msg/Image in the contract"):
            w.write(contract.IMAGE.name, JointState(), 0)


def test_close_on_error_keeps_what_was_written(tmp_path: Path) -> None:
    from sensor_msgs.msg import JointState

    with pytest.raises(RuntimeError):
        with BagWriter(tmp_path / "p") as w:
            w.write(contract.CLUB.name, JointState(), 5)
            raise RuntimeError("crash mid-recording")
    with BagReader(tmp_path / "p") as r:
        assert r.topics()[contract.CLUB.name] == ("sensor_msgs/msg/JointState", 1)
