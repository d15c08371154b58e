"""`ganav-ros launch`: the stack as one process per node, on localhost-only DDS.

Forwards parameter files, prints each node's output prefixed with its name, and shuts every node
down cleanly on Ctrl-C or as soon as one dies (its last lines shown).
"""
from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ganav_core.errors import GanavError
from ganav_core.paths import params_dir

from .dds import localhost_dds


@dataclass
class NodeSpec:
    name: str  # also the module ganav_ros.<name>
    params_files: list[Path] = field(default_factory=list)
    params: dict = field(default_factory=dict)

    def command(self) -> list[str]:
        cmd = [sys.executable, "-u", "-m", f"ganav_ros.{self.name}", "--ros-args"]
        for path in self.params_files:
            cmd += ["--params-file", str(path)]
        for key, value in self.params.items():
            cmd += ["-p", f"{key}:={_ros_literal(value)}"]
        return cmd


def _ros_literal(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_literal(v) for v in value) + "]"
    if value == "":
        return "''"
    return str(value)


def stack_spec(robot: str = "jackal", sim: str | None = None, seed: int = 1, extra_files: list[Path] | None = None,
               overrides: dict[str, dict] | None = None) -> list[NodeSpec]:
    """segmentation, costmap and planner nodes (+ sim_node), each with params/<node>.yaml if present."""
    names = ["segmentation_node", "costmap_node", "planner_node"] + (["sim_node"] if sim else [])
    specs = []
    for name in names:
        files = [p for p in [params_dir() / f"{name.removesuffix('_node')}.yaml"] if p.is_file()]
        files += list(extra_files or [])
        params: dict = {}
        if name in ("planner_node", "sim_node"):
            params["robot"] = robot
        elif name == "costmap_node":
            params["costmap.robot"] = robot
        if sim:
            params["use_sim_time"] = True
        if name == "sim_node":
            params.update(scenario=sim, seed=seed)
        params.update((overrides or {}).get(name, {}))
        specs.append(NodeSpec(name, files, params))
    for path in extra_files or []:
        if not Path(path).is_file():
            raise GanavError(f"--params {path}: file not found")
    return specs


class Stack:
    """Start, watch and stop node processes."""

    def __init__(self, specs: list[NodeSpec], echo=print, domain_id: int | None = None) -> None:
        self.specs = specs
        self.echo = echo
        self.env = dict(os.environ)
        localhost_dds(domain_id)
        self.env.update({k: os.environ[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID",
                                                     "RMW_IMPLEMENTATION")})
        self.env["PYTHONUNBUFFERED"] = "1"
        self.procs: dict[str, subprocess.Popen] = {}
        self.tails: dict[str, list[str]] = {}
        self._selector = selectors.DefaultSelector()

    def start(self) -> None:
        for spec in self.specs:
            proc = subprocess.Popen(spec.command(), env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, bufsize=1, start_new_session=True)
            self.procs[spec.name] = proc
            self.tails[spec.name] = []
            self._selector.register(proc.stdout, selectors.EVENT_READ, spec.name)
            self.echo(f"[launch] started {spec.name} (pid {proc.pid})")

    def _forward(self, timeout: float) -> int:
        """Echo the lines that are ready; returns how many streams had something."""
        ready = self._selector.select(timeout) if self._selector.get_map() else []
        for key, _ in ready:
            line = key.fileobj.readline()
            if line:
                name = key.data
                self.tails[name] = (self.tails[name] + [line.rstrip()])[-20:]
                self.echo(f"[{name}] {line.rstrip()}")
            else:  # end of file: the process closed its output
                self._selector.unregister(key.fileobj)
        return len(ready)

    def _drain(self) -> None:
        while self._forward(0.05):
            pass

    def poll(self, timeout: float = 0.2) -> str | None:
        """Forward output; returns the name of a node that exited, if any."""
        self._forward(timeout)
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return name
        return None

    def run(self, until=None, timeout: float | None = None) -> tuple[str | None, int]:
        """Watch until a node dies, `until()` is true or `timeout` passes. Returns (dead node, its code)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            dead = self.poll()
            if dead is not None:
                self._drain()  # its last words
                code = self.procs[dead].returncode
                self.echo(f"[launch] {dead} exited with status {code}; stopping the stack")
                return dead, code
            if until is not None and until():
                return None, 0
            if deadline is not None and time.monotonic() > deadline:
                return None, 0

    def stop(self, grace: float = 10.0) -> None:
        for name, proc in self.procs.items():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + grace
        for name, proc in self.procs.items():
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                self.echo(f"[launch] {name} did not stop in {grace:.0f} s: killed")
        self._drain()
        for name, proc in self.procs.items():
            self.echo(f"[launch] {name} stopped (status {proc.returncode})")


def launch(robot: str, sim: str | None, seed: int, params_files: list[str], echo=print) -> int:
    stack = Stack(stack_spec(robot, sim, seed, [Path(p) for p in params_files]), echo)
    stack.start()
    try:
        dead, code = stack.run()
    except KeyboardInterrupt:
        echo("[launch] Ctrl-C: stopping the stack")
        dead, code = None, 0
    finally:
        stack.stop()
    if dead is not None:
        echo(f"[launch] {dead} failed; its last output:")
        for line in stack.tails[dead][-10:]:
            echo(f"    {line}")
        return code or 1
    return 0
