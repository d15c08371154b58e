"""The stack's one definition (ganav_ros.stack) and `ganav-ros launch` (ganav_ros.launcher): which
nodes run with which files and parameters, the errors for bad input, and the nodes' DDS environment."""
from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from typing import ClassVar

import pytest
import yaml

from ganav_core.errors import GanavError
from ganav_core.paths import params_dir
from ganav_ros import launcher
from ganav_ros.cli import main
from ganav_ros.dds import DDS_VARIABLES, large_frames_profile
from ganav_ros.stack import nodes_from_launch_arguments, ros_literal, stack_nodes

PARAMS = params_dir()


def by_name(nodes):
    return {n.name: n for n in nodes}


# -- which nodes, files and parameters -----------------------------------------------------------
def test_default_stack_is_three_nodes_each_with_its_shipped_file_and_the_robot_under_its_own_name():
    nodes = stack_nodes()
    assert [n.name for n in nodes] == ["segmentation_node", "costmap_node", "planner_node"]
    assert [n.params_files for n in nodes] == [(PARAMS / "segmentation.yaml",), (PARAMS / "costmap.yaml",),
                                               (PARAMS / "planner.yaml",)]
    assert [n.params for n in nodes] == [{}, {"costmap.robot": "jackal"}, {"robot": "jackal"}]
    assert {n.namespace for n in nodes} == {""}
    assert [(n.executable, n.module) for n in nodes] == [(n.name, f"ganav_ros.{n.name}") for n in nodes]


def test_sim_adds_sim_node_with_scenario_and_seed_and_turns_sim_time_on():
    nodes = by_name(stack_nodes(robot="husky", sim="off_road", seed=7))
    assert list(nodes) == ["segmentation_node", "costmap_node", "planner_node", "sim_node"]
    assert nodes["sim_node"].params == {"robot": "husky", "scenario": "off_road", "seed": 7, "use_sim_time": True}
    assert nodes["sim_node"].params_files == ()
    assert all(n.params["use_sim_time"] is True for n in nodes.values())


@pytest.mark.parametrize("sim, use_sim_time, expected", [
    ("", None, None),  # unset: left to the files (ROS's default is off)
    ("walkway", None, True),
    ("walkway", False, False),
    ("", True, True),
    ("", False, False),
])
def test_use_sim_time_is_on_exactly_when_sim_is_set_unless_given(sim, use_sim_time, expected):
    for node in stack_nodes(sim=sim, use_sim_time=use_sim_time):
        assert node.params.get("use_sim_time") is expected, node


def test_namespace_applies_to_every_node_as_an_absolute_name():
    for given, expected in [("robot1", "/robot1"), ("/robot1/", "/robot1"), ("fleet/r_2", "/fleet/r_2"),
                            ("", ""), ("/", "")]:
        nodes = stack_nodes(namespace=given, sim="trail")
        assert {n.namespace for n in nodes} == {expected}, given
        for node in nodes:
            args = node.ros_arguments()
            assert (["-r", f"__ns:={expected}"] == args[3:5]) if expected else "__ns" not in " ".join(args)


def test_extra_files_follow_the_shipped_one_in_order_and_overrides_come_last(tmp_path):
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    for path in (first, second):
        path.write_text("/**:\n  ros__parameters: {}\n")
    nodes = by_name(stack_nodes(robot="husky", params_files=[second, str(first)],
                                overrides={"costmap_node": {"costmap.robot": "jackal", "publish_rate": 2.0}}))
    assert nodes["planner_node"].params_files == (PARAMS / "planner.yaml", second, first)
    assert nodes["costmap_node"].params == {"costmap.robot": "jackal", "publish_rate": 2.0}
    assert nodes["planner_node"].params == {"robot": "husky"}


def test_a_robot_file_path_is_accepted_and_made_absolute(tmp_path, monkeypatch):
    robot = tmp_path / "rover.yaml"
    robot.write_text((PARAMS / "robots" / "husky.yaml").read_text())
    monkeypatch.chdir(tmp_path)
    nodes = by_name(stack_nodes(robot="./rover.yaml"))
    assert nodes["costmap_node"].params["costmap.robot"] == str(robot.resolve())
    assert nodes["planner_node"].params["robot"] == str(robot.resolve())


