"""The TF tree (ganav_core.tf_tree): chains checked against hand-multiplied transforms built with
scipy's Rotation, mounts from a Clearpath-like tree, and the robot file it writes. Pure Python."""
import math

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from ganav_core.geometry import BODY_FROM_OPTICAL, base_from_camera, base_from_lidar
from ganav_core.robot_file import profile_from_tree, profile_yaml
from ganav_core.robots import load_robot, robot_file
from ganav_core.tf_tree import (
    TransformError,
    TransformTree,
    camera_mount_from_transform,
    lidar_mount_from_transform,
    quaternion_from_rotation,
    rpy_from_rotation,
)

PI = math.pi


def _q(roll=0.0, pitch=0.0, yaw=0.0):
    """[x, y, z, w] of the URDF rpy (fixed axes x, y, z: Rz(yaw) Ry(pitch) Rx(roll)), by scipy."""
    return list(Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat())


# A Clearpath J100 with a RealSense on the front mount and an Ouster on the rear one, as
# (parent, child, translation, quaternion [x, y, z, w]), the fields of a TransformStamped:
#  - base_footprint 0.0655 m under base_link: clearpathrobotics/clearpath_common,
#    clearpath_platform_description/urdf/j100/j100.urdf.xacro (footprint_vertical_offset -0.0655),
#    chassis_link, default_mount (chassis_height 0.184) and front/rear_0_mount (mount_spacing 0.12);
#  - RealSense: camera_link -> camera_color_frame -> camera_color_optical_frame with the optical
#    rotation rpy (-pi/2, 0, -pi/2) (IntelRealSense/realsense-ros, realsense2_camera's static TF);
#  - Ouster: os_sensor -> os_lidar turned pi about z, 36.18 mm up (the sensor's
#    lidar_to_sensor_transform, which ouster-ros publishes), os_sensor -> os_imu.
J100_TREE = [
    ("base_footprint", "base_link", [0.0, 0.0, 0.0655], _q()),
    ("base_link", "chassis_link", [0.0, 0.0, 0.0], _q()),
    ("chassis_link", "default_mount", [0.0, 0.0, 0.184], _q()),
    ("default_mount", "front_0_mount", [0.12, 0.0, 0.0], _q()),
    ("default_mount", "rear_0_mount", [-0.12, 0.0, 0.0], _q()),
    ("front_0_mount", "camera_0_link", [0.035, 0.0, 0.021], _q(0.01, 0.2, 0.05)),  # pitched 11.5 deg down
    ("camera_0_link", "camera_0_color_frame", [0.0, 0.015, 0.0], _q(0.001, -0.002, 0.0005)),
    ("camera_0_color_frame", "camera_0_color_optical_frame", [0.0, 0.0, 0.0], _q(-PI / 2, 0.0, -PI / 2)),
    ("camera_0_link", "camera_0_depth_frame", [0.0, 0.0, 0.0], _q()),
    ("camera_0_depth_frame", "camera_0_depth_optical_frame", [0.0, 0.0, 0.0], _q(-PI / 2, 0.0, -PI / 2)),
    ("rear_0_mount", "os_sensor", [0.0, 0.0, 0.045], _q(0.0, 0.0, 0.02)),
    ("os_sensor", "os_lidar", [0.0, 0.0, 0.03618], _q(0.0, 0.0, PI)),
    ("os_sensor", "os_imu", [0.006253, -0.011775, 0.007645], _q()),
]
CAMERA = "camera_0_color_optical_frame"
LIDAR = "os_lidar"


def hand_matrix(translation, quaternion):
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(quaternion).as_matrix()
    m[:3, 3] = translation
    return m


EDGE = {child: (parent, hand_matrix(t, q)) for parent, child, t, q in J100_TREE}


def hand_chain(*children):
    """The product of the listed edges' parent_T_child, in order (written out, not searched)."""
    out = np.eye(4)
    for child in children:
        out = out @ EDGE[child][1]
    return out


BASE_T_OPTICAL = hand_chain("chassis_link", "default_mount", "front_0_mount", "camera_0_link",
                            "camera_0_color_frame", CAMERA)
BASE_T_COLOR_BODY = hand_chain("chassis_link", "default_mount", "front_0_mount", "camera_0_link",
                               "camera_0_color_frame")
BASE_T_LIDAR = hand_chain("chassis_link", "default_mount", "rear_0_mount", "os_sensor", LIDAR)


def j100_tree(edges=J100_TREE):
    return TransformTree((parent, child, hand_matrix(t, q)) for parent, child, t, q in edges)


