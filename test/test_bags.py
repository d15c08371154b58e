"""`ganav bag make` bags read back with rosbags and, independently, with mcap + mcap-ros2-support."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ganav_core.bags import (
    compressed_to_numpy,
    image_to_numpy,
    pointcloud_to_numpy,
    read_messages,
    stamp_ns,
    summarize_bag,
)
from ganav_core.bags import make as bag_make
from ganav_core.bags.make import BAG_START_NS, MakeBagConfig, make_bag
from ganav_core.cli import main
from ganav_core.errors import GanavError
from ganav_core.groups import RUGD_6_GROUPS
from ganav_core.sim import make_world

CONFIG = MakeBagConfig(scenario="trail", seed=2, duration=1.0, robot="jackal", width=160, height=120)
EXPECTED = {
    "/camera/image_raw": ("sensor_msgs/msg/Image", 10),
    "/camera/camera_info": ("sensor_msgs/msg/CameraInfo", 10),
    "/lidar/points": ("sensor_msgs/msg/PointCloud2", 10),
    "/odom": ("nav_msgs/msg/Odometry", 50),
    "/goal_pose": ("geometry_msgs/msg/PoseStamped", 1),
    "/ganav/groups_gt": ("sensor_msgs/msg/Image", 10),
    "/ganav/classes_gt": ("sensor_msgs/msg/Image", 10),
    "/tf_static": ("tf2_msgs/msg/TFMessage", 1),
}


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("bags") / "trail"
    report = make_bag(out, CONFIG)
    return out, report


def _mcap_file(path: Path) -> Path:
    (only,) = list(path.glob("*.mcap"))
    return only


def test_metadata_is_rosbag2_version_9_on_mcap(bag):
    out, _ = bag
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == [_mcap_file(out).name]
    assert sorted(p.name for p in out.iterdir()) == sorted(["metadata.yaml", _mcap_file(out).name])


def test_rosbags_reads_every_topic_with_its_type_count_and_stamps(bag):
    out, report = bag
    summary = summarize_bag(out)
    assert {t: (summary.topics[t], summary.counts[t]) for t in summary.topics} == EXPECTED
    assert report.counts == {t: n for t, (_, n) in EXPECTED.items()}
    world = make_world(CONFIG.scenario, CONFIG.seed)
    scans, images, groups, classes = [], [], [], []
    for topic, _msgtype, log_time, msg in read_messages(out):
        stamps = [stamp_ns(t) for t in msg.transforms] if topic == "/tf_static" else [stamp_ns(msg)]
        assert set(stamps) == {log_time} and log_time >= BAG_START_NS
        if topic == "/camera/image_raw":
            assert (msg.encoding, msg.width, msg.height, msg.step) == ("rgb8", 160, 120, 480)
            images.append(image_to_numpy(msg))
            assert msg.header.frame_id == "camera_optical"
        elif topic == "/ganav/groups_gt":
            assert msg.encoding == "mono8"
            groups.append(image_to_numpy(msg))
        elif topic == "/ganav/classes_gt":
            classes.append(image_to_numpy(msg))
        elif topic == "/camera/camera_info":
            assert msg.distortion_model == "plumb_bob" and np.all(msg.d == 0)
            k = msg.k.reshape(3, 3)
            assert k[0, 0] == pytest.approx(80 / np.tan(np.radians(35))) and (k[0, 2], k[1, 2]) == (79.5, 59.5)
            assert np.allclose(msg.p.reshape(3, 4)[:, :3], k)
        elif topic == "/lidar/points":
            assert msg.header.frame_id == "lidar" and msg.height == 1
            assert [f.name for f in msg.fields] == ["x", "y", "z", "intensity", "ring"]
            assert msg.point_step == 20 and len(msg.data) == msg.width * 20
            scans.append(pointcloud_to_numpy(msg))
        elif topic == "/odom":
            assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
        elif topic == "/goal_pose":
            assert (msg.pose.position.x, msg.pose.position.y) == pytest.approx((world.goal.x, world.goal.y))
        elif topic == "/tf_static":  # jackal.yaml: base_link on the ground, the sensors' frames under it
            assert log_time == BAG_START_NS
            assert {(t.header.frame_id, t.child_frame_id) for t in msg.transforms} == {
                ("base_link", "base_footprint"), ("base_link", "camera_link"), ("camera_link", "camera_optical"),
                ("base_link", "lidar")}
    assert [len(s) for s in scans] == report.points_per_scan and min(report.points_per_scan) > 10000
    assert all(set(np.unique(s[:, 4])) <= set(range(16)) for s in scans)
    lut = np.array(list(RUGD_6_GROUPS) + [255] * (256 - len(RUGD_6_GROUPS)), np.uint8)
    for g, c in zip(groups, classes):
        assert np.array_equal(g, lut[c])
    assert len(images) == 10 and images[0].shape == (120, 160, 3)


def test_mcap_reader_decodes_the_same_bag_independently(bag):
    out, report = bag
    decoder = DecoderFactory()
    counts, widths = {}, []
    with open(_mcap_file(out), "rb") as f:
        reader = make_reader(f, decoder_factories=[decoder])
        summary = reader.get_summary()
        channels = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert channels == {t: msgtype for t, (msgtype, _) in EXPECTED.items()}
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
        for _schema, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            header = msg.transforms[0].header if channel.topic == "/tf_static" else msg.header
            stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            assert stamp == message.log_time == message.publish_time
            if channel.topic in ("/camera/image_raw", "/ganav/groups_gt"):
                channels_ = 3 if channel.topic == "/camera/image_raw" else 1
                assert (msg.width, msg.height, len(msg.data)) == (160, 120, 160 * 120 * channels_)
            if channel.topic == "/lidar/points":
                widths.append(msg.width)
                assert len(msg.data) == msg.width * msg.point_step
                assert [(f.name, f.offset, f.datatype) for f in msg.fields] == [
                    ("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("ring", 16, 4)]
    assert counts == {t: n for t, (_, n) in EXPECTED.items()}
    assert widths == report.points_per_scan


def test_compressed_bag_carries_jpeg_images(tmp_path):
    config = MakeBagConfig(scenario="walkway", seed=1, duration=0.3, width=96, height=64, compressed=True,
                           lidar_azimuth_step=2.0)
    make_bag(tmp_path / "c", config)
    summary = summarize_bag(tmp_path / "c")
    assert "/camera/image_raw" not in summary.topics
    assert summary.topics["/camera/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert summary.counts["/camera/image_raw/compressed"] == 3 and summary.counts["/odom"] == 15
    for _, _, _, msg in read_messages(tmp_path / "c", ["/camera/image_raw/compressed"]):
        assert msg.format == "rgb8; jpeg compressed bgr8"
        assert compressed_to_numpy(msg).shape == (64, 96, 3)


def test_same_config_same_bag_bytes(tmp_path):
    config = MakeBagConfig(scenario="off_road", seed=5, duration=0.2, width=64, height=48, lidar_azimuth_step=2.0)
    make_bag(tmp_path / "1" / "bag", config)
    make_bag(tmp_path / "2" / "bag", config)
    assert _mcap_file(tmp_path / "1" / "bag").read_bytes() == _mcap_file(tmp_path / "2" / "bag").read_bytes()


@pytest.mark.parametrize("changes,message", [
    (dict(scenario="beach"), "unknown scenario 'beach'"),
    (dict(robot="tank"), "unknown robot 'tank'; known robots: husky, jackal"),
    (dict(duration=-1.0), "--duration must be a positive"),
    (dict(duration=0.0), "--duration must be a positive"),
])
def test_bad_input_is_one_clear_error_and_writes_nothing(tmp_path, changes, message):
    config = MakeBagConfig(**{**CONFIG.__dict__, **changes})
    with pytest.raises(GanavError, match=message):
        make_bag(tmp_path / "out", config)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_holding_another_bag_is_refused_and_left_alone(bag, tmp_path):
    out, _ = bag
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    other = MakeBagConfig(**{**CONFIG.__dict__, "seed": 3})
    with pytest.raises(GanavError, match="already holds a different bag"):
        make_bag(out, other)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in out.parent.iterdir() if ".partial" in p.name]
    assert make_bag(out, CONFIG).skipped  # the very same bag: nothing to do
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(GanavError, match="not empty and holds no bag"):
        make_bag(tmp_path / "notes", CONFIG)


def test_a_failure_mid_recording_leaves_nothing_half_written(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = bag_make.SimSession.lidar_scan

    def failing(self):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("sensor died")
        return real(self)

    monkeypatch.setattr(bag_make.SimSession, "lidar_scan", failing)
    with pytest.raises(RuntimeError):
        make_bag(tmp_path / "out", MakeBagConfig(**{**CONFIG.__dict__, "duration": 0.5}))
    assert list(tmp_path.iterdir()) == []


def test_cli_prints_one_line_errors_and_a_json_report(tmp_path, capsys):
    code = main(["bag", "make", "--out", str(tmp_path / "x"), "--scenario", "trail", "--seed", "1",
                 "--duration", "-2", "--robot", "jackal"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--duration must be a positive" in err
    code = main(["bag", "make", "--out", str(tmp_path / "y"), "--scenario", "walkway", "--seed", "1",
                 "--duration", "0.2", "--robot", "husky", "--width", "64", "--height", "48",
                 "--lidar-azimuth-step", "2"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["counts"]["/odom"] == 10 and report["image_size"] == [64, 48]
    assert main(["bag", "info", str(tmp_path / "y")]) == 0
    assert json.loads(capsys.readouterr().out)["topics"]["/lidar/points"]["count"] == 2
