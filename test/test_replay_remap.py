"""ganav-ros replay over localhost DDS: remap, namespace and strip publish on the resolved names; the
start offset and duration play exactly the hand-counted messages; a loop keeps its timing and says
when /clock goes back; bad values are one line; a Clearpath-like bag wired as `bag info` suggests
drives segmentation_node and costmap_node to a costmap."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from ros_helpers import OutputReader, Peer, node_process, pin_domain, ros_env, unique_domain, wait_for, wait_for_line

from ganav_core.bags import messages as m
from ganav_core.bags.io import BagWriter, read_messages
from ganav_core.errors import GanavError
from ganav_ros.cli import main as ros_main
from ganav_ros.replay import replay

ROOT = Path(__file__).resolve().parents[1]
START = 1_000_000_000 * 10**9
ODOM, GOAL, DIAG, OTHER = ("/j100_0000/platform/odom/filtered", "/j100_0000/goal_pose", "/j100_0000/diagnostics",
                           "/other/pose")
# Log times in seconds from START; the bag spans 0.9 s.
STAMPS = {ODOM: [k / 10 for k in range(10)], GOAL: [0.0, 0.25, 0.5, 0.75], DIAG: [0.0, 0.5], OTHER: [0.9]}


@pytest.fixture
def domain(monkeypatch):
    domain = unique_domain()
    pin_domain(monkeypatch, domain)
    return domain


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    from ganav_core.sim.robot import Odometry
    from ganav_core.sim.transforms import Pose3D

    path = tmp_path_factory.mktemp("remap") / "bag"
    t = m.typestore().types
    zero = (0.0,) * 36
    with BagWriter(path) as writer:
        for topic, stamps in STAMPS.items():
            for k, s in enumerate(stamps):
                stamp = START + round(s * 1e9)
                if topic == ODOM:
                    msg = m.odometry_msg(Odometry(s, Pose3D(float(k), 0.0), (0, 0, 0), (0, 0, 0), zero, zero), stamp)
                elif topic == DIAG:
                    msg = t["diagnostic_msgs/msg/DiagnosticArray"](header=m.header(stamp, ""), status=[])
                else:
                    msg = m.pose_stamped_msg(float(k), 0.0, 0.0, 0.0, stamp)
                writer.write(topic, {ODOM: m.ODOMETRY, DIAG: "diagnostic_msgs/msg/DiagnosticArray"}.get(
                    topic, m.POSE_STAMPED), msg, stamp)
    return path


def _listen(peer, topics: dict, received: dict):
    from rclpy.qos import QoSProfile

    for topic, kind in topics.items():
        received[topic] = []
        peer.node.create_subscription(kind, topic, lambda msg, t=topic: received[t].append((time.monotonic(), msg)),
                                      QoSProfile(depth=100))


def test_strip_remap_and_namespace_publish_on_the_resolved_names(bag, domain):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry

    expected = {"/robot1/odom": 10, "/robot1/goal_pose": 4, "/diagnostics": 2, "/robot1/other/pose": 1}
    got = {}
    with Peer(domain) as peer:
        _listen(peer, {"/robot1/odom": Odometry, "/robot1/goal_pose": PoseStamped, "/diagnostics": DiagnosticArray,
                       "/robot1/other/pose": PoseStamped, GOAL: PoseStamped, "/odom": Odometry}, got)
        report = replay(bag, max_speed=True, strip_namespace="/j100_0000", remap=[f"{ODOM}:=odom"],
                        namespace="robot1", progress=False, wait=5.0, settle=0.3)
        assert wait_for(lambda: {t: len(got[t]) for t in expected} == expected, 5), {t: len(v) for t, v in got.items()}
    assert report.published == expected
    assert report.names == {ODOM: "/robot1/odom", GOAL: "/robot1/goal_pose", DIAG: "/diagnostics",
                            OTHER: "/robot1/other/pose"}
    assert got[GOAL] == [] and got["/odom"] == []  # nothing on the bag's names
    assert [msg.pose.pose.position.x for _, msg in got["/robot1/odom"]] == [float(k) for k in range(10)]


@pytest.mark.parametrize("offset, duration, counts", [
    (0.25, 0.5, {ODOM: 5, GOAL: 2, DIAG: 1}),  # [0.25, 0.75): odometry 0.3-0.7, goals 0.25 and 0.5, diagnostics 0.5
    (0.9, None, {ODOM: 1, OTHER: 1}),  # the last instant: its messages, no more
    (0.0, 0.1, {ODOM: 1, GOAL: 1, DIAG: 1}),  # [0, 0.1): the first of each that starts at 0
])
def test_the_window_plays_exactly_the_messages_inside_it(bag, domain, offset, duration, counts):
    report = replay(bag, max_speed=True, start_offset=offset, duration=duration, progress=False, wait=0.2,
                    settle=0.0)
    assert report.published == counts and report.passes == 1
    end = 0.9 if duration is None else min(0.9, offset + duration)
    assert report.bag_duration_s == pytest.approx(end - offset, abs=1e-6)


def test_three_passes_and_a_window_with_nothing_in_it(bag, domain):
    report = replay(bag, max_speed=True, start_offset=0.25, duration=0.5, passes=3, progress=False, wait=0.2,
                    settle=0.0, log=lambda line: None)
    assert report.published == {ODOM: 15, GOAL: 6, DIAG: 3} and report.passes == 3
    with pytest.raises(GanavError, match=r"no message of the played topics lies in the window 0\.100 s to "
                                         r"0\.600 s of the bag"):
        replay(bag, max_speed=True, topics=[OTHER], start_offset=0.1, duration=0.5, progress=False, wait=0.2)


def test_a_loop_keeps_the_recorded_timing_and_clock_goes_back_once_per_pass(bag, domain):
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock

    got, lines = {}, []
    with Peer(domain) as peer:
        _listen(peer, {GOAL: PoseStamped, "/clock": Clock}, got)
        report = replay(bag, rate=2.0, topics=[GOAL, ODOM], passes=2, clock=True, progress=False, wait=5.0,
                        settle=0.2, log=lines.append)
        assert wait_for(lambda: len(got[GOAL]) == 8 and len(got["/clock"]) == 28, 5), len(got[GOAL])
    assert report.published == {GOAL: 8, ODOM: 20} and report.passes == 2
    arrivals = [t for t, _ in got[GOAL]]
    # Bag 0, 0.25, 0.5, 0.75 s at rate 2 -> 0.125 s apart; pass 2 starts when pass 1's last message (0.9 s) is out.
    assert min(np.diff(arrivals[:4])) > 0.09 and min(np.diff(arrivals[4:])) > 0.09
    assert 0.4 < arrivals[4] - arrivals[0] < 1.2
    assert report.wall_s >= 0.88 + 0.2
    clock = [msg.clock.sec * 10**9 + msg.clock.nanosec for _, msg in got["/clock"]]
    back = [k for k in range(1, len(clock)) if clock[k] < clock[k - 1]]
    assert back == [14] and clock[14] == START  # once, at the second pass, to the window's start
    assert [line for line in lines if "pass 2" in line] == [
        "replay: pass 2: bag time starts again at 1000000000.000 s (/clock goes back to it)"]


def test_loop_runs_until_sigterm_and_reports_what_it_published(bag, domain):
    cmd = [sys.executable, "-m", "ganav_ros.cli", "replay", str(bag), "--loop", "--rate", "5", "--topics", GOAL,
           "--quiet", "--wait", "0.2", "--settle", "0.1"]
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        output = OutputReader(proc, ready_marker="replay: pass 4:")
        assert output.ready.wait(60) and proc.poll() is None, str(output)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 130, str(output)
        output.join()
    finally:
        if proc.poll() is None:
            proc.kill()
    published = output.matching("published ")
    assert len(published) == 1 and int(published[0].split()[1]) >= 12, str(output)  # three whole passes and more
    assert output.count("interrupted") == 1


@pytest.mark.parametrize("args, message", [
    (["--remap", "a:="], "--remap 'a:=': TO is empty"),
    (["--remap", ":=b"], "--remap ':=b': FROM is empty"),
    (["--remap", "/nope:=/x"], "--remap '/nope:=/x': /nope is not in the bag"),
    (["--remap", f"{GOAL}:=/odom", f"{ODOM}:=odom"], f"{GOAL} and {ODOM} would both be published on /odom"),
    (["--strip-namespace", "/a200_0000"], "--strip-namespace '/a200_0000': no topic of the bag is under /a200_0000"),
    (["--namespace", "9robot"], "--namespace: '9robot' is not a topic name"),
    (["--start-offset", "-1"], "--start-offset must be zero or more seconds, got -1"),
    (["--duration", "-2"], "--duration must be a positive number of seconds, got -2"),
    (["--duration", "0"], "--duration must be a positive number of seconds, got 0"),
    (["--start-offset", "0.95"], "--start-offset 0.95 s is past the bag's end: it holds 0.900 s"),
])
def test_bad_values_are_one_line_and_exit_status_2(bag, args, message, capsys):
    assert ros_main(["replay", str(bag), "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ganav-ros replay: error:") and err.count("\n") == 1 and message in err, err


def test_a_clearpath_bag_wired_as_bag_info_suggests_reaches_the_costmap(tmp_path, domain):
    """JPEG camera, CameraInfo, a Velodyne cloud (point_step 22) and the EKF's odometry under /j100_0000,
    replayed with the suggested flags into segmentation_node and costmap_node: the box the LiDAR sees is
    lethal in the costmap, both legs are integrated, nothing is dropped."""
    from clearpath_bag import BOX, robot_profile, write_bag

    from ganav_core.bags.inspect import inspect_bag
    from ganav_core.checkpoint import save_checkpoint
    from ganav_core.groups.grouping import load_grouping
    from ganav_core.model import build_model
    from ganav_ros.diagnostics import diagnostics_values
    from ganav_ros.nav_conversions import occupancy_grid_to_cost_grid
    from ganav_ros.replay import installed

    robot = robot_profile(tmp_path / "robot.yaml")
    write_bag(tmp_path / "bag", robot, seconds=2.0, full=False)
    wiring = inspect_bag(tmp_path / "bag").wiring
    assert {r: s.target for r, s in wiring.suggestions.items()} == {
        "camera": "/camera/image_raw/compressed", "camera_info": "/camera/camera_info", "lidar": "/lidar/points",
        "odom": "/odom", "tf_static": "/tf_static"}
    if not installed(m.TF_MESSAGE):  # the PyPI ROS wheels lack tf2_msgs; nothing here needs TF
        del wiring.suggestions["tf_static"]
    checkpoint = tmp_path / "r32.pt"
    save_checkpoint(checkpoint, build_model(variant="ganav-r32", aux_heads=False),
                    {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": [120, 160],
                     "variant": "ganav-r32"})
    segmentation = {"checkpoint": str(checkpoint), "backend": "onnxruntime", "threads": 1, "input_size": [120, 160],
                    **wiring.parameters["segmentation_node"]}
    costmap = {"costmap.robot": str(robot), "publish_layers": True, "diagnostics_rate": 4.0}
    layers = ["/ganav/costmap", "/ganav/elevation_cost", "/diagnostics"]
    with node_process("ganav_ros.segmentation_node", segmentation, domain,
                      ["--ros-args", "--params-file", str(ROOT / "params" / "segmentation.yaml")]) as seg, \
            node_process("ganav_ros.costmap_node", costmap, domain,
                         ["--ros-args", "--params-file", str(ROOT / "params" / "costmap.yaml")]) as cost:
        wait_for_line(cost, "ready:")
        wait_for_line(seg, "segmenting")
        assert ros_main(["replay", str(tmp_path / "bag"), *wiring.replay_args(), "--record", str(tmp_path / "rec"),
                         "--record-topics", *layers, "--quiet", "--wait", "10", "--settle", "2"]) == 0
        assert seg.poll() is None and cost.poll() is None
    grids = [msg for _, _, _, msg in read_messages(tmp_path / "rec", ["/ganav/costmap"])]
    elevation = [msg for _, _, _, msg in read_messages(tmp_path / "rec", ["/ganav/elevation_cost"])]
    diagnostics = [diagnostics_values(msg) for _, _, _, msg in read_messages(tmp_path / "rec", ["/diagnostics"])
                   if msg.status and msg.status[0].name == "ganav/costmap_node"]
    assert grids and elevation and diagnostics
    values = diagnostics[-1]
    assert int(values["bad_messages"]) == 0 and "mask_age_s" in values and "scan_age_s" in values, values
    grid = occupancy_grid_to_cost_grid(elevation[-1])
    rows, cols = np.mgrid[0:grid.shape[0], 0:grid.shape[1]]
    x, y = grid.cell_to_world(rows, cols)
    x0, _, y0, y1, _ = BOX
    face = (np.abs(x - x0) <= 0.3) & (y >= y0) & (y <= y1)  # the face the LiDAR sees
    assert (grid.data[face] == 100).any()
    behind = (np.abs(x + 4.0) <= 0.5) & (np.abs(y) <= 0.5)  # flat ground: known, not lethal
    assert (grid.data[behind] >= 0).any() and not (grid.data[behind] == 100).any()
    assert (occupancy_grid_to_cost_grid(grids[-1]).data >= 0).sum() > 1000
