"""Sensor frames: which frame each message may carry (ganav_core.frames), real driver layouts through
the costmap (an Ouster cloud in os_lidar, the same cloud in base_link), and mounts from TF at start
(ganav_ros.tf_lookup) against a stand-in tf2 buffer."""
import dataclasses
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_tf_tree import BASE_T_LIDAR, BASE_T_OPTICAL, CAMERA, LIDAR, j100_tree

from ganav_core.costmap import Costmap, CostmapConfig
from ganav_core.frames import SensorFrames
from ganav_core.geometry import base_from_camera, base_from_lidar, invert_rigid
from ganav_core.robots import LidarMount, load_robot

JACKAL = load_robot("jackal")
# An Ouster on the rear mount: its clouds are in os_lidar, half a turn about z from os_sensor (the
# sensor's lidar_to_sensor_transform), so the LiDAR's own x axis looks backwards.
OUSTER = LidarMount(x=-0.12, y=0.0, z=0.30, yaw_deg=180.0, frame="os_lidar")
BOX = (2.8, 3.2, -0.2, 0.2, 0.5)  # x0, x1, y0, y1, height above the ground: 3 m ahead of the robot


def ouster_jackal():
    return dataclasses.replace(JACKAL, lidar_mount=OUSTER)


def cast(base_T_lidar, ground_z, box=BOX, beams=32, azimuth_step_deg=0.35, max_range=20.0):
    """(N, 3) returns in the LiDAR frame of a +-22.5 degree spinning scanner over flat ground at
    base_link z = ground_z with one box on it (an analytic ray caster)."""
    elevation = np.radians(np.linspace(-22.5, 22.5, beams))
    azimuth = np.radians(np.arange(0.0, 360.0, azimuth_step_deg))
    az, el = np.meshgrid(azimuth, elevation, indexing="ij")
    local = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    d = local @ base_T_lidar[:3, :3].T  # ray directions in base_link
    o = base_T_lidar[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[:, 2] < 0, (ground_z - o[2]) / d[:, 2], np.inf)
        x_lo, x_hi, y_lo, y_hi, height = box
        lo = (np.array([x_lo, y_lo, ground_z]) - o) / d
        hi = (np.array([x_hi, y_hi, ground_z + height]) - o) / d
        near, far = np.minimum(lo, hi).max(1), np.maximum(lo, hi).min(1)
        t = np.where((far >= np.maximum(near, 0.0)) & (near > 0), np.minimum(t, near), t)
    keep = t <= max_range
    return (local[keep] * t[keep, None]).astype(np.float32)


def to_frame(frame_T_base, points):
    return (points @ frame_T_base[:3, :3].T + frame_T_base[:3, 3]).astype(np.float32)


def lethal_at(costmap, x, y, reach=0.45) -> bool:
    """Any lethal elevation cell within `reach` (m, per axis) of (x, y): the box's face the LiDAR sees."""
    grid = costmap.grid("elevation")
    rows, cols = np.mgrid[0:grid.shape[0], 0:grid.shape[1]]
    cx, cy = grid.cell_to_world(rows, cols)
    near = (np.abs(cx - x) <= reach) & (np.abs(cy - y) <= reach)
    return bool((grid.data[near] == 100).any())


def seen_at(costmap, x, y, reach=0.45) -> bool:
    """Any known elevation cell within `reach` of (x, y), so "not lethal" there means measured free."""
    grid = costmap.grid("elevation")
    rows, cols = np.mgrid[0:grid.shape[0], 0:grid.shape[1]]
    cx, cy = grid.cell_to_world(rows, cols)
    return bool((grid.data[(np.abs(cx - x) <= reach) & (np.abs(cy - y) <= reach)] >= 0).any())


