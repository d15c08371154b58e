"""launch/ganav.launch.py, run under stand-in `launch`, `launch_ros` and `ament_index_python` modules
from the share folder setup.py installs: it starts the same nodes as `ganav-ros launch`, and each
node, started as the launch file would start it, takes every parameter it is given."""
from __future__ import annotations

import importlib.util
import os
import runpy
import shlex
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest
import yaml
from ros_helpers import OutputReader, interrupt

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / "launch" / "ganav.launch.py"
READY_TIMEOUT = 120.0  # s; the segmentation node loads its checkpoint, on 2 shared cores


# -- what setup.py installs -------------------------------------------------------------------
def setup_arguments(monkeypatch) -> dict:
    """The keyword arguments setup.py gives setuptools.setup (run from the checkout, as pip does)."""
    import setuptools

    captured: dict = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    return captured


def console_scripts(monkeypatch) -> dict[str, str]:
    """{script: module} of setup.py's console_scripts."""
    scripts = {}
    for entry in setup_arguments(monkeypatch)["entry_points"]["console_scripts"]:
        name, target = (part.strip() for part in entry.split("="))
        module, function = target.split(":")
        assert function == "main", entry
        scripts[name] = module
    return scripts


def install_share(monkeypatch, prefix: Path) -> Path:
    """Copy setup.py's data_files under `prefix`, as an install does; returns share/ganav_ros."""
    for destination, files in setup_arguments(monkeypatch)["data_files"]:
        (prefix / destination).mkdir(parents=True, exist_ok=True)
        for name in files:
            shutil.copy(ROOT / name, prefix / destination / Path(name).name)
    return prefix / "share" / "ganav_ros"


# -- stand-in launch modules: record what the launch file builds -------------------------------
class _Recorded:
    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _Context:
    def __init__(self, launch_configurations: dict[str, str]) -> None:
        self.launch_configurations = launch_configurations


def _install_fake_launch(monkeypatch, share: Path) -> None:
    class LaunchConfiguration:
        def __init__(self, name: str) -> None:
            self.name = name

        def perform(self, context) -> str:
            return context.launch_configurations[self.name]

    def get_package_share_directory(package: str) -> str:
        assert package == "ganav_ros"
        return str(share)

    modules = {
        "launch": {"LaunchDescription": type("LaunchDescription", (_Recorded,), {})},
        "launch.actions": {"DeclareLaunchArgument": type("DeclareLaunchArgument", (_Recorded,), {}),
                           "OpaqueFunction": type("OpaqueFunction", (_Recorded,), {})},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (_Recorded,), {})},
        "ament_index_python": {},
        "ament_index_python.packages": {"get_package_share_directory": get_package_share_directory},
    }
    for name, attributes in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        monkeypatch.setitem(sys.modules, name, module)
    for name in modules:
        if "." in name:
            parent, child = name.rsplit(".", 1)
            setattr(sys.modules[parent], child, sys.modules[name])