@pytest.mark.parametrize("kwargs, named", [
    ({"robot": "rover"}, "unknown robot 'rover'"),
    ({"robot": "/nowhere/rover.yaml"}, "/nowhere/rover.yaml"),
    ({"sim": "beach"}, "unknown scenario 'beach'"),
    ({"params_files": ["/nowhere/extra.yaml"]}, "/nowhere/extra.yaml"),
    ({"seed": "many"}, "seed 'many'"),
    ({"seed": -1}, "seed -1"),
    ({"namespace": "robot-1"}, "namespace 'robot-1'"),
    ({"namespace": "2robot"}, "namespace '2robot'"),
    ({"overrides": {"costmap": {}}}, "'costmap'"),
    ({"params_dir": "/nowhere/params"}, "/nowhere/params"),
])
def test_bad_input_is_one_line_naming_it(kwargs, named):
    with pytest.raises(GanavError) as error:
        stack_nodes(**kwargs)
    assert named in str(error.value) and "\n" not in str(error.value)


def test_a_missing_shipped_parameter_file_is_named(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "jackal.yaml").write_text((PARAMS / "robots" / "jackal.yaml").read_text())
    (tmp_path / "segmentation.yaml").write_text("")
    with pytest.raises(GanavError, match=r"costmap\.yaml of costmap_node not found"):
        stack_nodes(params_dir=tmp_path)


def test_launch_arguments_are_parsed_like_the_command_line(tmp_path):
    a, b = tmp_path / "a b.yaml", tmp_path / "c.yaml"
    for path in (a, b):
        path.write_text("")
    from_strings = nodes_from_launch_arguments({"robot": "husky", "sim": "trail", "seed": "5",
                                                "use_sim_time": "False", "params_file": f" {a} ,{b},"})
    assert from_strings == stack_nodes(robot="husky", sim="trail", seed=5, use_sim_time=False, params_files=[a, b])
    assert nodes_from_launch_arguments({}) == stack_nodes()


@pytest.mark.parametrize("value", ["husky", "", "1000", "true", "a b", "it's", "x,y", "/p/robot.yaml", 3, 0.25,
                                   True, False, [240, 320], ["a", "1"], []])
def test_parameter_literals_read_back_as_the_same_value(value):
    assert yaml.safe_load(ros_literal(value)) == value
    assert type(yaml.safe_load(ros_literal(value))) is type(value)


def test_command_is_the_module_with_its_ros_arguments():
    node = by_name(stack_nodes(robot="husky", namespace="robot1", sim="walkway", seed=2))["sim_node"]
    assert node.command() == [sys.executable, "-u", "-m", "ganav_ros.sim_node", "--ros-args",
                              "-r", "__node:=sim_node", "-r", "__ns:=/robot1", "-p", "robot:=husky",
                              "-p", "scenario:=walkway", "-p", "seed:=2", "-p", "use_sim_time:=true"]
    assert shlex.split(node.command_line()) == node.command()


def test_stack_spec_is_stack_nodes_for_the_demo_and_benchmarks(tmp_path):
    extra = tmp_path / "x.yaml"
    extra.write_text("")
    overrides = {"sim_node": {"compressed": True}, "segmentation_node": {"input_size": [240, 320]}}
    assert launcher.stack_spec("husky", "walkway", 3, [extra], overrides) == stack_nodes(
        robot="husky", sim="walkway", seed=3, params_files=[extra], overrides=overrides)
    assert launcher.stack_spec("jackal", None, namespace="r1", use_sim_time=True) == stack_nodes(
        namespace="r1", use_sim_time=True)


# -- `ganav-ros launch`: the command line and the DDS environment -----------------------------------
def _dry_run(capsys, args):
    capsys.readouterr()
    code = main(["launch", *args, "--dry-run"])
    return code, capsys.readouterr()


def test_cli_flags_reach_stack_nodes(capsys, tmp_path):
    extra = tmp_path / "x.yaml"
    extra.write_text("")
    code, out = _dry_run(capsys, ["--robot", "husky", "--namespace", "robot1", "--sim", "dirt_road", "--seed", "9",
                                  "--no-sim-time", "--params", str(extra)])
    assert code == 0
    commands = [line for line in out.out.splitlines() if not line.startswith("[launch]")]
    expected = stack_nodes(robot="husky", namespace="robot1", sim="dirt_road", seed=9, use_sim_time=False,
                           params_files=[extra])
    assert commands == [n.command_line() for n in expected]


def test_cli_bad_robot_is_one_line_and_status_2(capsys):
    code, out = _dry_run(capsys, ["--robot", "rover"])
    assert code == 2
    assert out.err.strip().splitlines() == [out.err.strip()] and "unknown robot 'rover'" in out.err


class _RecordingStack:
    made: ClassVar[list] = []

    def __init__(self, specs, echo=print, domain_id=None, env=None, dds=None):
        self.specs, self.env, self.dds, self.echo = specs, env, dds, echo
        _RecordingStack.made.append(self)

    def start(self):
        self.echo(f"[launch] {self.dds.describe()}")

    def run(self, until=None, timeout=None):
        return None, 0

    def stop(self):
        pass