# -- which frames -----------------------------------------------------------------------------------
def test_clouds_take_the_lidar_frame_or_the_base_frame_and_nothing_else():
    frames = SensorFrames.from_profile(ouster_jackal())
    np.testing.assert_allclose(frames.base_T_cloud("os_lidar"), base_from_lidar(OUSTER))
    np.testing.assert_allclose(frames.base_T_cloud("/os_lidar"), base_from_lidar(OUSTER))  # ROS 1 spelling
    np.testing.assert_array_equal(frames.base_T_cloud("base_link"), np.eye(4))
    for foreign in ("os_sensor", "lidar", "", "odom", "velodyne"):
        assert frames.cloud_frame(foreign) is None and frames.base_T_cloud(foreign) is None
    assert frames.is_camera_frame("camera_optical") and not frames.is_camera_frame("camera_link")
    assert not frames.is_camera_frame("") and not frames.accepts("mask", "base_link")
    line = frames.mismatch("cloud", "os_sensor")
    assert line == ("cloud in frame 'os_sensor', expected 'os_lidar' (lidar_mount.frame) or 'base_link' "
                    "(robot.base_frame); set lidar_mount.frame in params/robots/jackal.yaml to the frame the "
                    "driver publishes, or choose another robot file with costmap.robot")
    assert frames.mismatch("mask", "").startswith("mask in no frame id (''), expected 'camera_optical' "
                                                  "(camera_mount.frame, the camera images' frame); set "
                                                  "camera_mount.frame in params/robots/jackal.yaml")


def test_an_ouster_cloud_in_os_lidar_puts_a_box_ahead_of_the_robot_ahead():
    robot = ouster_jackal()
    ground = -robot.base_height
    base_T_lidar = base_from_lidar(robot.lidar_mount)
    points = cast(base_T_lidar, ground)
    frames = SensorFrames.from_profile(robot)
    assert frames.cloud_frame("os_lidar") == "lidar"
    # The box is behind the LiDAR's own x axis: its raw returns lie at x < 0 in os_lidar.
    high = points[:, 2] > ground - base_T_lidar[2, 3] + 0.25
    assert high.sum() > 50 and np.all(points[high, 0] < -2.5)
    costmap = Costmap(CostmapConfig(robot="jackal"), robot=robot)
    costmap.update_scan(points, 1_000_000_000, np.eye(4))
    assert lethal_at(costmap, 3.0, 0.0) and not lethal_at(costmap, -3.0, 0.0) and seen_at(costmap, -3.0, 0.0)
    assert not lethal_at(costmap, 0.0, 3.0) and not lethal_at(costmap, 0.0, -3.0)
    # The same returns read with a mount that ignores os_lidar's half turn put the box behind the robot.
    unturned = dataclasses.replace(robot, lidar_mount=dataclasses.replace(OUSTER, yaw_deg=0.0))
    wrong = Costmap(CostmapConfig(robot="jackal"), robot=unturned)
    wrong.update_scan(points, 1_000_000_000, np.eye(4))
    assert lethal_at(wrong, -3.0 - 2 * 0.12, 0.0) and not lethal_at(wrong, 3.0, 0.0)


def test_the_same_cloud_already_in_base_link_is_used_without_the_mount():
    """A driver or filter that publishes in base_link (pointcloud_to_base, a self filter): identity."""
    robot = ouster_jackal()
    base_T_lidar = base_from_lidar(robot.lidar_mount)
    in_lidar = cast(base_T_lidar, -robot.base_height)
    in_base = to_frame(base_T_lidar, in_lidar)
    frames = SensorFrames.from_profile(robot)
    base_T_sensor = frames.base_T_cloud("base_link")
    np.testing.assert_array_equal(base_T_sensor, np.eye(4))
    np.testing.assert_allclose(to_frame(invert_rigid(base_T_lidar), in_base), in_lidar, atol=1e-5)
    costmap = Costmap(CostmapConfig(robot="jackal"), robot=robot)
    costmap.update_scan(in_base, 1_000_000_000, np.eye(4), base_T_sensor=base_T_sensor)
    assert lethal_at(costmap, 3.0, 0.0) and not lethal_at(costmap, -3.0, 0.0)
    # Read through the LiDAR mount instead, the turn would be applied twice: the box would land behind.
    twice = Costmap(CostmapConfig(robot="jackal"), robot=robot)
    twice.update_scan(in_base, 1_000_000_000, np.eye(4))
    assert not lethal_at(twice, 3.0, 0.0)


