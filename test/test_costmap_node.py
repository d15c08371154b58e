"""costmap_node over real DDS (localhost only, a test-unique domain): bags replayed with their
ground-truth group masks (the segmentation leg joins when its checkpoint ships), bad input,
bad parameters, the clock and uncalibrated-camera reports. The node runs as a subprocess and is
stopped at the end of each test; each test has its own ROS domain."""
import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import OutputReader, Peer, node_process, pin_domain, stop_process, wait_for, wait_for_line

from ganav_core.bags import messages as m
from ganav_core.bags.io import BagWriter, read_messages
from ganav_core.costmap import fuse
from ganav_core.monitor import DiagnosticLevel
from ganav_core.robots import load_robot
from ganav_core.sim import SimSession, make_world
from ganav_core.sim.robot import RobotSimulator
from ganav_core.sim.transforms import Pose2D
from ganav_ros.nav_conversions import occupancy_grid_to_cost_grid

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / "bags" / "sample_trail"
PARAMS_FILE = ROOT / "params" / "costmap.yaml"
INPUTS = ["/ganav/groups_gt", "/camera/camera_info", "/lidar/points", "/odom"]
WATER, CONCRETE, DIRT = 5, 22, 0  # RUGD class ids
# One ROS domain per test (this file's range: 170-179), so tests never hear each other.
DOMAINS = {"sample_bag": 170, "walkway": 171, "bad_input": 172, "bad_parameters": 173, "clock": 174,
           "uncalibrated": 175, "frames": 176, "clear": 177}


def _replay_through_node(bag, tmp_path, monkeypatch, domain, layers=(), **params):
    """Replay the bag's inputs into costmap_node; (last costmap, last diagnostics values, last
    diagnostics message), and the last grid of each of `layers` (topics) when asked."""
    pin_domain(monkeypatch, domain)
    from ganav_ros.diagnostics import diagnostics_values
    from ganav_ros.replay import replay

    params = {"groups_topic": "/ganav/groups_gt", "diagnostics_rate": 4.0, **params}
    with node_process("ganav_ros.costmap_node", params, domain, ["--ros-args", "--params-file", str(PARAMS_FILE)]) \
            as proc:
        wait_for_line(proc, "ready:")
        report = replay(bag, rate=1.0, topics=INPUTS, record=tmp_path / "rec",
                        record_topics=["/ganav/costmap", "/diagnostics", *layers], progress=False, settle=1.5,
                        wait=10.0)
        assert proc.poll() is None
    assert report.published["/ganav/groups_gt"] > 0
    grids = [msg for topic, _, _, msg in read_messages(tmp_path / "rec", ["/ganav/costmap"])]
    diagnostics = [msg for _, _, _, msg in read_messages(tmp_path / "rec", ["/diagnostics"])
                   if msg.status and msg.status[0].name == "ganav/costmap_node"]
    assert grids and diagnostics
    result = occupancy_grid_to_cost_grid(grids[-1]), diagnostics_values(diagnostics[-1]), diagnostics[-1]
    if layers:
        last = {topic: occupancy_grid_to_cost_grid(msg) for topic, _, _, msg in read_messages(tmp_path / "rec", layers)}
        return (*result, last)
    return result


def _level(diagnostic_array) -> int:
    level = diagnostic_array.status[0].level  # bytes from rclpy, an int from rosbags
    return level if isinstance(level, int) else level[0]


def _classes_of_cells(world, grid):
    rows, cols = np.mgrid[0:grid.shape[0], 0:grid.shape[1]]
    x, y = grid.cell_to_world(rows, cols)
    return world.class_at(x, y), x, y


