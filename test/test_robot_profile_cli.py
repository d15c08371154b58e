"""`ganav-ros robot-profile --from-bag`: MCAP bags with a Clearpath-like /tf_static (rosbags writer),
the written robot file checked against hand-chained transforms, bad input as one line. No rclpy."""
import dataclasses
import math

import numpy as np
import pytest
import yaml
from test_tf_tree import BASE_T_LIDAR, BASE_T_OPTICAL, CAMERA, J100_TREE, LIDAR, _q, hand_matrix

from ganav_core.bags.io import BagWriter
from ganav_core.bags.messages import header, typestore
from ganav_core.bags.tf import TF_MESSAGE, read_bag_transforms
from ganav_core.geometry import base_from_camera, base_from_lidar
from ganav_core.robots import load_robot, robot_file
from ganav_ros.cli import main

START = 1_700_000_000 * 10**9


def _transform(parent, child, translation, quaternion, stamp=START):
    t = typestore().types
    return t["geometry_msgs/msg/TransformStamped"](
        header=header(stamp, parent), child_frame_id=child,
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=float(translation[0]), y=float(translation[1]),
                                                        z=float(translation[2])),
            rotation=t["geometry_msgs/msg/Quaternion"](x=float(quaternion[0]), y=float(quaternion[1]),
                                                        z=float(quaternion[2]), w=float(quaternion[3]))))


def _tf_message(edges, stamp=START):
    return typestore().types[TF_MESSAGE](transforms=[_transform(*edge, stamp=stamp) for edge in edges])


def write_tf_bag(path, edges=J100_TREE, topic="/tf_static", dynamic=()):
    """A bag as a Clearpath robot records it: robot_state_publisher's /tf_static (the platform and the
    mounts), the camera and LiDAR drivers' own /tf_static, odometry on /tf; `dynamic` edges on /tf."""
    drivers = {"camera_0_color_frame", CAMERA, "camera_0_depth_frame", "camera_0_depth_optical_frame", LIDAR,
               "os_imu"}
    platform = [e for e in edges if e[1] not in drivers]
    with BagWriter(path) as bag:
        bag.write(topic, TF_MESSAGE, _tf_message(platform), START)
        realsense = [e for e in edges if e[1] in drivers and "os_" not in e[1]]
        ouster = [e for e in edges if e[1] in drivers and "os_" in e[1]]
        bag.write(topic, TF_MESSAGE, _tf_message(realsense), START + 1)
        bag.write(topic, TF_MESSAGE, _tf_message(ouster), START + 2)
        for k in range(3):
            stamp = START + (k + 1) * 100_000_000
            odom = ("odom", "base_footprint", [0.1 * k, 0.0, 0.0], _q(yaw=0.05 * k))
            bag.write(topic.replace("tf_static", "tf"), TF_MESSAGE, _tf_message([odom, *dynamic], stamp), stamp)
    return path


def _run(capsys, *args):
    code = main(["robot-profile", *[str(a) for a in args]])
    out, err = capsys.readouterr()
    return code, out, err


def test_the_profile_from_a_j100_bag_matches_the_hand_chained_transforms(tmp_path, capsys):
    bag = write_tf_bag(tmp_path / "j100_tf")
    out = tmp_path / "j100.yaml"
    code, printed, err = _run(capsys, "--from-bag", bag, "--robot", "jackal", "--camera-frame", CAMERA,
                              "--lidar-frame", LIDAR, "--out", out)
    assert code == 0, err
    assert f"read {len(J100_TREE)} transforms ({len(J100_TREE) + 1} frames) from /tf_static" in printed
    assert "robot: base_frame base_link, base_height 0.0655 m" in printed
    assert "camera_mount: x 0.1542801126, y 0.0149819942, z 0.2051470075, pitch_down_deg " in printed
    assert f"frame {CAMERA}" in printed and f"frame {LIDAR}" in printed and f"wrote {out}" in printed
    profile = load_robot(out)
    np.testing.assert_allclose(base_from_camera(profile.camera_mount), BASE_T_OPTICAL, atol=1e-9)
    np.testing.assert_allclose(base_from_lidar(profile.lidar_mount), BASE_T_LIDAR, atol=1e-9)
    assert profile.base_frame == "base_link" and profile.base_height == pytest.approx(0.0655, abs=1e-12)
    assert profile.camera_mount.frame == CAMERA and profile.lidar_mount.frame == LIDAR
    # os_lidar is turned half a turn (less the 0.02 rad of os_sensor) from base_link.
    assert abs(profile.lidar_mount.yaw_deg) == pytest.approx(180.0 - math.degrees(0.02), abs=1e-8)
    original, written = yaml.safe_load(robot_file("jackal").read_text()), yaml.safe_load(out.read_text())
    for section in ("camera", "lidar", "command", "planner", "costmap"):
        assert written[section] == original[section], section
    assert profile.limits == dataclasses.replace(load_robot("jackal").limits, base_height=0.0655)
    text = out.read_text()
    assert text.startswith(f"# Made by `ganav-ros robot-profile --from-bag {bag} --robot jackal --camera-frame "
                           f"{CAMERA} --lidar-frame {LIDAR} --out j100.yaml`:\n# robot.base_frame, robot.base_height "
                           "and the mounts from the bag's TF (/tf_static),\n# every other section from ")
    assert f"camera_mount:  # camera body in base_link, from j100_tf's TF base_link -> {CAMERA}" in text