# -- mounts from TF at start ------------------------------------------------------------------------
class LookupFailed(Exception):
    """What a tf2 buffer raises when a frame does not arrive in time (tf2.LookupException and kin)."""


class StandInBuffer:
    """tf2_ros.Buffer's lookup_transform(target, source, time, timeout) over a transform tree; a frame
    it lacks "waits" out the timeout on a fake clock, then raises."""

    def __init__(self, tree, clock):
        self.tree, self.clock, self.calls = tree, clock, []

    def lookup_transform(self, target, source, time, timeout):
        from geometry_msgs.msg import TransformStamped

        wait = timeout.nanoseconds * 1e-9
        self.calls.append((target, source, time.nanoseconds, wait))
        if source not in self.tree:
            self.clock.now += wait
            raise LookupFailed(f'"{source}" passed to lookupTransform argument source_frame does not exist.')
        m = self.tree.lookup(target, source)
        msg = TransformStamped()
        msg.header.frame_id, msg.child_frame_id = target, source
        t, q = msg.transform.translation, msg.transform.rotation
        t.x, t.y, t.z = (float(v) for v in m[:3, 3])
        q.x, q.y, q.z, q.w = (float(v) for v in Rotation.from_matrix(m[:3, :3]).as_quat())
        return msg


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def _j100_profile():
    return dataclasses.replace(JACKAL, camera_mount=dataclasses.replace(JACKAL.camera_mount, frame=CAMERA),
                               lidar_mount=dataclasses.replace(JACKAL.lidar_mount, frame=LIDAR))


def test_mounts_from_a_tf_buffer():
    pytest.importorskip("geometry_msgs")
    from ganav_ros.tf_lookup import mounts_from_buffer

    clock = FakeClock()
    buffer = StandInBuffer(j100_tree(), clock)
    found = mounts_from_buffer(buffer, _j100_profile(), timeout_s=3.0, clock=clock)
    assert found.from_tf == ("camera_mount", "lidar_mount", "base_height") and found.problems == ()
    np.testing.assert_allclose(base_from_camera(found.profile.camera_mount), BASE_T_OPTICAL, atol=1e-9)
    np.testing.assert_allclose(base_from_lidar(found.profile.lidar_mount), BASE_T_LIDAR, atol=1e-9)
    assert found.profile.base_height == pytest.approx(0.0655, abs=1e-9)
    assert found.profile.camera_mount.frame == CAMERA and found.profile.lidar_mount.frame == LIDAR
    # Each lookup asks for the latest transform (time 0) with what is left of the timeout.
    assert [c[:3] for c in buffer.calls] == [("base_link", CAMERA, 0), ("base_link", LIDAR, 0),
                                             ("base_link", "base_footprint", 0)]
    assert buffer.calls[0][3] == pytest.approx(3.0)
    assert found.summary("params/robots/jackal.yaml") == (
        f"mounts_from_tf: from TF: camera base_link -> {CAMERA}, LiDAR base_link -> {LIDAR}, base_height 0.0655 m "
        "from base_footprint")