def _set_dds(monkeypatch, values: dict[str, str | None]) -> None:
    for name in DDS_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    for name, value in values.items():
        if value is not None:
            monkeypatch.setenv(name, value)


def test_launch_keeps_the_users_dds_settings(monkeypatch):
    # Only environment values are checked here: no process is started and no DDS participant created.
    user = {"ROS_DOMAIN_ID": "184", "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "ROS_STATIC_PEERS": "127.0.0.1",
            "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "FASTRTPS_DEFAULT_PROFILES_FILE": "/opt/robot/dds.xml"}
    _set_dds(monkeypatch, user)
    monkeypatch.setattr(launcher, "Stack", _RecordingStack)
    _RecordingStack.made.clear()
    lines = []
    assert launcher.launch("husky", None, 1, [], echo=lines.append) == 0
    (stack,) = _RecordingStack.made
    assert {k: stack.env.get(k) for k in user} == user
    assert [line for line in lines if "DDS:" in line] == [f"[launch] {stack.dds.describe()}"]
    assert "chosen here" not in lines[0] and "OFF" in lines[0]


def test_launch_picks_localhost_and_the_shipped_profile_only_where_unset(monkeypatch):
    _set_dds(monkeypatch, {"ROS_DOMAIN_ID": "185"})
    monkeypatch.setattr(launcher, "Stack", _RecordingStack)
    _RecordingStack.made.clear()
    lines = []
    assert launcher.launch(echo=lines.append) == 0
    (stack,) = _RecordingStack.made
    assert stack.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert stack.env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(large_frames_profile())
    assert stack.env["ROS_DOMAIN_ID"] == "185" and "RMW_IMPLEMENTATION" not in stack.env
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") is None  # this process is left alone
    assert sum("DDS:" in line for line in lines) == 1 and "chosen here" in lines[0]


class _Script:
    """A stand-in node: any object with `name` and `command()` runs in a Stack."""

    def __init__(self, name: str, code: str) -> None:
        self.name, self.code = name, code

    def command(self):
        return [sys.executable, "-u", "-c", self.code]


def test_stack_runs_processes_with_its_environment_and_reports_the_first_to_die(monkeypatch):
    _set_dds(monkeypatch, {"ROS_DOMAIN_ID": "186", "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"})
    env = {**os.environ, "GANAV_TEST_MARK": "seen"}
    lines = []
    stack = launcher.Stack([
        _Script("talker", "import os, time; print(os.environ['GANAV_TEST_MARK'], "
                          "os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']); time.sleep(30)"),
        _Script("quitter", "import time; time.sleep(0.5); print('bye'); raise SystemExit(3)"),
    ], echo=lines.append, env=env)
    stack.start()
    try:
        dead, code = stack.run(timeout=20)
    finally:
        stack.stop(grace=5)
    assert (dead, code) == ("quitter", 3)
    assert stack.tails["quitter"] == ["bye"]
    assert stack.tails["talker"][0] == "seen OFF"  # then its KeyboardInterrupt: stopped with SIGINT
    assert stack.procs["talker"].returncode not in (None, 0)  # stopped with the stack, not finished
    assert "[talker] seen OFF" in lines


def test_stack_without_an_environment_pins_dds_to_this_host(monkeypatch):
    _set_dds(monkeypatch, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "ROS_DOMAIN_ID": "3"})
    stack = launcher.Stack([], echo=lambda line: None, domain_id=187)
    assert stack.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and stack.env["ROS_DOMAIN_ID"] == "187"
    # in this process too: the demo's and the benchmarks' own probes join the same domain
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and os.environ["ROS_DOMAIN_ID"] == "187"
    assert Path(stack.env["FASTRTPS_DEFAULT_PROFILES_FILE"]) == large_frames_profile()


_LAUNCH_WITH_A_SLEEPER = """
import sys
from ganav_ros import launcher

class Sleeper:
    name = "sleeper"
    def command(self):
        return [sys.executable, "-u", "-c", "import os, time; print('up', os.getpid()); time.sleep(60)"]

launcher.stack_nodes = lambda **kwargs: [Sleeper()]
sys.exit(launcher.launch())
"""


def test_sigterm_stops_the_nodes_like_ctrl_c(tmp_path):
    import signal
    import subprocess
    import time

    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-c", _LAUNCH_WITH_A_SLEEPER], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if "[sleeper] up" in line:
                break
        node_pid = int(lines[-1].split()[-1])
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, "".join(lines) + out
    assert "sleeper stopped" in out
    deadline = time.monotonic() + 5
    while Path(f"/proc/{node_pid}").exists() and time.monotonic() < deadline:  # gone, not orphaned
        time.sleep(0.05)
    assert not Path(f"/proc/{node_pid}").exists()
