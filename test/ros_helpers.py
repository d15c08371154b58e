"""DDS test helpers: nodes as subprocesses on a test-unique localhost domain, an in-process peer node."""
from __future__ import annotations

import contextlib
import itertools
import os
import signal
import subprocess
import sys
import threading
import time

from ganav_ros.dds import DEFAULT_RMW, apply, pinned_environment
from ganav_ros.tool_node import BackgroundSpin

_counter = itertools.count()


def unique_domain() -> int:
    """A ROS_DOMAIN_ID no other test process on this host is using at the same moment (1..100)."""
    return 1 + (os.getpid() * 7 + next(_counter) * 13) % 100


def pinned(domain: int) -> dict[str, str]:
    """The variables that put a test's nodes on localhost discovery in `domain` (ganav_ros.dds's rule)."""
    return pinned_environment(os.environ, domain, default_profile=False)[0]


def ros_env(domain: int) -> dict[str, str]:
    """The environment of a node subprocess: pinned to `domain`, on Fast DDS (which the profile configures)."""
    return {**os.environ, **pinned(domain), "RMW_IMPLEMENTATION": DEFAULT_RMW, "PYTHONUNBUFFERED": "1"}


def pin_domain(monkeypatch, domain: int) -> None:
    """Pin this test process (and the nodes it starts in-process) to `domain` for one test."""
    for key, value in pinned(domain).items():
        monkeypatch.setenv(key, value)


@contextlib.contextmanager
def node_process(module: str, params: dict, domain: int, args: list[str] | None = None):
    """Run `python -m module --ros-args -p k:=v ...`; yields the Popen; always terminated at the end."""
    cmd = [sys.executable, "-m", module, *(args or []), "--ros-args"]
    for key, value in params.items():
        if isinstance(value, bool):
            value = str(value).lower()
        elif isinstance(value, (list, tuple)):
            value = "[" + ",".join(str(v) for v in value) + "]"
        elif value == "":
            value = "''"  # a YAML empty string; `name:=` alone does not parse
        cmd += ["-p", f"{key}:={value}"]
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            stop_process(proc)


class Peer:
    """An rclpy node in its own context on `domain`, spun in a background thread."""

    def __init__(self, domain: int, name: str = "test_peer") -> None:
        apply(pinned(domain))
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = BackgroundSpin(self.executor)

    def close(self) -> None:
        import rclpy

        self._spinner.stop()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def __enter__(self) -> Peer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class OutputReader:
    """A process's output lines, read in a background thread: a blocking readline on a node that went
    quiet would hang the test, and an unread pipe would fill up and stall the node."""

    def __init__(self, proc, ready_marker: str = "ready: ") -> None:
        self.lines: list[str] = []  # as printed, newline included
        self.ready = threading.Event()  # the ready line came, or the output ended
        self._marker = ready_marker
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc) -> None:
        for line in proc.stdout:
            self.lines.append(line)
            if self._marker in line:
                self.ready.set()
        self.ready.set()  # exited: nothing more will come

    def matching(self, text: str) -> list[str]:
        return [line for line in list(self.lines) if text in line]

    def count(self, text: str) -> int:
        return len(self.matching(text))

    def join(self, timeout: float = 5.0) -> None:
        self._thread.join(timeout=timeout)

    def __str__(self) -> str:
        return "".join(self.lines)


def wait_for_line(proc, marker: str, timeout: float = 60.0) -> str:
    """Read the process's output until a line containing `marker`; fail with what it printed."""
    return lines_until(proc, marker, timeout)[-1]


def lines_until(proc, marker: str, timeout: float = 60.0) -> list[str]:
    """Every line the process printed up to and including the first containing `marker`."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if marker in line:
            return lines
    raise AssertionError(f"no line with {marker!r}:\n" + "".join(lines))


def interrupt(proc, grace: float = 10.0) -> None:
    """SIGINT (as Ctrl-C), then kill after `grace` seconds."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def stop_process(proc) -> str:
    """SIGINT, then kill after 10 s; returns the rest of its output."""
    interrupt(proc)
    return proc.stdout.read() if proc.stdout else ""


def wait_for(predicate, timeout: float, interval: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())