def test_sample_bag_costs_the_dirt_trail_as_rough_ground(tmp_path, monkeypatch):
    grid, values, diagnostic = _replay_through_node(SAMPLE_BAG, tmp_path, monkeypatch, DOMAINS["sample_bag"])
    last_input = max(t for _, _, t, _ in read_messages(SAMPLE_BAG, INPUTS[:3]))
    assert grid.frame == "odom" and grid.shape == (200, 200) and grid.resolution == pytest.approx(0.1)
    assert last_input - 0.2e9 <= grid.stamp_ns <= last_input  # stamped with the data, not the wall clock
    assert _level(diagnostic) == DiagnosticLevel.OK, values
    assert int(values["bad_messages"]) == 0 and int(values["processed"]) >= 50, values
    world = make_world("trail", 1)  # the bag's world; odom starts equal to the world frame
    route = world.route
    rows, cols = grid.world_to_cell(route[:, 0], route[:, 1])
    inside = grid.inside(rows, cols)
    on_route = grid.data[rows[inside], cols[inside]]
    robot_x, robot_y = grid.cell_to_world(grid.shape[0] // 2, grid.shape[1] // 2)
    near = np.hypot(route[inside, 0] - robot_x, route[inside, 1] - robot_y)[on_route >= 0] < 7.0
    on_route = on_route[on_route >= 0]
    assert on_route.size > 40  # the trail ahead was seen
    assert 15 <= np.median(on_route) <= 30  # rough (20) plus a little terrain cost
    # Near the robot nothing on the trail is lethal; further out the flat homography (the paper's)
    # lays the odd obstacle pixel on hilly ground.
    assert near.sum() > 20 and not (on_route[near] == 100).any()
    assert (on_route == 100).mean() < 0.1
    classes, _, _ = _classes_of_cells(world, grid)
    assert (grid.data[classes == DIRT] >= 0).sum() > 1000


def _walkway_bag(path: Path, seconds: float = 1.5, images: bool = False, compressed: bool = False) -> tuple:
    """A Jackal standing on the walkway of `walkway` seed 3, looking across grass at the pond
    (`images`: also the camera frames, for a run through segmentation_node; `compressed`: as JPEG
    on /camera/image_raw/compressed)."""
    world = make_world("walkway", 3)
    robot = load_robot("jackal")
    x, y = world.route[611]
    session = SimSession(world, robot, seed=3)
    session.robot = RobotSimulator(world, robot, start=Pose2D(float(x), float(y), 0.7933))
    rgb, classes = session.camera_frame()
    groups = session.camera_groups(classes)
    start = 1_700_000_000 * 10**9
    with BagWriter(path) as bag:
        for tick in range(int(seconds * 50)):
            stamp = start + tick * 20_000_000
            bag.write("/odom", m.ODOMETRY, m.odometry_msg(session.odometry(), stamp), stamp)
            if tick % 5 == 0:
                bag.write("/camera/camera_info", m.CAMERA_INFO, m.camera_info_msg(session.intrinsics, stamp,
                                                                                   "camera_optical"), stamp)
                bag.write("/ganav/groups_gt", m.IMAGE, m.image_msg(groups, stamp, "camera_optical", "mono8"), stamp)
                if images and compressed:
                    bag.write("/camera/image_raw/compressed", m.COMPRESSED_IMAGE,
                              m.compressed_image_msg(rgb, stamp, "camera_optical"), stamp)
                elif images:
                    bag.write("/camera/image_raw", m.IMAGE, m.image_msg(rgb, stamp, "camera_optical"), stamp)
            if tick % 5 == 2:
                cloud = m.pointcloud_msg(session.lidar_scan(), stamp, "lidar")
                bag.write("/lidar/points", m.POINT_CLOUD2, cloud, stamp)
    return world, session.pose


def test_water_in_view_is_lethal_and_the_walkway_near_zero(tmp_path, monkeypatch):
    world, pose = _walkway_bag(tmp_path / "walkway")
    layers = ["/ganav/semantic_cost", "/ganav/elevation_cost"]
    grid, values, _, last = _replay_through_node(tmp_path / "walkway", tmp_path, monkeypatch, DOMAINS["walkway"],
                                                 layers=layers, publish_layers=True)
    assert int(values["bad_messages"]) == 0, values
    semantic, elevation = last["/ganav/semantic_cost"], last["/ganav/elevation_cost"]
    assert semantic.stamp_ns == elevation.stamp_ns == grid.stamp_ns
    assert (grid.data == fuse(semantic.data, elevation.data)).all()  # the published map is their fusion
    classes, x, y = _classes_of_cells(world, grid)
    known = grid.data >= 0
    distance = np.hypot(x - pose.x, y - pose.y)
    water = (classes == WATER) & known
    # The pond lies in a hollow that the flat homography (the paper's) does not model, so its far
    # shore slides onto it: judge the near half away from the shoreline strictly, all of it loosely.
    inner = cv2.erode((classes == WATER).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & known
    near = inner & (distance < 7.0)
    assert water.sum() > 2000 and near.sum() > 500
    assert (grid.data[near] == 100).mean() > 0.9
    assert (grid.data[water] == 100).mean() > 0.7
    walkway = (classes == CONCRETE) & known & (distance < 8.0)
    assert walkway.sum() > 100
    assert np.median(grid.data[walkway]) <= 10 and np.percentile(grid.data[walkway], 90) <= 20


# -- bad input --------------------------------------------------------------------------------------
def _stamp(msg, seconds):
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(seconds), int(round((seconds % 1) * 1e9))
    return msg


def _odom(seconds, x, y=0.0):
    from nav_msgs.msg import Odometry

    msg = _stamp(Odometry(), seconds)
    msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    msg.pose.pose.orientation.w = 1.0
    return msg


def _cloud(seconds, points, names=("x", "y", "z"), frame="lidar"):
    from sensor_msgs.msg import PointCloud2, PointField

    points = np.asarray(points, np.float32).reshape(-1, len(names))
    msg = _stamp(PointCloud2(), seconds)
    msg.header.frame_id = frame
    msg.height, msg.width = 1, len(points)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate(names)]
    msg.point_step, msg.row_step = 4 * len(names), 4 * len(names) * len(points)
    msg.is_dense = False
    msg.data = points.tobytes()
    return msg


def _mask(seconds, height=480, width=640, value=1, frame="camera_optical"):
    from ganav_ros.conversions import mask_to_image

    msg = mask_to_image(np.full((height, width), value, np.uint8))
    msg.header.frame_id = frame  # the camera image's frame, which segmentation_node passes on
    return _stamp(msg, seconds)


def _ground_ring(radius=3.0, count=400, height=-0.55):
    a = np.linspace(0, 2 * math.pi, count, endpoint=False)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(count, height)], 1)