def run_launch_file(monkeypatch, share: Path, arguments: dict[str, str]) -> list[dict]:
    """generate_launch_description(), then its OpaqueFunction with `arguments` (name:=value);
    returns the keyword arguments of each Node action."""
    _install_fake_launch(monkeypatch, share)
    monkeypatch.delenv("GANAV_PARAMS", raising=False)
    spec = importlib.util.spec_from_file_location("ganav_launch_under_test", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    entities = list(description.args[0])
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    assert set(arguments) <= set(declared), f"undeclared launch arguments {set(arguments) - set(declared)}"
    opaque = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    assert len(opaque) == 1
    actions = opaque[0].kwargs["function"](_Context({**declared, **arguments}))
    assert all(type(a).__name__ == "Node" for a in actions)
    return [a.kwargs for a in actions]


# -- the same node in both forms: {name, module, namespace, files, params} ------------------------
def from_launch_node(node: dict, scripts: dict[str, str]) -> dict:
    files = [p for p in node["parameters"] if isinstance(p, str)]
    params: dict = {}
    for entry in node["parameters"]:
        if isinstance(entry, dict):
            params.update(entry)
    return {"name": node["name"], "module": scripts[node["executable"]], "namespace": node["namespace"] or "",
            "files": files, "params": params}


def from_command_line(line: str) -> dict:
    """A `ganav-ros launch` command line: python -u -m MODULE --ros-args ..."""
    words = shlex.split(line)
    assert words[1:3] == ["-u", "-m"] and words[4] == "--ros-args", line
    out = {"name": None, "module": words[3], "namespace": "", "files": [], "params": {}}
    rest = iter(words[5:])
    for flag in rest:
        value = next(rest)
        if flag == "-r" and value.startswith("__node:="):
            out["name"] = value.split(":=", 1)[1]
        elif flag == "-r" and value.startswith("__ns:="):
            out["namespace"] = value.split(":=", 1)[1]
        elif flag == "--params-file":
            out["files"].append(value)
        elif flag == "-p":
            key, text = value.split(":=", 1)
            out["params"][key] = yaml.safe_load(text)
        else:
            raise AssertionError(f"unexpected {flag} {value} in {line}")
    return out


def cli_nodes(capsys, monkeypatch, share: Path, cli_args: list[str]) -> list[dict]:
    from ganav_ros.cli import main

    monkeypatch.setenv("GANAV_PARAMS", str(share / "params"))  # the same installed files
    capsys.readouterr()
    assert main(["launch", *cli_args, "--dry-run"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line and not line.startswith("[launch]")]
    return [from_command_line(line) for line in lines]


CASES = [  # (launch arguments, the same for `ganav-ros launch`)
    ({"robot": "husky", "namespace": "robot1"}, ["--robot", "husky", "--namespace", "robot1"]),
    ({"sim": "trail", "seed": "3", "params_file": "{a}, {b}"},
     ["--sim", "trail", "--seed", "3", "--params", "{a}", "{b}"]),
    ({"robot": "husky", "sim": "walkway", "use_sim_time": "false", "namespace": "/fleet/robot2/"},
     ["--robot", "husky", "--sim", "walkway", "--no-sim-time", "--namespace", "/fleet/robot2/"]),
    ({"use_sim_time": "true"}, ["--use-sim-time"]),
]


@pytest.mark.parametrize("arguments, cli_args", CASES)
def test_launch_file_starts_the_same_nodes_as_ganav_ros_launch(arguments, cli_args, tmp_path, monkeypatch, capsys):
    share = install_share(monkeypatch, tmp_path / "install")
    extra = [tmp_path / "a.yaml", tmp_path / "b.yaml"]
    for path in extra:
        path.write_text("/**:\n  ros__parameters:\n    diagnostics_rate: 2.0\n")
    fill = {"a": str(extra[0]), "b": str(extra[1])}
    arguments = {k: v.format(**fill) for k, v in arguments.items()}
    cli_args = [a.format(**fill) for a in cli_args]
    scripts = console_scripts(monkeypatch)
    launched = run_launch_file(monkeypatch, share, arguments)
    for node in launched:
        assert node["package"] == "ganav_ros" and node["output"] == "screen"
        assert node["executable"] in scripts and scripts[node["executable"]] == f"ganav_ros.{node['name']}"
        assert node["additional_env"] == {"GANAV_PARAMS": str(share / "params")}
    assert [from_launch_node(n, scripts) for n in launched] == cli_nodes(capsys, monkeypatch, share, cli_args)


def test_launch_file_gives_the_nodes_the_shipped_profile_only_where_dds_is_unset_and_local(tmp_path, monkeypatch):
    share = install_share(monkeypatch, tmp_path / "install")
    profile = share / "params" / "dds" / "fastdds_large_frames.xml"
    assert profile.is_file()
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    for node in run_launch_file(monkeypatch, share, {}):
        assert node["additional_env"] == {"GANAV_PARAMS": str(share / "params"), "ROS_AUTOMATIC_DISCOVERY_RANGE":
                                          "LOCALHOST", "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)}
    # (A SUBNET range keeps Fast DDS's defaults: test_dds_environment checks that rule as a function.)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/opt/robot/dds.xml")
    for node in run_launch_file(monkeypatch, share, {}):
        assert node["additional_env"] == {"GANAV_PARAMS": str(share / "params")}  # the user's own profile stays


def test_launch_file_arguments_reach_each_node_under_its_own_parameter_name(tmp_path, monkeypatch):
    share = install_share(monkeypatch, tmp_path / "install")
    scripts = console_scripts(monkeypatch)
    extra = tmp_path / "mine.yaml"
    extra.write_text("/**:\n  ros__parameters: {}\n")
    nodes = {n["name"]: from_launch_node(n, scripts) for n in run_launch_file(
        monkeypatch, share, {"robot": "husky", "namespace": "robot1", "sim": "dirt_road", "seed": "4",
                             "params_file": str(extra)})}
    params = share / "params"
    assert nodes == {
        "segmentation_node": {"name": "segmentation_node", "module": "ganav_ros.segmentation_node",
                              "namespace": "/robot1", "files": [str(params / "segmentation.yaml"), str(extra)],
                              "params": {"use_sim_time": True}},
        "costmap_node": {"name": "costmap_node", "module": "ganav_ros.costmap_node", "namespace": "/robot1",
                         "files": [str(params / "costmap.yaml"), str(extra)],
                         "params": {"costmap.robot": "husky", "use_sim_time": True}},
        "planner_node": {"name": "planner_node", "module": "ganav_ros.planner_node", "namespace": "/robot1",
                         "files": [str(params / "planner.yaml"), str(extra)],
                         "params": {"robot": "husky", "use_sim_time": True}},
        "sim_node": {"name": "sim_node", "module": "ganav_ros.sim_node", "namespace": "/robot1",
                     "files": [str(extra)],
                     "params": {"robot": "husky", "scenario": "dirt_road", "seed": 4, "use_sim_time": True}},
    }


def test_composed_true_starts_one_ganav_stack_as_ganav_ros_launch_composed_does(tmp_path, monkeypatch, capsys):
    share = install_share(monkeypatch, tmp_path / "install")
    scripts = console_scripts(monkeypatch)
    assert scripts["ganav_stack"] == "ganav_ros.composed"
    launched = run_launch_file(monkeypatch, share, {"robot": "husky", "namespace": "robot1", "sim": "trail",
                                                    "composed": "true"})
    assert [n["executable"] for n in launched] == ["ganav_stack", "sim_node"]
    stack = launched[0]
    assert "name" not in stack  # a name would rename all three nodes in the process
    assert stack["namespace"] == "/robot1" and stack["arguments"][0] == "--node-params"
    node_params = yaml.safe_load(Path(stack["arguments"][1]).read_text())
    params = share / "params"
    assert stack["parameters"] == [str(params / f) for f in ("segmentation.yaml", "costmap.yaml", "planner.yaml")]
    assert node_params == {"segmentation_node": {"use_sim_time": True},
                           "costmap_node": {"costmap.robot": "husky", "use_sim_time": True},
                           "planner_node": {"robot": "husky", "use_sim_time": True}}
    from ganav_ros.cli import main

    monkeypatch.setenv("GANAV_PARAMS", str(params))
    capsys.readouterr()
    assert main(["launch", "--robot", "husky", "--namespace", "robot1", "--sim", "trail", "--composed",
                 "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    words = shlex.split(next(line for line in out if "ganav_ros.composed" in line))
    assert words[words.index("--ros-args"):] == ["--ros-args", "-r", "__ns:=/robot1",
                                                 *(x for f in stack["parameters"] for x in ("--params-file", f))]
    shown = next(line for line in out if line.startswith("[launch] ganav_stack_node_params.yaml: "))
    assert yaml.safe_load(shown.split(": ", 1)[1]) == node_params


def test_launch_file_stops_with_one_line_on_a_bad_argument(tmp_path, monkeypatch):
    from ganav_core.errors import GanavError

    share = install_share(monkeypatch, tmp_path / "install")
    for arguments, named in [({"robot": "rover"}, "rover"), ({"sim": "beach"}, "beach"),
                             ({"params_file": str(tmp_path / "gone.yaml")}, "gone.yaml"),
                             ({"use_sim_time": "maybe"}, "use_sim_time"), ({"seed": "x"}, "seed")]:
        with pytest.raises(GanavError) as error:
            run_launch_file(monkeypatch, share, arguments)
        assert named in str(error.value) and "\n" not in str(error.value)


def test_setup_installs_every_parameter_file_and_dds_profile(tmp_path, monkeypatch):
    share = install_share(monkeypatch, tmp_path / "install")
    shipped = sorted(p.relative_to(ROOT / "params") for p in (ROOT / "params").rglob("*")
                     if p.suffix in (".yaml", ".xml"))
    assert Path("dds/fastdds_large_frames.xml") in shipped
    installed = sorted(p.relative_to(share / "params") for p in (share / "params").rglob("*") if p.is_file())
    assert installed == shipped
    assert (share / "launch" / "ganav.launch.py").is_file()


# -- each node, started as the launch file would start it ------------------------------------------
def ros_literal(value) -> str:
    """A `-p` value as YAML flow text (written independently of ganav_ros.stack)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    return text[:-3].strip() if text.endswith("...") else text


def launch_command(node: dict, scripts: dict[str, str]) -> list[str]:
    """What launch_ros runs for a Node action: the executable with its name, namespace, files, parameters."""
    cmd = [sys.executable, "-u", "-m", scripts[node["executable"]], "--ros-args", "-r", f"__node:={node['name']}"]
    if node["namespace"]:
        cmd += ["-r", f"__ns:={node['namespace']}"]
    for entry in node["parameters"]:
        if isinstance(entry, str):
            cmd += ["--params-file", entry]
        else:
            for key, value in entry.items():
                cmd += ["-p", f"{key}:={ros_literal(value)}"]
    return cmd


class _Started:
    """A node process whose output is read in the background until its `ready:` line."""

    def __init__(self, label: str, cmd: list[str], env: dict[str, str]) -> None:
        self.label = label
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self._output = OutputReader(self.proc)
        self.ready = self._output.ready

    @property
    def lines(self) -> list[str]:
        return [line.rstrip("\n") for line in list(self._output.lines)]

    def ready_line(self) -> str | None:
        return next((line for line in self.lines if "ready: " in line), None)

    def stop(self) -> None:
        interrupt(self.proc)
        self._output.join()

    def output(self) -> str:
        return f"{self.label} (exit {self.proc.poll()}):\n" + "\n".join(self.lines)


def test_every_launched_node_takes_its_parameters_and_reports_the_robot(tmp_path, monkeypatch):
    share = install_share(monkeypatch, tmp_path / "install")
    scripts = console_scripts(monkeypatch)
    nodes = run_launch_file(monkeypatch, share, {"robot": "husky", "namespace": "robot1", "sim": "walkway"})
    assert [n["name"] for n in nodes] == ["segmentation_node", "costmap_node", "planner_node", "sim_node"]
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1",
           "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"]}  # conftest: the test run's own domain
    runs = [_Started(n["name"], launch_command(n, scripts), {**env, **n["additional_env"]}) for n in nodes]
    # A control: the robot handed to costmap_node as `robot` (the old launch file's mistake) must be caught.
    costmap = next(n for n in nodes if n["name"] == "costmap_node")
    mistaken = {**costmap, "parameters": [*costmap["parameters"][:-1], {"robot": "husky", "use_sim_time": True}]}
    runs.append(_Started("costmap_node given `robot`", launch_command(mistaken, scripts),
                         {**env, **mistaken["additional_env"]}))
    try:
        deadline = time.monotonic() + READY_TIMEOUT
        for run in runs:
            run.ready.wait(max(0.0, deadline - time.monotonic()))
    finally:
        for run in runs:
            run.stop()
    *launched, control = runs
    for run in launched:
        ready = run.ready_line()
        assert ready is not None, run.output()
        assert not [line for line in run.lines if "unknown parameter" in line], run.output()
        if run.label != "segmentation_node":  # the one node that does not depend on the robot
            assert "husky" in ready, run.output()
        assert f"[robot1.{run.label}]" in ready, run.output()  # its logger: the node in the namespace
    assert control.ready_line() is not None, control.output()
    assert any("unknown parameter 'robot'" in line for line in control.lines), control.output()
    assert "husky" not in control.ready_line(), control.output()