def test_lookup_chains_up_and_down_and_inverts_against_the_edges():
    tree = j100_tree()
    np.testing.assert_allclose(tree.lookup("base_link", CAMERA), BASE_T_OPTICAL, atol=1e-12)
    np.testing.assert_allclose(tree.lookup(CAMERA, "base_link"), np.linalg.inv(BASE_T_OPTICAL), atol=1e-12)
    np.testing.assert_allclose(tree.lookup("base_link", LIDAR), BASE_T_LIDAR, atol=1e-12)
    # Across branches: up from the LiDAR to default_mount, down to the camera.
    np.testing.assert_allclose(tree.lookup(LIDAR, CAMERA), np.linalg.inv(BASE_T_LIDAR) @ BASE_T_OPTICAL, atol=1e-12)
    # Up past base_link to its parent: base_footprint's z is the footprint offset.
    footprint_T_imu = EDGE["base_link"][1] @ hand_chain("chassis_link", "default_mount", "rear_0_mount",
                                                       "os_sensor", "os_imu")
    np.testing.assert_allclose(tree.lookup("base_footprint", "os_imu"), footprint_T_imu, atol=1e-12)
    np.testing.assert_allclose(tree.lookup("os_imu", "os_imu"), np.eye(4))
    # A point 3 m ahead of the LiDAR's own x axis is behind the robot: os_lidar looks backwards.
    ahead_of_lidar = tree.lookup("base_link", LIDAR) @ [3.0, 0.0, 0.0, 1.0]
    assert ahead_of_lidar[0] < -2.8


def test_missing_frames_and_links_are_named():
    tree = j100_tree()
    with pytest.raises(TransformError, match=r"frame 'velodyne' is not in the transform tree \(it has base_footprint"):
        tree.lookup("base_link", "velodyne")
    # The RealSense driver's TF without the robot's joint to the camera: two separate trees.
    cut = j100_tree([e for e in J100_TREE if e[1] != "camera_0_link"])
    with pytest.raises(TransformError) as err:
        cut.lookup("base_link", CAMERA)
    message = str(err.value)
    assert "no transform chain" in message and "'camera_0_link'" in message and "'base_footprint'" in message
    assert "missing link is one that gives 'camera_0_link' a parent" in message


def test_bad_edges_are_refused():
    tree = j100_tree()
    with pytest.raises(TransformError, match="makes a loop"):
        tree.add("os_lidar", "base_link", np.eye(4))
    with pytest.raises(TransformError, match="not a rotation"):
        tree.add("base_link", "skewed", np.diag([1.0, 2.0, 1.0, 1.0]))
    with pytest.raises(TransformError, match="needs both frame ids"):
        tree.add("", "x", np.eye(4))
    # A later edge for a child replaces the earlier one (tf2's rule); a leading '/' is the same frame.
    tree.add("/os_sensor", "os_imu", hand_matrix([0.0, 0.0, 0.5], _q()))
    assert tree.lookup("os_sensor", "os_imu")[2, 3] == pytest.approx(0.5)


def test_quaternion_and_angles_agree_with_scipy():
    rng = np.random.default_rng(3)
    for rotation in Rotation.random(200, random_state=rng):
        r = rotation.as_matrix()
        q = quaternion_from_rotation(r)
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), r, atol=1e-12)
        assert q[3] >= 0
        roll, pitch, yaw = rpy_from_rotation(r)
        np.testing.assert_allclose(Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix(), r, atol=1e-12)
    assert rpy_from_rotation(Rotation.from_euler("xyz", [0.3, PI / 2, 0.1]).as_matrix()) is None


@pytest.mark.parametrize("rpy", [(0.0, 0.2, 0.0), (0.1, -0.4, 2.9), (0.0, PI / 2, 0.3), (PI, 0.1, -PI)])
def test_a_mount_from_a_transform_gives_the_transform_back(rpy):
    """Any optical-frame pose, a camera looking straight down (pitch 90 deg: a quaternion) included."""
    body = Rotation.from_euler("xyz", rpy).as_matrix()
    base_T_optical = np.eye(4)
    base_T_optical[:3, :3] = body @ BODY_FROM_OPTICAL
    base_T_optical[:3, 3] = [0.2, -0.05, 0.4]
    mount = camera_mount_from_transform(base_T_optical, "/camera_optical_frame")
    assert mount.frame == "camera_optical_frame"
    np.testing.assert_allclose(base_from_camera(mount), base_T_optical, atol=1e-12)
    np.testing.assert_allclose(np.asarray(mount.rotation), body, atol=1e-12)
    assert (mount.quaternion is not None) == (abs(rpy[1]) == PI / 2)
    lidar = lidar_mount_from_transform(base_T_optical, "lidar")
    np.testing.assert_allclose(base_from_lidar(lidar), base_T_optical, atol=1e-12)