# The profile's camera, and diagnostics and grids often enough for a test to wait on.
QUICK = {"camera_info_topic": "", "diagnostics_rate": 5.0, "publish_rate": 20.0}


def _listen(peer) -> tuple[list, list]:
    """Subscribe the peer to the costmap (latched) and /diagnostics; (grids, diagnostics) fill as they come."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import OccupancyGrid
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    grids, diags = [], []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    peer.node.create_subscription(OccupancyGrid, "/ganav/costmap", grids.append, latched)
    peer.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 20)
    return grids, diags


def test_bad_input_is_counted_never_crashes_and_a_jump_clears_the_map():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Image, PointCloud2

    from ganav_ros.diagnostics import diagnostics_values

    domain = DOMAINS["bad_input"]
    with node_process("ganav_ros.costmap_node", QUICK, domain) as proc, Peer(domain) as peer:
        wait_for_line(proc, "ready:")
        grids, diags = _listen(peer)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        cloud = peer.node.create_publisher(PointCloud2, "/lidar/points", 10)
        mask = peer.node.create_publisher(Image, "/ganav/groups", 10)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, cloud, mask)) > 0, 10)
        time.sleep(1.0)

        def values():
            return diagnostics_values(diags[-1]) if diags else {}

        def send(pub, msg, pause=0.15):
            pub.publish(msg)
            time.sleep(pause)

        t = 100.0
        for i in range(5):
            send(odom, _odom(t + 0.02 * i, 0.0), 0.02)
        send(cloud, _cloud(t + 0.05, _ground_ring()))
        send(mask, _mask(t + 0.06))
        assert wait_for(lambda: grids and (np.frombuffer(bytes(grids[-1].data), np.int8) >= 0).sum() > 500, 10)
        before = grids[-1]
        assert before.header.stamp.sec == 100
        bad = [
            (cloud, _cloud(t + 0.07, _ground_ring()[:, :2], names=("x", "y"))),  # no z field
            (cloud, _cloud(t + 0.07, np.full((50, 3), np.nan))),  # all NaN
            (cloud, _cloud(t + 0.07, np.zeros((0, 3)))),  # empty
            (mask, _mask(t + 0.07, 240, 320)),  # not the camera's size
            (mask, _mask(t + 0.01)),  # older than the last mask
            (odom, _odom(t + 0.01, 0.0)),  # older than the last pose
        ]
        for pub, msg in bad:
            send(pub, msg)
        expected = {"bad.cloud.fields": 1, "bad.cloud.empty": 2, "bad.mask.mask_size": 1,
                    "bad.mask.out_of_order": 1, "bad.odom.out_of_order": 1}
        got = lambda: {k: int(v) for k, v in values().items() if k.startswith("bad.")}  # noqa: E731
        assert wait_for(lambda: got() == expected, 5), got()
        # A warning, not a crash.
        assert any(_level(d) == DiagnosticLevel.WARN and "malformed" in d.status[0].message for d in diags)
        count = len(grids)
        send(odom, _odom(t + 0.2, 25.0), 0.5)  # 25 m in 0.1 s: a jump
        assert wait_for(lambda: got().get("bad.odom.jump") == 1, 5), got()
        assert wait_for(lambda: len(grids) > count, 5)
        cleared = np.frombuffer(bytes(grids[-1].data), np.int8)
        assert (cleared >= 0).sum() == 0  # nothing from the old frame is presented after the jump
        assert (grids[-1].header.stamp.sec, grids[-1].header.stamp.nanosec) == (100, 200_000_000)
        send(odom, _odom(t + 0.22, 25.0), 0.02)
        send(cloud, _cloud(t + 0.21, _ground_ring()))
        assert wait_for(lambda: (np.frombuffer(bytes(grids[-1].data), np.int8) >= 0).sum() > 100, 5)
        assert grids[-1].info.origin.position.x > 10.0  # rebuilt round the new position
        assert proc.poll() is None
        assert int(values()["odom_jumps"]) == 1 and int(values()["non_finite_points"]) == 0


def test_a_clear_request_forgets_what_lies_beyond_its_radius():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2
    from std_msgs.msg import Float32

    from ganav_ros.diagnostics import diagnostics_values

    domain = DOMAINS["clear"]
    with node_process("ganav_ros.costmap_node", QUICK, domain) as proc, Peer(domain) as peer:
        wait_for_line(proc, "ready:")
        grids, diags = _listen(peer)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        cloud = peer.node.create_publisher(PointCloud2, "/lidar/points", 10)
        clear = peer.node.create_publisher(Float32, "/ganav/clear_costmap", 5)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, cloud, clear)) > 0, 10)
        time.sleep(0.5)
        for i in range(5):
            odom.publish(_odom(100.0 + 0.02 * i, 0.0))
            time.sleep(0.02)
        cloud.publish(_cloud(100.05, np.vstack([_ground_ring(2.0), _ground_ring(6.0)])))

        def known_ranges():
            grid = occupancy_grid_to_cost_grid(grids[-1])
            rows, cols = np.nonzero(grid.data >= 0)
            x, y = grid.cell_to_world(rows, cols)
            return np.hypot(x, y)

        assert wait_for(lambda: grids and known_ranges().size and known_ranges().max() > 5.5, 10)
        count = len(grids)
        clear.publish(Float32(data=3.0))
        assert wait_for(lambda: len(grids) > count and known_ranges().max() < 3.3, 5)
        assert known_ranges().min() < 2.2  # the ring at 2 m stays
        clear.publish(Float32(data=-1.0))
        got = lambda: diagnostics_values(diags[-1]) if diags else {}  # noqa: E731
        assert wait_for(lambda: int(got().get("bad.clear.radius", 0)) == 1 and int(got().get("clears", 0)) == 1, 5)
        assert proc.poll() is None


def test_bad_parameters_stop_the_node_with_one_line():
    domain = DOMAINS["bad_parameters"]
    with node_process("ganav_ros.costmap_node", {"costmap.projection": "sphere"}, domain) as proc:
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert out.strip().splitlines()[-1] == ("costmap_node: error: costmap_node.costmap.projection: 'sphere' is not "
                                            "allowed; use one of 'flat', 'elevation'")
    with node_process("ganav_ros.costmap_node", {"costmap.robot": "rover"}, domain) as proc:
        out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "unknown robot 'rover'" in out.strip().splitlines()[-1]
    # An unknown name (a typo, a shared file's key) is warned about with the closest known name; the node runs.
    with node_process("ganav_ros.costmap_node", {"publish_rat": 3.0, "costmap.resolutoin": 0.2}, domain) as proc:
        output = OutputReader(proc)
        assert wait_for(lambda: output.count("ready:") == 1, 60), str(output)
        time.sleep(0.5)
        assert proc.poll() is None, str(output)
    warnings = output.matching("unknown parameter")
    assert len(warnings) == 2 and all("WARN" in line for line in warnings), str(output)
    assert any("'publish_rat' ignored; did you mean 'publish_rate'?" in line for line in warnings)
    assert any("'costmap.resolutoin' ignored; did you mean 'costmap.resolution'?" in line for line in warnings)
    assert "200x200 cells of 0.1 m" in output.matching("ready:")[0]  # the misspelt value was not taken


def _diagnostics_peer(peer):
    """Subscribe the peer to /diagnostics; a function giving the newest costmap_node values."""
    from diagnostic_msgs.msg import DiagnosticArray

    from ganav_ros.diagnostics import diagnostics_values

    diags = []
    peer.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 20)

    def values():
        mine = [d for d in list(diags) if d.status and d.status[0].name == "ganav/costmap_node"]
        return diagnostics_values(mine[-1]) if mine else {}

    return values


def test_a_scan_stamped_on_another_clock_is_dropped_counted_and_its_cause_reported_once():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2

    domain = DOMAINS["clock"]
    params = {"camera_info_topic": "", "diagnostics_rate": 5.0, "publish_rate": 20.0}
    with node_process("ganav_ros.costmap_node", params, domain) as proc, Peer(domain) as peer:
        output = OutputReader(proc)
        assert wait_for(lambda: output.count("ready:") == 1, 60), str(output)
        values = _diagnostics_peer(peer)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        cloud = peer.node.create_publisher(PointCloud2, "/lidar/points", 10)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, cloud)) > 0, 10)
        time.sleep(1.0)
        now = time.time()  # odometry on the system clock
        for i in range(5):
            odom.publish(_odom(now + 0.02 * i, 0.0))
            time.sleep(0.02)
        time.sleep(0.2)
        for k in range(3):  # a driver an hour behind, then one an hour ahead
            cloud.publish(_cloud(now - 3600.0 + 0.05 * k, _ground_ring()))
            time.sleep(0.15)
        cloud.publish(_cloud(now + 3600.0, _ground_ring()))
        time.sleep(0.15)
        cloud.publish(_cloud(now + 0.05, _ground_ring()))  # on the system clock: integrated
        assert wait_for(lambda: values().get("bad.scan.clock") == "4" and values().get("processed") == "1", 10), \
            (values(), str(output))
        assert proc.poll() is None
        got = values()
        assert int(got["bad_messages"]) == 4 and "scan_age_s" in got  # only the good scan went in
        stop_process(proc)
    reports = output.matching("runs on its own clock")
    assert len(reports) == 1, str(output)  # once, however many follow
    report = reports[0]
    assert "WARN" in report and "/lidar/points stamp" in report and "3600.0 s behind odometry (/odom at" in report
    assert "not the system clock / use_sim_time mismatch" in report and "bad.scan.clock" in report


def test_an_uncalibrated_camera_info_is_reported_once_and_masks_wait_for_a_calibrated_one():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import CameraInfo, Image

    domain = DOMAINS["uncalibrated"]
    params = {"diagnostics_rate": 5.0, "publish_rate": 20.0}  # camera_info_topic left at camera/camera_info
    with node_process("ganav_ros.costmap_node", params, domain) as proc, Peer(domain) as peer:
        output = OutputReader(proc)
        assert wait_for(lambda: output.count("ready:") == 1, 60), str(output)
        values = _diagnostics_peer(peer)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        info = peer.node.create_publisher(CameraInfo, "/camera/camera_info", 10)
        mask = peer.node.create_publisher(Image, "/ganav/groups", 10)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, info, mask)) > 0, 10)
        time.sleep(1.0)

        def camera_info(k):
            msg = _stamp(CameraInfo(), 100.0)
            msg.header.frame_id = "camera_optical"
            msg.width, msg.height, msg.k = 640, 480, k
            return msg

        t = 100.0
        for i in range(5):
            odom.publish(_odom(t + 0.02 * i, 0.0))
            time.sleep(0.02)
        for _ in range(3):
            info.publish(camera_info([0.0] * 9))
            time.sleep(0.15)
        mask.publish(_mask(t + 0.05))
        assert wait_for(lambda: values().get("bad.camera_info.uncalibrated") == "3", 10), values()
        time.sleep(0.5)
        assert values()["processed"] == "0"  # the mask waits: no intrinsics yet
        info.publish(camera_info([500.0, 0.0, 319.5, 0.0, 500.0, 239.5, 0.0, 0.0, 1.0]))
        assert wait_for(lambda: values().get("processed") == "1" and "mask_age_s" in values(), 10), values()
        assert proc.poll() is None
        stop_process(proc)
    reports = output.matching("K is all zero")
    assert len(reports) == 1, str(output)
    report = reports[0]
    assert "WARN" in report and "/camera/camera_info" in report and "masks wait for a calibrated one" in report
    assert "camera_info_topic: \"\"" in report and "profile's camera (" in report


def _ouster_robot_file(path: Path) -> Path:
    """The jackal profile with an Ouster on the rear mount (clouds in os_lidar, half a turn about z)
    and a RealSense's optical frame."""
    import yaml
    from test_frames import OUSTER

    from ganav_core.robots import robot_file

    document = yaml.safe_load(robot_file("jackal").read_text())
    document["lidar_mount"] = {"x": OUSTER.x, "y": OUSTER.y, "z": OUSTER.z, "roll_deg": 0.0, "pitch_deg": 0.0,
                               "yaw_deg": OUSTER.yaw_deg, "frame": OUSTER.frame}
    document["camera_mount"]["frame"] = "camera_color_optical_frame"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_sensor_frames_are_checked_and_real_driver_layouts_land_where_they_are(tmp_path):
    """An Ouster cloud in os_lidar and one already in base_link are used; a cloud, mask or CameraInfo
    in any other frame is dropped, counted and reported once with the key that fixes it."""
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image, PointCloud2
    from test_frames import cast

    from ganav_core.geometry import base_from_lidar

    robot_path = _ouster_robot_file(tmp_path / "jackal_ouster.yaml")
    robot = load_robot(robot_path)
    base_T_lidar = base_from_lidar(robot.lidar_mount)
    ground = -robot.base_height
    ahead = cast(base_T_lidar, ground)  # os_lidar points of a box 3 m ahead
    left = cast(base_T_lidar, ground, box=(-0.2, 0.2, 2.8, 3.2, 0.5))
    left_in_base = left @ base_T_lidar[:3, :3].T + base_T_lidar[:3, 3]  # a cloud already in base_link
    domain = DOMAINS["frames"]
    params = {"costmap.robot": str(robot_path), "diagnostics_rate": 5.0, "publish_rate": 20.0,
              "mounts_from_tf": True, "tf_timeout": 0.5}
    with node_process("ganav_ros.costmap_node", params, domain) as proc, Peer(domain) as peer:
        output = OutputReader(proc)
        assert wait_for(lambda: output.count("ready:") == 1, 60), str(output)
        values = _diagnostics_peer(peer)
        grids = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        peer.node.create_subscription(OccupancyGrid, "/ganav/costmap", grids.append, latched)
        odom = peer.node.create_publisher(Odometry, "/odom", 50)
        cloud = peer.node.create_publisher(PointCloud2, "/lidar/points", 10)
        mask = peer.node.create_publisher(Image, "/ganav/groups", 10)
        info = peer.node.create_publisher(CameraInfo, "/camera/camera_info", 10)
        assert wait_for(lambda: min(p.get_subscription_count() for p in (odom, cloud, mask, info)) > 0, 10)
        time.sleep(1.0)

        def lethal_near(x, y, reach=0.45):
            if not grids:
                return False
            grid = occupancy_grid_to_cost_grid(grids[-1])
            rows, cols = np.mgrid[0:grid.shape[0], 0:grid.shape[1]]
            cx, cy = grid.cell_to_world(rows, cols)
            return bool((grid.data[(np.abs(cx - x) <= reach) & (np.abs(cy - y) <= reach)] == 100).any())

        def camera_info(seconds, frame, model="plumb_bob", d=(0.0,) * 5):
            msg = _stamp(CameraInfo(), seconds)
            msg.header.frame_id, msg.width, msg.height = frame, 640, 480
            msg.k = [500.0, 0.0, 319.5, 0.0, 500.0, 239.5, 0.0, 0.0, 1.0]
            msg.distortion_model, msg.d = model, list(d)
            return msg

        t = 100.0
        for i in range(30):
            odom.publish(_odom(t + 0.02 * i, 0.0))
            time.sleep(0.01)
        cloud.publish(_cloud(t + 0.05, ahead, frame="os_lidar"))
        assert wait_for(lambda: lethal_near(3.0, 0.0), 10), values()
        assert not lethal_near(-3.0, 0.0)  # read without the half turn it would be here
        for frame in ("os_sensor", ""):  # the driver's other frame; a driver that sets none
            cloud.publish(_cloud(t + 0.1, ahead, frame=frame))
            time.sleep(0.15)
        cloud.publish(_cloud(t + 0.15, left_in_base, frame="base_link"))
        assert wait_for(lambda: lethal_near(0.0, 3.0), 10), values()
        info.publish(camera_info(t + 0.2, "camera_link"))  # the camera body's frame: not what images carry
        mask.publish(_mask(t + 0.2, frame="camera_link"))
        time.sleep(0.3)
        info.publish(camera_info(t + 0.25, "camera_color_optical_frame", "fisheye", (0.1, 0.01, 0.0, 0.0)))
        time.sleep(0.3)
        info.publish(camera_info(t + 0.3, "camera_color_optical_frame", "fisheye", (0.1, 0.01, 0.0, 0.0)))
        mask.publish(_mask(t + 0.4, frame="camera_color_optical_frame"))
        expected = {"bad.cloud.frame": 2, "bad.mask.frame": 1, "bad.camera_info.frame": 1}
        got = lambda: {k: int(v) for k, v in values().items() if k.startswith("bad.")}  # noqa: E731
        assert wait_for(lambda: got() == expected and values().get("processed") == "3", 10), (got(), values())
        assert proc.poll() is None
        stop_process(proc)
    reports = output.matching("dropping cloud in")
    assert len(reports) == 1, str(output)  # once, however many follow
    report = reports[0]
    assert "WARN" in report and ("/lidar/points: dropping cloud in frame 'os_sensor', expected 'os_lidar' "
                                 "(lidar_mount.frame) or 'base_link' (robot.base_frame); set lidar_mount.frame in ") \
        in report
    assert "jackal_ouster.yaml" in report and "costmap.robot" in report and "bad.cloud.frame" in report
    masks = output.matching("dropping mask in")
    assert len(masks) == 1
    assert "frame 'camera_link', expected 'camera_color_optical_frame' (camera_mount.frame" in masks[0]
    lens = output.matching("distortion_model fisheye is not one of plumb_bob, rational_polynomial, equidistant")
    assert len(lens) == 1 and "taken as undistorted" in lens[0], str(output)
    tf_line = output.matching("mounts_from_tf:")  # here tf2_ros is not importable, or no TF arrives
    assert len(tf_line) == 1 and "jackal profile's" in tf_line[0], str(output)


def test_the_parameter_file_matches_the_defaults():
    from ganav_core.config import load_config_file
    from ganav_ros.costmap_node import CostmapNodeConfig

    assert load_config_file(CostmapNodeConfig, PARAMS_FILE, "costmap_node") == CostmapNodeConfig()
