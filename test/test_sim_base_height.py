"""base_link above the ground (params/robots/jackal_j100.yaml: 0.0655 m, Clearpath's J100): the sensors sit
where jackal.yaml (base_link on the ground) puts them, ground returns lie at z = -0.0655 in base_link, the
odometry is base_link's, and a bag's /tf_static chains to the mounts.

Expected values: plane geometry worked by hand, mounts composed with scipy rotations, transform chains
multiplied out with numpy from the recorded messages.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_sim_fixtures import RES, cell_centres, make_test_world

from ganav_core.bags import read_messages, stamp_ns
from ganav_core.bags.make import BAG_START_NS, MakeBagConfig, make_bag
from ganav_core.errors import GanavError
from ganav_core.geometry import rigid, rotation_rpy
from ganav_core.robots import CameraSpec, load_robot
from ganav_core.sim import OdometryNoise, Pose2D, RobotSimulator
from ganav_core.sim.camera import camera_pose
from ganav_core.sim.frames import camera_body_frame, static_transforms
from ganav_core.sim.lidar import base_to_lidar, lidar_pose
from ganav_core.sim.scenarios import make_world
from ganav_core.sim.session import SimSession

H = 0.0655
N = int(60 / RES)
OPTICAL_IN_BODY = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
SLOPE_X, SLOPE_Y = 0.15, -0.08


@pytest.fixture(scope="module")
def profiles():
    return load_robot("jackal"), load_robot("jackal_j100")


def ramp_world():
    x = cell_centres(N)
    return make_test_world(heights=(SLOPE_X * x[None, :] + SLOPE_Y * x[:, None]).astype(np.float32))


def mount_matrix(mount, optical: bool = False) -> np.ndarray:
    """A mount in base_link from its angles (scipy, intrinsic Z-Y-X), the optical axes appended for a camera."""
    if getattr(mount, "quaternion", None) is not None:
        rotation = Rotation.from_quat(mount.quaternion).as_matrix()
    elif optical:
        rotation = Rotation.from_euler("ZYX", np.radians([mount.yaw_deg, mount.pitch_down_deg, mount.roll_deg]))
        rotation = rotation.as_matrix() @ OPTICAL_IN_BODY
    else:
        rotation = Rotation.from_euler("ZYX", np.radians([mount.yaw_deg, mount.pitch_deg, mount.roll_deg])).as_matrix()
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, [mount.x, mount.y, mount.z]
    return out


def test_the_j100_profile_is_jackal_with_base_link_0_0655_up(profiles):
    jackal, j100 = profiles
    assert (jackal.base_height, j100.base_height, j100.base_frame) == (0.0, H, "base_link")
    assert j100.limits.__dict__ | {"name": "", "base_height": 0.0} == jackal.limits.__dict__ | {"name": ""}
    assert j100.camera_mount.z + H == pytest.approx(jackal.camera_mount.z, abs=1e-12)
    assert j100.lidar_mount.z + H == pytest.approx(jackal.lidar_mount.z, abs=1e-12)
    assert (j100.camera, j100.lidar) == (jackal.camera, jackal.lidar)


@pytest.mark.parametrize("yaw", [0.0, 0.9, -2.4])
def test_camera_and_lidar_sit_where_jackal_puts_them_on_flat_ground_and_on_a_slope(profiles, yaw):
    jackal, j100 = profiles
    flat = make_test_world()
    low = RobotSimulator(flat, jackal, start=Pose2D(30.0, 30.0, yaw))
    high = RobotSimulator(flat, j100, start=Pose2D(30.0, 30.0, yaw))
    assert high.pose.z == pytest.approx(H, abs=1e-12) and (high.pose.x, high.pose.y) == (30.0, 30.0)
    c, s = math.cos(yaw), math.sin(yaw)
    for sim in (low, high):
        camera = camera_pose(sim.pose, sim.profile.camera_mount)
        lidar = lidar_pose(sim.pose, sim.profile.lidar_mount)
        # Flat ground, level robot: 0.45 m and 0.55 m above the ground, 0.15 m ahead for the camera.
        assert camera[:3, 3] == pytest.approx([30.0 + 0.15 * c, 30.0 + 0.15 * s, 0.45], abs=1e-12)
        assert lidar[:3, 3] == pytest.approx([30.0, 30.0, 0.55], abs=1e-12)
    # On a plane h = 0.15 x - 0.08 y the robot tilts with it and base_link rises along its normal.
    world = ramp_world()
    low = RobotSimulator(world, jackal, start=Pose2D(30.0, 30.0, yaw))
    high = RobotSimulator(world, j100, start=Pose2D(30.0, 30.0, yaw))
    normal = np.array([-SLOPE_X, -SLOPE_Y, 1.0]) / math.sqrt(1 + SLOPE_X**2 + SLOPE_Y**2)
    ground = np.array([30.0, 30.0, SLOPE_X * 30.0 + SLOPE_Y * 30.0])
    assert high.pose.position == pytest.approx(ground + H * normal, abs=1e-5)
    assert high.pose.matrix()[:3, 2] == pytest.approx(normal, abs=1e-5)
    for a, b in ((camera_pose(low.pose, jackal.camera_mount), camera_pose(high.pose, j100.camera_mount)),
                 (lidar_pose(low.pose, jackal.lidar_mount), lidar_pose(high.pose, j100.lidar_mount))):
        assert np.allclose(a, b, atol=1e-12)
    # The session renders and scans from those poses.
    session = SimSession(world, j100, camera=CameraSpec(32, 24, 70.0), lidar_noise=False)
    assert np.array_equal(session.camera_pose(), camera_pose(session.pose, j100.camera_mount))
    assert np.allclose(session.lidar_pose(), lidar_pose(RobotSimulator(world, jackal).pose, jackal.lidar_mount),
                       atol=1e-12)


@pytest.mark.parametrize("sloped", [False, True])
def test_lidar_ground_returns_lie_at_minus_base_height_in_base_link(profiles, sloped):
    world = ramp_world() if sloped else make_test_world()
    heights = {}
    for profile in profiles:
        session = SimSession(world, profile, camera=CameraSpec(32, 24, 70.0), lidar_noise=False)
        session.robot = RobotSimulator(world, profile, start=Pose2D(30.0, 30.0, 0.7))
        points = session.lidar_scan()
        mount = mount_matrix(profile.lidar_mount)
        base = points[:, :3] @ mount[:3, :3].T + mount[:3, 3]
        on_map = np.hypot(base[:, 0], base[:, 1]) < 25.0  # the ramp ends 30 m out (flat beyond the map)
        assert on_map.sum() > 10000
        heights[profile.name] = base[on_map, 2]
    # base_link tilts with the ground, so the ground is its plane z = -base_height, slope or not; on the
    # slope the height field's ray casting places hits within a centimetre (the same rays for both robots).
    tolerance = 0.01 if sloped else 2e-4
    assert np.abs(heights["jackal_j100"] + H).max() < tolerance and np.abs(heights["jackal"]).max() < tolerance
    assert np.allclose(heights["jackal_j100"], heights["jackal"] - H, atol=1e-5)


def test_odometry_is_base_link_s_pose(profiles):
    _, j100 = profiles
    world = ramp_world()
    exact = RobotSimulator(world, j100, start=Pose2D(20.0, 30.0, 0.3))
    noisy = RobotSimulator(world, j100, start=Pose2D(20.0, 30.0, 0.3), odometry_noise=OdometryNoise(0.05, 0.05, 0.02),
                           seed=4)
    for _ in range(150):
        exact.step(0.8, 0.2, 0.02)
        noisy.step(0.8, 0.2, 0.02)
    assert exact.odometry().pose == exact.pose
    # Drifted x, y and yaw with the true z, roll, pitch: still base_link, H up the body's z axis.
    odom = noisy.odometry().pose
    footprint = np.array([noisy.odom_x, noisy.odom_y, noisy.z])
    up = rotation_rpy(noisy.roll, noisy.pitch, noisy.odom_yaw)[:, 2]
    assert odom.position == pytest.approx(footprint + H * up, abs=1e-12)
    assert (odom.roll, odom.pitch, odom.yaw) == (noisy.roll, noisy.pitch, noisy.odom_yaw)
    assert math.hypot(odom.x - exact.pose.x, odom.y - exact.pose.y) > 1e-3  # it did drift


def test_base_link_on_the_ground_keeps_the_footprint_pose_and_the_lidar_mount_formula(profiles):
    jackal, _ = profiles
    sim = RobotSimulator(ramp_world(), jackal, start=Pose2D(30.0, 30.0, 0.4), odometry_noise=OdometryNoise(0.02))
    for _ in range(20):
        sim.step(1.0, 0.5, 0.02)
    assert sim.pose is not None and sim.pose == sim.footprint_pose
    assert sim.odometry().pose.position.tolist() == [sim.odom_x, sim.odom_y, sim.z]
    mount = jackal.lidar_mount.__class__(x=0.1, y=-0.02, z=0.5, roll_deg=2.0, pitch_deg=-3.0, yaw_deg=91.0)
    old = rigid(rotation_rpy(math.radians(2.0), math.radians(-3.0), math.radians(91.0)), [0.1, -0.02, 0.5])
    assert np.array_equal(base_to_lidar(mount), old)  # the formula the LiDAR always used, bit for bit


def _matrix(transform) -> np.ndarray:
    q, t = transform.rotation, transform.translation
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    out[:3, 3] = [t.x, t.y, t.z]
    return out


def test_a_bags_tf_static_chains_to_the_mounts_and_the_messages_carry_their_frames(tmp_path, profiles):
    _, j100 = profiles
    # The J100 with RealSense-style camera frames and an Ouster-style LiDAR frame, os_lidar turned 180
    # degrees about z as the Ouster driver's (ouster-lidar/ouster-ros) is from os_sensor, as a quaternion.
    text = j100.path.read_text()
    text = text.replace("  roll_deg: 0.0\n\nlidar:", "  roll_deg: 0.0\n  frame: camera_color_optical_frame\n\nlidar:",
                        1)
    text = text.replace("  yaw_deg: 0.0\n\ncommand:", "  yaw_deg: 0.0\n  quaternion: [0.0, 0.0, 1.0, 0.0]\n"
                        "  frame: os_lidar\n\ncommand:", 1)
    robot = tmp_path / "j100_frames.yaml"
    robot.write_text(text)
    profile = load_robot(robot)
    assert (profile.camera_mount.frame, profile.lidar_mount.frame) == ("camera_color_optical_frame", "os_lidar")
    out = tmp_path / "bag"
    make_bag(out, MakeBagConfig(scenario="walkway", seed=1, duration=0.2, robot=str(robot), width=64, height=48,
                                lidar_azimuth_step=4.0))
    statics = list(read_messages(out, ["/tf_static"]))
    assert len(statics) == 1 and statics[0][2] == BAG_START_NS
    parent_of = {}
    for t in statics[0][3].transforms:
        assert stamp_ns(t) == BAG_START_NS
        parent_of[t.child_frame_id] = (t.header.frame_id, _matrix(t.transform))
    assert sorted(parent_of) == ["base_footprint", "camera_color_frame", "camera_color_optical_frame", "os_lidar"]
    assert parent_of["camera_color_optical_frame"][0] == "camera_color_frame"

    def in_base(frame):
        matrix = np.eye(4)
        while frame != "base_link":
            parent, step = parent_of[frame]
            matrix, frame = step @ matrix, parent
        return matrix

    assert np.allclose(in_base("base_footprint"), rigid(np.eye(3), [0.0, 0.0, -H]), atol=1e-12)
    assert np.allclose(in_base("camera_color_optical_frame"), mount_matrix(profile.camera_mount, optical=True),
                       atol=1e-9)
    assert np.allclose(in_base("os_lidar"), mount_matrix(profile.lidar_mount), atol=1e-12)
    assert np.allclose(in_base("os_lidar")[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    # Through base_footprint: the camera and the LiDAR sit 0.45 m and 0.55 m above the ground.
    footprint_T_base = np.linalg.inv(in_base("base_footprint"))
    assert (footprint_T_base @ in_base("camera_color_optical_frame"))[2, 3] == pytest.approx(0.45, abs=1e-12)
    assert (footprint_T_base @ in_base("os_lidar"))[2, 3] == pytest.approx(0.55, abs=1e-12)

    frames = {}
    for topic, _, _, msg in read_messages(out):
        if topic != "/tf_static":
            frames.setdefault(topic, set()).add(msg.header.frame_id)
        if topic == "/odom":
            assert msg.child_frame_id == "base_link"
    camera_topics = ("/camera/image_raw", "/camera/camera_info", "/ganav/groups_gt", "/ganav/classes_gt")
    assert all(frames[t] == {"camera_color_optical_frame"} for t in camera_topics)
    assert frames["/lidar/points"] == {"os_lidar"} and frames["/odom"] == {"odom"}
    # The odometry is base_link's: through the static tree, base_footprint lands on the terrain.
    world = make_world("walkway", 1)
    for _, _, _, msg in read_messages(out, ["/odom"]):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        odom_T_base = np.eye(4)
        odom_T_base[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        odom_T_base[:3, 3] = [p.x, p.y, p.z]
        footprint = (odom_T_base @ in_base("base_footprint"))[:3, 3]
        assert footprint[2] == pytest.approx(float(world.height_at(footprint[0], footprint[1])), abs=0.01)
        assert p.z - float(world.height_at(p.x, p.y)) == pytest.approx(H, abs=0.01)


def test_camera_body_frames_follow_the_optical_frames_name_and_frames_must_differ(profiles):
    assert camera_body_frame("camera_color_optical_frame") == "camera_color_frame"  # RealSense's names
    assert camera_body_frame("camera_optical") == "camera_link"
    assert camera_body_frame("front_cam") == "front_cam_body"
    jackal, _ = profiles
    on_footprint = replace(jackal, limits=replace(jackal.limits, base_frame="base_footprint"))
    assert [t.child for t in static_transforms(on_footprint)] == ["camera_link", "camera_optical", "lidar"]
    clash = replace(jackal, lidar_mount=replace(jackal.lidar_mount, frame="camera_link"))
    with pytest.raises(GanavError, match="frame 'camera_link' is named twice"):
        static_transforms(clash)
