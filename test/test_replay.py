"""ganav-ros replay: sqlite3 and MCAP bags, recording, and one clear error for bad bags or topics."""
import shutil
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_helpers import pin_domain, unique_domain

from ganav_core.bags.io import read_messages
from ganav_core.errors import GanavError
from ganav_ros.cli import main as ros_main
from ganav_ros.replay import replay

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"


@pytest.fixture(autouse=True)
def own_domain(monkeypatch):
    pin_domain(monkeypatch, unique_domain())


def _copy_as_sqlite(src: Path, dst: Path, topics: set[str]) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    with AnyReader([src]) as reader, Writer(dst, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {}
        for c in reader.connections:
            if c.topic in topics:
                conns[c.id] = writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
        for c, t, data in reader.messages([c for c in reader.connections if c.topic in topics]):
            writer.write(conns[c.id], t, data)


def test_sqlite3_bag_plays_and_records_into_an_mcap_bag(tmp_path):
    bag = tmp_path / "odom_sqlite"
    _copy_as_sqlite(SAMPLE_BAG, bag, {"/odom", "/goal_pose"})
    report = replay(bag, max_speed=True, record=tmp_path / "rec", record_topics=["/odom"], progress=False,
                    settle=0.5, wait=1.0)
    assert report.published == {"/odom": 150, "/goal_pose": 3}
    recorded = [m for _, _, _, m in read_messages(tmp_path / "rec", ["/odom"])]
    assert report.recorded["/odom"] == len(recorded) == 150
    original = [m for _, _, _, m in read_messages(SAMPLE_BAG, ["/odom"])]
    assert [m.pose.pose.position.x for m in recorded] == [m.pose.pose.position.x for m in original]
    # Independently readable with the mcap reader.
    from mcap.reader import make_reader

    mcap_file = next((tmp_path / "rec").glob("*.mcap"))
    with mcap_file.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert sum(summary.statistics.channel_message_counts.values()) == 150


def test_missing_topic_is_one_clear_error(tmp_path, capsys):
    assert ros_main(["replay", str(SAMPLE_BAG), "--topics", "/nope", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ganav-ros replay: error:") and "topic /nope is not in the bag" in err and "\n" not in err


def test_a_bag_cut_in_half_plays_what_is_there(tmp_path):
    broken = tmp_path / "truncated"
    shutil.copytree(SAMPLE_BAG, broken)
    mcap_file = next(broken.glob("*.mcap"))
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: len(data) // 2])
    lines = []
    report = replay(broken, max_speed=True, topics=["/odom"], progress=False, settle=0.1, wait=0.5,
                    log=lines.append)
    assert 0 < report.published["/odom"] < 150
    assert sum("is cut off" in line for line in lines) == 1


def test_corrupt_data_mid_bag_stops_cleanly_and_the_recording_stays_readable(tmp_path):
    broken = tmp_path / "corrupt"
    shutil.copytree(SAMPLE_BAG, broken)
    mcap_file = next(broken.glob("*.mcap"))
    data = bytearray(mcap_file.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 4096] = bytes(4096)  # a zeroed stretch inside a compressed chunk
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(GanavError, match=r"corrupt: bag is truncated or corrupt after \d+ messages"):
        replay(broken, max_speed=True, record=tmp_path / "rec", record_topics=["/odom"], progress=False,
               settle=0.3, wait=1.0)
    recorded = list(read_messages(tmp_path / "rec", ["/odom"]))  # closed properly: readable to that point
    assert 0 < len(recorded) < 150


def test_not_a_bag_and_an_existing_recording_are_refused(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metadata.yaml").write_text("nonsense: [")
    with pytest.raises(GanavError, match="cannot open bag"):
        replay(tmp_path / "junk", progress=False)
    with pytest.raises(GanavError, match="bag not found"):
        replay(tmp_path / "absent", progress=False)
    (tmp_path / "taken").mkdir()
    with pytest.raises(GanavError, match="already exists"):
        replay(SAMPLE_BAG, max_speed=True, topics=["/goal_pose"], record=tmp_path / "taken",
               record_topics=["/goal_pose"], progress=False)


def _bag_with_tf_static(path: Path) -> None:
    from ganav_core.bags import messages as m
    from ganav_core.bags.io import BagWriter
    from ganav_core.robots import load_robot
    from ganav_core.sim.frames import static_transforms

    start = 1_000_000_000
    with BagWriter(path) as bag:
        bag.write("/tf_static", m.TF_MESSAGE, m.tf_message(static_transforms(load_robot("jackal_j100")), start),
                  start, latched=True)
        for i in range(3):
            bag.write("/goal_pose", m.POSE_STAMPED, m.pose_stamped_msg(1.0 + i, 2.0, 0.0, 0.0, start + i), start + i)


def test_latched_topics_are_recorded_as_latched_and_unknown_types_are_skipped(tmp_path):
    from rosbags.highlevel import AnyReader

    from ganav_ros.replay import recorded_latched

    bag = tmp_path / "with_tf"
    _bag_with_tf_static(bag)
    with AnyReader([bag]) as reader:
        latched = {c.topic: recorded_latched(c) for c in reader.connections}
    assert latched == {"/tf_static": True, "/goal_pose": False}
    lines = []
    report = replay(bag, max_speed=True, progress=False, settle=0.1, wait=0.5, log=lines.append)
    try:
        import tf2_msgs.msg  # noqa: F401
    except ImportError:  # the PyPI ROS wheels carry no tf2_msgs: the whole-bag replay goes on without it
        assert report.published == {"/goal_pose": 3}
        assert any("skipping /tf_static" in line and "tf2_msgs/msg/TFMessage" in line for line in lines), lines
    else:
        assert report.published == {"/tf_static": 1, "/goal_pose": 3}