def test_a_namespaced_tf_and_a_camera_on_a_moving_joint(tmp_path, capsys):
    """Clearpath's Jazzy robots publish TF under their namespace; a pan joint's TF is on /tf only."""
    edges = [e for e in J100_TREE if e[1] != "camera_0_link"]
    pan = ("front_0_mount", "camera_0_link", [0.035, 0.0, 0.021], _q(0.0, 0.2, 0.3))
    bag = write_tf_bag(tmp_path / "ns_tf", edges, topic="/j100_0001/tf_static", dynamic=[pan])
    static = read_bag_transforms(bag)
    assert static.topics == ["/j100_0001/tf_static"] and static.tree.parent("camera_0_link") is None
    out = tmp_path / "pan.yaml"
    code, _, err = _run(capsys, "--from-bag", bag, "--camera-frame", CAMERA, "--out", out)
    assert code == 2 and err.count("\n") == 1 and "no transform chain" in err and "'camera_0_link'" in err
    code, printed, err = _run(capsys, "--from-bag", bag, "--camera-frame", CAMERA, "--lidar-frame", LIDAR,
                              "--tf", "--out", out)
    assert code == 0, err
    assert "/j100_0001/tf, /j100_0001/tf_static" in printed
    chained = (hand_matrix([0.0, 0.0, 0.0], _q()) @ hand_matrix([0.0, 0.0, 0.184], _q())
               @ hand_matrix([0.12, 0.0, 0.0], _q()) @ hand_matrix(pan[2], pan[3])
               @ hand_matrix([0.0, 0.015, 0.0], _q(0.001, -0.002, 0.0005)) @ hand_matrix([0, 0, 0], _q(-math.pi / 2,
                                                                                                      0, -math.pi / 2)))
    np.testing.assert_allclose(base_from_camera(load_robot(out).camera_mount), chained, atol=1e-9)


def test_sensors_the_bag_lacks_keep_the_profiles_mounts(tmp_path, capsys):
    edges = [e for e in J100_TREE if "os_" not in e[1]]  # no Ouster driver running
    bag = write_tf_bag(tmp_path / "no_lidar", edges)
    out = tmp_path / "partial.yaml"
    code, printed, err = _run(capsys, "--from-bag", bag, "--robot", "husky", "--out", out)
    assert code == 0, err
    husky = load_robot("husky")
    assert ("camera_mount: kept the husky profile's (frame 'camera_optical' is not in the bag; its optical frames: "
            "camera_0_color_optical_frame, camera_0_depth_optical_frame; pass --camera-frame)") in printed
    assert "lidar_mount: kept the husky profile's (frame 'lidar' is not in the bag; pass --lidar-frame)" in printed
    profile = load_robot(out)
    assert profile.camera_mount == husky.camera_mount and profile.lidar_mount == husky.lidar_mount
    assert profile.base_height == pytest.approx(0.0655)  # the bag's base_footprint
    # A body frame (x forward, z up) given for the optical one is pointed out.
    code, printed, _ = _run(capsys, "--from-bag", bag, "--camera-frame", "camera_0_link", "--out", out)
    assert code == 0 and "warning: camera_0_link looks like a camera body frame (z up)" in printed
    code, printed, _ = _run(capsys, "--from-bag", bag, "--camera-frame", CAMERA, "--out", out)
    assert code == 0 and "warning" not in printed


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    out = tmp_path / "x.yaml"
    code, _, err = _run(capsys, "--from-bag", tmp_path / "missing", "--out", out)
    assert code == 2 and err.count("\n") == 1 and "not a rosbag2 bag" in err
    no_tf = tmp_path / "no_tf"
    with BagWriter(no_tf) as bag:
        t = typestore().types
        bag.write("/chatter", "std_msgs/msg/String", t["std_msgs/msg/String"](data="hi"), START)
    code, _, err = _run(capsys, "--from-bag", no_tf, "--out", out)
    assert code == 2 and err.count("\n") == 1
    assert "no /tf_static topic of type tf2_msgs/msg/TFMessage (the bag has /chatter)" in err
    bag = write_tf_bag(tmp_path / "tf")
    code, _, err = _run(capsys, "--from-bag", bag, "--camera-frame", "camera_color_optical_frame", "--out", out)
    assert code == 2 and err.count("\n") == 1
    assert "camera frame 'camera_color_optical_frame' is not in the transform tree (its optical frames:" in err
    code, _, err = _run(capsys, "--from-bag", bag, "--robot", "rover", "--out", out)
    assert code == 2 and "unknown robot 'rover'" in err
    assert not out.exists()
