"""ganav_core.bags.inspect and .wiring (no ROS): counts, rates and times against hand-computed values,
frame ids read from the CDR bytes, and the topics a Clearpath-like bag and the sample bag wire to."""
import json
import shlex
from pathlib import Path

import numpy as np
import pytest
from clearpath_bag import CAMERA_FRAME, LIDAR_FRAME, NS, START, robot_profile, write_bag

from ganav_core.bags import messages as m
from ganav_core.bags.inspect import BagInspection, TopicInfo, header_frame, inspect_bag
from ganav_core.bags.wiring import suggest_wiring
from ganav_core.cli import main as ganav_main
from ganav_core.errors import GanavError

SAMPLE_BAG = Path(__file__).resolve().parents[1] / "bags" / "sample_trail"
CAM = f"{NS}/sensors/camera_0"


@pytest.fixture(scope="module")
def clearpath(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clearpath")
    write_bag(folder / "bag", robot_profile(folder / "robot.yaml"))
    return folder / "bag"


def test_counts_rates_and_times_are_the_hand_computed_ones(clearpath):
    insp = inspect_bag(clearpath)
    t = insp.topics
    assert insp.storage == "mcap" and insp.start_ns == START and insp.end_ns == START + 1_980_000_000
    # count, first and last log time (ms after START), rate = (count - 1) / span
    expected = {f"{NS}/platform/odom/filtered": (100, 0, 1980, 50.0), f"{NS}/platform/odom": (50, 0, 1960, 25.0),
                f"{CAM}/color/compressed": (20, 0, 1900, 10.0), f"{CAM}/depth/image": (20, 0, 1900, 10.0),
                f"{NS}/sensors/lidar3d_0/points": (20, 40, 1940, 10.0), f"{CAM}/points": (10, 20, 1820, 5.0),
                f"{NS}/tf": (4, 0, 600, 5.0), f"{NS}/tf_static": (1, 0, 0, None)}
    for topic, (count, first_ms, last_ms, rate) in expected.items():
        info = t[topic]
        assert (info.count, info.first_ns, info.last_ns) == (count, START + first_ms * 10**6,
                                                             START + last_ms * 10**6), topic
        assert info.rate_hz == (None if rate is None else pytest.approx(rate, rel=1e-9)), topic
    assert len(t) == 11 and sum(i.count for i in t.values()) == 285


def test_frames_children_transforms_and_sensor_details(clearpath):
    t = inspect_bag(clearpath).topics
    assert t[f"{CAM}/color/compressed"].frame_ids == [CAMERA_FRAME]
    assert t[f"{CAM}/depth/camera_info"].frame_ids == ["camera_0_depth_optical_frame"]
    assert t[f"{NS}/sensors/lidar3d_0/points"].frame_ids == [LIDAR_FRAME]
    odom = t[f"{NS}/platform/odom/filtered"]
    assert (odom.frame_ids, odom.child_frame_ids) == (["odom"], ["base_link"])
    assert t[f"{NS}/tf"].transforms == ["odom -> base_link"] and t[f"{NS}/tf"].frame_ids == []
    assert t[f"{NS}/tf_static"].transforms == [
        "base_link -> base_footprint", "base_link -> camera_0_color_frame",
        "camera_0_color_frame -> camera_0_color_optical_frame", f"base_link -> {LIDAR_FRAME}"]
    lidar = t[f"{NS}/sensors/lidar3d_0/points"].detail
    assert lidar["fields"] == {"x": "float32", "y": "float32", "z": "float32", "intensity": "float32",
                               "ring": "uint16", "time": "float32"}
    assert lidar["offsets"]["time"] == 18 and lidar["point_step"] == 22 and lidar["xyz_float32"]
    assert t[f"{CAM}/color/compressed"].detail == {"format": "rgb8; jpeg compressed bgr8", "encoding": "rgb8"}
    assert t[f"{CAM}/depth/image"].detail == {"encoding": "16UC1", "width": 64, "height": 48}
    assert t[f"{CAM}/color/camera_info"].detail["calibrated"] is True


@pytest.mark.parametrize("little_endian", [True, False])
def test_header_frames_read_from_cdr_bytes_match_deserialisation(little_endian):
    store = m.typestore()
    rng = np.random.default_rng(3)
    for length in range(9):  # every alignment of the string after the frame id
        frame = "f" * length
        child = "c" * int(rng.integers(0, 6))
        msg = m.odometry_msg(_still(), 123_456_789_012, frame, child)
        raw = store.serialize_cdr(msg, m.ODOMETRY, little_endian=little_endian)
        assert header_frame(raw, child=True) == (frame, child)
        cloud = store.serialize_cdr(m.pointcloud_msg(np.zeros((3, 5)), 5, frame), m.POINT_CLOUD2,
                                    little_endian=little_endian)
        assert header_frame(cloud) == (frame, None)


def _still():
    from ganav_core.sim.robot import Odometry
    from ganav_core.sim.transforms import Pose3D

    zero = tuple(0.0 for _ in range(36))
    return Odometry(0.0, Pose3D(1.0, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), zero, zero)


def test_a_clearpath_bag_wires_colour_camera_its_info_the_velodyne_and_the_ekf(clearpath):
    wiring = inspect_bag(clearpath).wiring
    chosen = {role: (s.topic, s.target) for role, s in wiring.suggestions.items()}
    assert chosen == {
        "camera": (f"{CAM}/color/image", "/camera/image_raw"),  # raw colour before its JPEG, the depth image last
        "camera_info": (f"{CAM}/color/camera_info", "/camera/camera_info"),
        "lidar": (f"{NS}/sensors/lidar3d_0/points", "/lidar/points"),  # not the RealSense's cloud
        "odom": (f"{NS}/platform/odom/filtered", "/odom"),  # the EKF before the wheel odometry
        "tf_static": (f"{NS}/tf_static", "/tf_static"), "tf": (f"{NS}/tf", "/tf")}
    assert wiring.suggestions["camera"].others == [f"{CAM}/color/compressed"]
    assert wiring.suggestions["lidar"].others == [f"{CAM}/points"]
    assert wiring.suggestions["odom"].others == [f"{NS}/platform/odom"]
    assert "EKF" in wiring.suggestions["odom"].reason
    assert wiring.parameters == {}  # a raw image: segmentation_node's defaults
    args = wiring.replay_args()
    assert args[:7] == ["--topics", f"{CAM}/color/image", f"{CAM}/color/camera_info", f"{NS}/sensors/lidar3d_0/points",
                        f"{NS}/platform/odom/filtered", f"{NS}/tf_static", f"{NS}/tf"]
    assert args[7:] == ["--remap", f"{CAM}/color/image:=/camera/image_raw",
                        f"{CAM}/color/camera_info:=/camera/camera_info",
                        f"{NS}/sensors/lidar3d_0/points:=/lidar/points", f"{NS}/platform/odom/filtered:=/odom",
                        f"{NS}/tf_static:=/tf_static", f"{NS}/tf:=/tf"]
    frames = [n for n in wiring.notes if "camera_mount.frame" in n]
    assert len(frames) == 1 and f"--camera-frame {CAMERA_FRAME} --lidar-frame {LIDAR_FRAME}" in frames[0]


def test_a_compressed_only_camera_turns_on_compressed_input(tmp_path):
    write_bag(tmp_path / "bag", robot_profile(tmp_path / "robot.yaml"), seconds=0.5, full=False)
    wiring = inspect_bag(tmp_path / "bag").wiring
    s = wiring.suggestions["camera"]
    assert (s.topic, s.target) == (f"{CAM}/color/compressed", "/camera/image_raw/compressed")
    assert wiring.parameters == {"segmentation_node": {"compressed": True}}


def test_the_sample_bag_is_wired_as_it_is_named():
    insp = inspect_bag(SAMPLE_BAG)
    wiring = insp.wiring
    chosen = {role: (s.topic, s.target) for role, s in wiring.suggestions.items()}
    assert chosen == {"camera": ("/camera/image_raw/compressed", "/camera/image_raw/compressed"),
                      "camera_info": ("/camera/camera_info", "/camera/camera_info"),
                      "lidar": ("/lidar/points", "/lidar/points"), "odom": ("/odom", "/odom")}
    assert wiring.suggestions["camera"].others == []  # the ground-truth masks are the stack's own topics
    assert wiring.remaps == [] and "--remap" not in wiring.command(SAMPLE_BAG)
    assert wiring.parameters == {"segmentation_node": {"compressed": True}}
    assert insp.topics["/odom"].rate_hz == pytest.approx(50.0) and insp.topics["/odom"].count == 150
    assert insp.topics["/tf_static"].transforms[0] == "base_link -> base_footprint"


def _info(topic, msgtype, frames=(), count=10, **detail):
    return TopicInfo(topic, msgtype, count, 0, 10**9, list(frames), detail=detail)


def _wire(*infos):
    return suggest_wiring(BagInspection(Path("b"), "mcap", 0, 10**9, {i.topic: i for i in infos}))


def test_colour_beats_infrared_mono_and_depth_and_the_info_follows_the_frame():
    wiring = _wire(_info("/cam/infra1/image_rect_raw", m.IMAGE, ["ir"], encoding="mono8"),
                   _info("/cam/depth/image_rect_raw/compressedDepth", m.COMPRESSED_IMAGE, ["d"],
                         format="16UC1; compressedDepth png"),
                   _info("/cam/color/image_raw/compressed", m.COMPRESSED_IMAGE, ["rgb"],
                         format="rgb8; jpeg compressed bgr8", encoding="rgb8"),
                   _info("/cam/infra1/camera_info", m.CAMERA_INFO, ["ir"], calibrated=True),
                   _info("/cam/color/camera_info", m.CAMERA_INFO, ["rgb"], calibrated=False))
    assert wiring.suggestions["camera"].topic == "/cam/color/image_raw/compressed"
    assert wiring.suggestions["camera"].others == ["/cam/infra1/image_rect_raw"]  # depth is never a camera
    assert wiring.suggestions["camera_info"].topic == "/cam/color/camera_info"
    assert any("K all zero" in n and "/cam/color/camera_info" in n for n in wiring.notes)


def test_odometry_in_a_global_frame_and_clouds_without_xyz_are_passed_over():
    wiring = _wire(_info("/localization/odometry/filtered", m.ODOMETRY, ["map"]),
                   _info("/wheel/odom", m.ODOMETRY, ["odom"]),
                   _info("/radar/points", m.POINT_CLOUD2, ["radar"], xyz=False, fields={"range": "float32"}))
    assert wiring.suggestions["odom"].topic == "/wheel/odom"
    assert "lidar" not in wiring.suggestions and "camera" not in wiring.suggestions
    assert any("no point cloud with x, y, z" in n for n in wiring.notes)
    assert any("no colour camera" in n for n in wiring.notes)
    assert wiring.replay_args()[:2] == ["--topics", "/wheel/odom"]


def test_the_cli_prints_json_backward_compatible_and_a_table(clearpath, capsys):
    from ganav_ros.cli import main as ros_main

    assert ganav_main(["bag", "info", str(clearpath)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["bag"] == str(clearpath) and report["duration_s"] == 1.98
    assert report["topics"][f"{NS}/platform/odom"] == {**report["topics"][f"{NS}/platform/odom"],
                                                       "type": m.ODOMETRY, "count": 50, "rate_hz": 25.0}
    assert report["wiring"]["suggestions"]["odom"]["topic"] == f"{NS}/platform/odom/filtered"
    assert ros_main(["bag", "info", str(clearpath), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == report
    assert ros_main(["bag", "info", str(clearpath)]) == 0
    table = capsys.readouterr().out
    row = next(line for line in table.splitlines() if line.startswith(f"{NS}/platform/odom "))
    assert row.split() == [f"{NS}/platform/odom", m.ODOMETRY, "50", "25.00", "odom", "->", "base_link"]
    command = table[table.index("  ganav-ros replay"):].replace("\\\n", " ")
    assert shlex.split(command) == ["ganav-ros", "replay", str(clearpath),
                                    *inspect_bag(clearpath).wiring.replay_args()]  # a command to paste as it is


def test_a_missing_bag_is_one_line(tmp_path, capsys):
    from ganav_ros.cli import main as ros_main

    assert ros_main(["bag", "info", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ganav-ros bag info: error:") and "bag not found" in err
    with pytest.raises(GanavError):
        inspect_bag(tmp_path / "none")