def test_a_sensor_missing_from_tf_keeps_the_profiles_mount_after_the_timeout():
    pytest.importorskip("geometry_msgs")
    from ganav_ros.tf_lookup import MIN_WAIT_S, mounts_from_buffer

    clock = FakeClock()
    tree = j100_tree()
    robot = dataclasses.replace(_j100_profile(), lidar_mount=dataclasses.replace(JACKAL.lidar_mount, frame="velodyne"))
    buffer = StandInBuffer(tree, clock)
    found = mounts_from_buffer(buffer, robot, timeout_s=2.0, clock=clock)
    assert found.from_tf == ("camera_mount", "base_height")
    assert found.profile.lidar_mount == robot.lidar_mount  # kept
    np.testing.assert_allclose(base_from_camera(found.profile.camera_mount), BASE_T_OPTICAL, atol=1e-9)
    assert found.problems == ("lidar_mount: no base_link -> velodyne (LookupFailed: \"velodyne\" passed to "
                              "lookupTransform argument source_frame does not exist.)",)
    assert "the jackal profile's (params/robots/jackal.yaml) for the rest: lidar_mount: no base_link -> velodyne" \
        in found.summary("params/robots/jackal.yaml")
    # Nothing arrives at all: the first lookup waits out the whole timeout, the next only the minimum.
    clock = FakeClock()
    empty = StandInBuffer(j100_tree([]), clock)
    nothing = mounts_from_buffer(empty, robot, timeout_s=2.0, clock=clock)
    assert nothing.profile == robot and nothing.from_tf == () and len(nothing.problems) == 2
    assert [c[3] for c in empty.calls] == [pytest.approx(2.0), pytest.approx(MIN_WAIT_S)]  # no footprint try
    assert clock.now - 100.0 == pytest.approx(2.0 + MIN_WAIT_S)
    assert nothing.summary("x.yaml").startswith("mounts_from_tf: nothing from TF; the jackal profile's (x.yaml)")


def test_without_tf2_ros_there_is_no_buffer_and_a_reason(monkeypatch):
    from ganav_ros.tf_lookup import open_tf_buffer

    for name in ("tf2_ros", "tf2_ros.buffer", "tf2_ros.transform_listener"):
        monkeypatch.setitem(sys.modules, name, None)  # import fails, as where ROS comes from PyPI wheels
    buffer, close, why = open_tf_buffer(node=None)  # the import fails before a node is needed
    assert buffer is None and "tf2_ros is not importable" in why and "ros-jazzy-tf2-ros" in why
    close()  # a no-op


def test_the_frame_checks_follow_the_profiles_frames():
    """A mount from TF keeps its frame, so the frame checks follow it."""
    frames = SensorFrames.from_profile(_j100_profile())
    assert frames.cloud_frame(LIDAR) == "lidar" and frames.is_camera_frame(CAMERA)
    assert frames.base_T_lidar[2, 3] == pytest.approx(JACKAL.lidar_mount.z)


def test_a_tf2_ros_listener_spins_the_node_in_its_own_thread_until_closed(monkeypatch):
    """open_tf_buffer against a stand-in of tf2_ros's Buffer and TransformListener (their Jazzy API:
    `TransformListener(buffer, node, spin_thread=True)`, `.executor`, `.dedicated_listener_thread`)."""
    import threading
    import types

    from ganav_ros.tf_lookup import open_tf_buffer

    made = {}

    class Executor:
        def __init__(self):
            self.stopped = threading.Event()

        def shutdown(self):
            self.stopped.set()

    class TransformListener:
        def __init__(self, buffer, node, *, spin_thread=False):
            made.update(buffer=buffer, node=node, spin_thread=spin_thread, unregistered=False)
            self.executor = Executor()
            self.dedicated_listener_thread = threading.Thread(target=self.executor.stopped.wait)
            self.dedicated_listener_thread.start()
            made["listener"] = self

        def unregister(self):
            made["unregistered"] = True

    buffer_module = types.ModuleType("tf2_ros.buffer")
    buffer_module.Buffer = type("Buffer", (), {})
    listener_module = types.ModuleType("tf2_ros.transform_listener")
    listener_module.TransformListener = TransformListener
    monkeypatch.setitem(sys.modules, "tf2_ros", types.ModuleType("tf2_ros"))
    monkeypatch.setitem(sys.modules, "tf2_ros.buffer", buffer_module)
    monkeypatch.setitem(sys.modules, "tf2_ros.transform_listener", listener_module)
    node = object()
    buffer, close, why = open_tf_buffer(node)
    assert why == "" and made["buffer"] is buffer and made["node"] is node and made["spin_thread"] is True
    assert made["listener"].dedicated_listener_thread.is_alive()
    close()
    assert not made["listener"].dedicated_listener_thread.is_alive() and made["unregistered"]
