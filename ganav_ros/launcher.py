"""`ganav-ros launch`: the stack as one process per node (or the core nodes composed in one), described
by `ganav_ros.stack`.

The same nodes, parameter files and parameters as `ros2 launch ganav_ros ganav.launch.py`. DDS is
the user's (`ganav_ros.dds.user_environment`: nothing they set is changed; LOCALHOST only where
the discovery range is unset, the shipped large-frames profile unless they set one), shown in one
line. Prints each node's output prefixed with its name, and shuts every node down cleanly on
Ctrl-C or as soon as one dies (its last lines shown).
"""
from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .dds import DdsSettings, pin_to_localhost, user_environment
from .stack import ComposedDescription, NodeDescription, compose, stack_nodes
from .tool_node import interrupt_on


def stack_spec(robot: str = "jackal", sim: str | None = None, seed: int = 1,
               extra_files: Iterable[str | Path] | None = None,
               overrides: Mapping[str, Mapping[str, Any]] | None = None, namespace: str = "",
               use_sim_time: bool | None = None) -> list[NodeDescription]:
    """`ganav_ros.stack.stack_nodes` over the shipped params/ (the demo's and the benchmarks' entry)."""
    return stack_nodes(robot=robot, namespace=namespace, sim=sim or "", seed=seed, use_sim_time=use_sim_time,
                       params_files=list(extra_files or []), overrides=overrides)


class Stack:
    """Start, watch and stop node processes."""

    def __init__(self, specs: list[NodeDescription | ComposedDescription], echo=print, domain_id: int | None = None,
                 env: Mapping[str, str] | None = None, dds: DdsSettings | None = None,
                 cwd: str | Path | None = None) -> None:
        """`env`: the nodes' environment, as prepared by the caller (`launch`: the user's DDS), and
        `dds` its settings, shown once on start. Without `env` (the demo, the benchmarks, which show
        their own settings) DDS is pinned to this host in `domain_id` (else the domain already set,
        else the demo's), in this process too, so the caller's own probes meet the nodes."""
        self.specs = specs
        self.echo = echo
        self._announce = dds
        if env is None:
            dds = pin_to_localhost(domain_id)
            env = os.environ
        self.dds = dds
        self.env = {**env, "PYTHONUNBUFFERED": "1"}
        self.cwd = cwd  # where the nodes run (`python -m` imports from it first); None: here
        self.procs: dict[str, subprocess.Popen] = {}
        self.tails: dict[str, list[str]] = {}
        self._selector = selectors.DefaultSelector()

    def start(self) -> None:
        if self._announce is not None:
            self.echo(f"[launch] {self._announce.describe()}")
        for spec in self.specs:
            proc = subprocess.Popen(spec.command(), env=self.env, cwd=self.cwd, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, bufsize=1, start_new_session=True)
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
        for proc in self.procs.values():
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


def launch(robot: str = "jackal", sim: str | None = None, seed: int = 1, params_files: Iterable[str] = (),
           echo=print, namespace: str = "", use_sim_time: bool | None = None, dry_run: bool = False,
           composed: bool = False) -> int:
    """`ganav-ros launch`: start the stack and watch it until Ctrl-C or a node dies.
    `composed`: the core nodes in one process (`ganav_ros.composed`).
    `dry_run`: print the DDS settings and each node's command, start nothing."""
    specs = stack_nodes(robot=robot, namespace=namespace, sim=sim or "", seed=seed, use_sim_time=use_sim_time,
                        params_files=params_files)
    with tempfile.TemporaryDirectory(prefix="ganav_launch_") as folder:  # the composed stack's node parameters
        return _run(compose(specs, folder) if composed else specs, echo, dry_run)


def _run(specs: list[NodeDescription | ComposedDescription], echo, dry_run: bool) -> int:
    add, settings = user_environment(os.environ, default_profile=True)
    if dry_run:
        echo(f"[launch] {settings.describe()}")
        for spec in specs:
            echo(spec.command_line())
            if isinstance(spec, ComposedDescription):  # the file goes when this command ends: show what it holds
                echo(f"[launch] {spec.node_params_file.name}: {json.dumps(spec.node_params())}")
        return 0
    stack = Stack(specs, echo, env={**os.environ, **add}, dds=settings)
    # SIGTERM (systemd, docker stop) stops the nodes like Ctrl-C: they run in sessions of their own,
    # so they would outlive a launcher that simply died.
    restore = interrupt_on(signal.SIGTERM)
    try:
        stack.start()
        dead, code = stack.run()
    except KeyboardInterrupt:
        echo("[launch] stopping the stack")
        dead, code = None, 0
    finally:
        stack.stop()
        restore()
    if dead is not None and code != 0:
        echo(f"[launch] {dead} failed; its last output:")
        for line in stack.tails[dead][-10:]:
            echo(f"    {line}")
        return code if code > 0 else 1
    return 0