def test_profile_from_the_j100_tree():
    jackal = load_robot("jackal")
    tree = j100_tree()
    profile = profile_from_tree(jackal, tree, "base_link", CAMERA, LIDAR)
    assert profile.base_frame == "base_link" and profile.base_height == pytest.approx(0.0655, abs=1e-12)
    assert profile.camera_mount.frame == CAMERA and profile.lidar_mount.frame == LIDAR
    np.testing.assert_allclose(base_from_camera(profile.camera_mount), BASE_T_OPTICAL, atol=1e-12)
    # The body is the colour frame (x forward): the optical rotation taken back out.
    np.testing.assert_allclose(np.asarray(profile.camera_mount.rotation), BASE_T_COLOR_BODY[:3, :3], atol=1e-12)
    assert profile.camera_mount.pitch_down_deg == pytest.approx(math.degrees(0.2), abs=0.5)
    np.testing.assert_allclose(base_from_lidar(profile.lidar_mount), BASE_T_LIDAR, atol=1e-12)
    assert abs(profile.lidar_mount.yaw_deg) == pytest.approx(180.0 - math.degrees(0.02), abs=1e-9)
    assert profile.lidar_mount.z == pytest.approx(0.184 + 0.045 + 0.03618, abs=1e-12)
    assert profile.limits.max_linear_velocity == jackal.limits.max_linear_velocity  # the rest stays
    # Without names the profile's own frames ("camera_optical", "lidar") are looked for; absent, the mounts stay.
    kept = profile_from_tree(jackal, tree)
    assert kept.camera_mount == jackal.camera_mount and kept.lidar_mount == jackal.lidar_mount
    assert kept.base_height == pytest.approx(0.0655)
    with pytest.raises(TransformError, match="its optical frames: camera_0_color_optical_frame, "
                                             "camera_0_depth_optical_frame"):
        profile_from_tree(jackal, tree, camera_frame="camera_optical")
    with pytest.raises(TransformError, match="base frame 'base' is not in the transform tree"):
        profile_from_tree(jackal, tree, base="base")


def test_base_height_from_either_direction_of_the_footprint_joint():
    """The J100 URDF's own joint runs base_link -> base_footprint at z -0.0655."""
    edges = [("base_link", "base_footprint", [0.0, 0.0, -0.0655], _q())] + J100_TREE[1:]
    profile = profile_from_tree(load_robot("jackal"), j100_tree(edges), camera_frame=CAMERA)
    assert profile.base_height == pytest.approx(0.0655, abs=1e-12)
    above = [("base_link", "base_footprint", [0.0, 0.0, 0.1], _q())] + J100_TREE[1:]
    with pytest.raises(TransformError, match="above 'base_link'"):
        profile_from_tree(load_robot("jackal"), j100_tree(above))


def test_the_written_profile_keeps_every_other_section_and_comment(tmp_path):
    jackal = load_robot("jackal")
    text = robot_file("jackal").read_text()
    profile = profile_from_tree(jackal, j100_tree(), camera_frame=CAMERA, lidar_frame=LIDAR)
    written = profile_yaml(text, jackal, profile, header="made by a test", comments={"lidar_mount": "from TF"})
    assert written.startswith("# made by a test\n")
    for line in text.splitlines():  # every comment line of the shipped file stays
        if line.lstrip().startswith("#"):
            assert line in written.splitlines()
    assert "lidar_mount:  # from TF" in written and f"  frame: {CAMERA}" in written
    original, new = yaml.safe_load(text), yaml.safe_load(written)
    assert set(new) == set(original)
    for section in set(original) - {"robot", "camera_mount", "lidar_mount"}:
        assert new[section] == original[section], section
    assert new["robot"] == {**original["robot"], "base_frame": "base_link", "base_height": 0.0655}
    out = tmp_path / "j100.yaml"
    out.write_text(written)
    loaded = load_robot(out)
    np.testing.assert_allclose(base_from_camera(loaded.camera_mount), BASE_T_OPTICAL, atol=1e-9)
    np.testing.assert_allclose(base_from_lidar(loaded.lidar_mount), BASE_T_LIDAR, atol=1e-9)
    assert loaded.base_height == 0.0655 and loaded.camera == jackal.camera and loaded.lidar == jackal.lidar


def test_a_flow_style_file_is_written_as_plain_yaml_with_the_same_content(tmp_path):
    jackal = load_robot("jackal")
    document = yaml.safe_load(robot_file("jackal").read_text())
    flow = yaml.safe_dump(document, default_flow_style=True, width=1000)  # one line: no block to edit
    profile = profile_from_tree(jackal, j100_tree(), camera_frame=CAMERA, lidar_frame=LIDAR)
    written = profile_yaml(flow, jackal, profile)
    out = tmp_path / "flow.yaml"
    out.write_text(written)
    loaded = load_robot(out)
    np.testing.assert_allclose(base_from_camera(loaded.camera_mount), BASE_T_OPTICAL, atol=1e-9)
    assert yaml.safe_load(written)["planner"] == document["planner"]
