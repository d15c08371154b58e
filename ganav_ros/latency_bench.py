"""`python -m ganav_ros.latency_bench`: the stack's latency and frame loss over real DDS, with the shipped
Fast DDS profile and without it, and bag replay speed.

The segmentation, costmap and planner nodes run as processes (as `ganav-ros launch` starts them); a
probe node plays the robot: a camera at 10 or 30 Hz (phases interleaved: 10, 30, 10, 30, ...),
CameraInfo with each frame, a LiDAR scan at 10 Hz, odometry at 50 Hz and a goal, all stamped with
the wall clock as they go out, and it listens to /ganav/groups, /ganav/costmap, /cmd_vel (the type
the planner publishes, read from the graph) and /diagnostics.

Cameras: raw rgb8 at 640 x 480 (922 kB a frame), raw rgb8 at 1280 x 720 (2.76 MB; the synthetic
camera rendered at that size, same field of view) and JPEG quality 90 at 640 x 480.

Every camera runs twice, with params/dds/fastdds_large_frames.xml and without any profile. Fast DDS
reads FASTRTPS_DEFAULT_PROFILES_FILE once per process and the sender's shared-memory segment is
what matters, so each run (the nodes and the probe) is a process of its own started with its own
environment (`--one`); all of them on localhost discovery in the benchmark's own domain.

Per camera rate:
- lost: frames published that never reached segmentation_node: the frames of a phase minus what the
  node's /diagnostics `received` counter grew by over it (the camera pauses at the end of each phase
  until the counters have been read, so no frame is in flight at the boundaries). These are the
  frames the node's own `lost` counter (gaps in publication sequence numbers) counts.
- unanswered: frames without a /ganav/groups answer (lost ones, and those the node replaced by a
  newer frame before segmenting them: it keeps only the newest, so a slow CPU drops, never queues).
- latency of a camera frame: the first /cmd_vel after the first costmap that arrived after that
  frame's group mask, minus the frame's stamp: everything a frame goes through before the robot can
  act on it (transport, decoding, segmentation, projection and fusion, the costmap's publishing
  right after the mask, the planner's command on that costmap), split into those stages by the
  nodes' own /diagnostics timings.

Replay: `ganav-ros replay --max` of the sample bag into a recorder of all its topics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ganav_core.bench.latency_figures import (
    latency_budget,
    loss_figures,
    merge_phases,
    phase_figures,
    side_by_side,
)
from ganav_core.errors import GanavError
from ganav_core.paths import params_dir

from .dds import DEMO_DOMAIN_ID, pin_to_localhost, profile_environment
from .latency_probe import CAMERAS, COSTMAP_STATUS, PLANNER_STATUS, Camera, Probe, message_templates

PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
PROFILES = ("with", "without")  # the shipped large-frames profile, or none (Fast DDS's defaults)


@dataclass(frozen=True)
class StackBenchConfig:
    """One stack measurement: the robot, the camera schedule and the segmentation node's parameters."""

    robot: str = "jackal"
    rates_hz: tuple[float, ...] = (10.0, 30.0)
    phase_s: float = 8.0  # per rate and round
    rounds: int = 2
    warmup_s: float = 4.0
    settle_s: float = 0.5  # camera off at the end of a phase, then the node's counters are read
    ready_timeout_s: float = 120.0  # for every node to answer once
    # The node's counters are read at this rate (its default is 1 Hz) so a phase ends promptly.
    diagnostics_rate_hz: float = 5.0
    segmentation: dict = field(default_factory=dict)  # segmentation_node parameters
    composed: bool = False  # the three nodes in one process (ganav_ros.composed), not one process each
    nodes_from: str = ""  # a checkout whose nodes (code and params/) to run; "" = this one's. The probe is this one's.

    def check(self) -> None:
        if not self.rates_hz or min(self.rates_hz) <= 0:
            raise GanavError("--rates must be positive")
        if self.phase_s <= 0 or self.rounds < 1 or self.warmup_s < 0:
            raise GanavError("--phase must be positive, --rounds at least 1, --warmup not negative")
        if self.nodes_from and not (Path(self.nodes_from) / "ganav_ros" / "segmentation_node.py").is_file():
            raise GanavError(f"--nodes-from {self.nodes_from}: no ganav_ros/segmentation_node.py there (give a "
                             "checkout's root, e.g. `git worktree add /tmp/base HEAD`)")

    @property
    def stats_window(self) -> int:
        """Every node's latency figures cover its last this many samples: two thirds of what a phase
        holds at the lowest rate (at most 40, at least the nodes' minimum of 10), so the figures read
        at the end of a phase are that phase's alone."""
        return max(10, min(40, int(self.phase_s * min(self.rates_hz) / 1.5)))

    def expected_s(self) -> float:
        """An upper bound of one run's length, for the parent's time-out."""
        phases = self.rounds * len(self.rates_hz) * (self.phase_s + self.settle_s + 3.0)
        return self.ready_timeout_s + self.warmup_s + phases + 60.0


def _check_node_profiles(dds_lines: dict[str, str], expected: str, processes: tuple[str, ...]) -> None:
    """Every node process's start-up DDS line names the profile this run is about."""
    want = f"profile {expected}" if expected else "profile none"
    for name in processes:
        line = dds_lines.get(name)
        if line is None:
            raise GanavError(f"latency bench: {name} did not log its DDS settings")
        if want not in line:
            raise GanavError(f"latency bench: {name} did not start with {want!r}: {line}")


def proportional_set_size_mib(pid: int) -> float | None:
    """A process's memory with shared pages split among the processes that share them (Linux PSS), so
    the figures of several processes add up; None where /proc cannot tell."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return None


def measure_stack(camera_name: str, cfg: StackBenchConfig) -> dict:
    """One stack and one camera in this process's DDS environment (profile or not), rates interleaved."""
    from .launcher import Stack
    from .stack import compose, stack_nodes

    cfg.check()
    camera = CAMERAS[camera_name]
    templates = message_templates(cfg.robot, camera)
    every_node = {"diagnostics_rate": cfg.diagnostics_rate_hz, "stats_window": cfg.stats_window}
    seg_params = {**cfg.segmentation, "compressed": camera.encoding == "jpeg", **every_node}
    overrides = {"segmentation_node": seg_params, "costmap_node": every_node, "planner_node": every_node}
    dds_lines: dict[str, str] = {}

    def echo(line: str) -> None:  # "[node] [INFO] [...] [node]: DDS: domain ..."
        if "DDS: domain" in line and line.startswith("["):
            dds_lines.setdefault(line[1:line.index("]")], line)

    profile_file = os.environ.get(PROFILE_VARIABLE, "")
    load = list(os.getloadavg())
    env, cwd, node_params = dict(os.environ), None, None
    if cfg.nodes_from:  # an earlier checkout's nodes, timed by this checkout's probe
        root = Path(cfg.nodes_from).resolve()
        node_params = root / "params"
        env.update(PYTHONPATH=os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")])),
                   GANAV_PARAMS=str(node_params))
        cwd = root  # `python -m` imports from its working directory first
    specs = stack_nodes(cfg.robot, overrides=overrides, params_dir=node_params)
    folder = tempfile.TemporaryDirectory()
    if cfg.composed:
        specs = compose(specs, folder.name)
    stack = Stack(specs, echo=echo, env=env, cwd=cwd)
    probe = Probe(templates, camera)
    stack.start()
    dead: list[str] = []
    watching = threading.Event()

    def watch() -> None:  # keep reading the nodes' output so their pipes never fill up
        while not watching.is_set():
            name = stack.poll(0.2)
            if name is not None and not dead:
                dead.append(name)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()

    def check() -> None:
        if dead:
            raise GanavError(f"latency bench: {dead[0]} exited: " + " | ".join(stack.tails[dead[0]][-3:]))

    rates = list(cfg.rates_hz)
    phases = []
    try:
        probe.publish("goal", time.time_ns())
        deadline = time.monotonic() + cfg.ready_timeout_s

        def driving() -> bool:  # a command after the first costmap: the planner has the goal and drives
            return bool(probe.costmaps and probe.commands and probe.commands[-1] > probe.costmaps[0][0])

        while not (probe.groups and driving()):  # every node is up and answering
            check()
            if time.monotonic() > deadline:
                missing = [name for name, got in (("/ganav/groups", probe.groups), ("/ganav/costmap", probe.costmaps),
                                                  ("/cmd_vel after a costmap", driving())) if not got]
                raise GanavError(f"latency bench: nothing on {', '.join(missing)} within {cfg.ready_timeout_s:.0f} s "
                                 f"(planner state {probe.planner_state or 'unknown'})")
            probe.listen_to_commands()
            probe.drive(rates[0], 0.5)
        _check_node_profiles(dds_lines, profile_file, tuple(spec.name for spec in specs))
        probe.drive(rates[0], cfg.warmup_s)

        def pause() -> dict[str, int]:
            """Camera off until the node has reported counters that include every frame sent so far."""
            end = time.time_ns()
            probe.drive(rates[0], cfg.settle_s, camera=False)
            return probe.counters_after(end + int(0.6 * cfg.settle_s * 1e9), 5.0,
                                        lambda s: probe.drive(rates[0], s, camera=False))

        before = pause()
        for _ in range(cfg.rounds):
            for rate in rates:
                first, last = probe.drive(rate, cfg.phase_s)
                after = pause()
                # the nodes' figures now cover this phase's frames alone (stats_window)
                nodes = {"segmentation": probe.latest_segmentation(), **probe.latest_node_values()}
                phases.append((rate, first, last, before, after, nodes))
                before = after
                check()
        probe.drive(rates[0], 1.5, camera=False)  # the last frames' way to /cmd_vel
        final = probe.latest_segmentation()
        memory = {name: proportional_set_size_mib(proc.pid) for name, proc in stack.procs.items()}
    finally:
        probe.close()
        watching.set()
        watcher.join()
        stack.stop()
        folder.cleanup()
    results = []
    last_nodes = {}
    for rate, first, last, before, after, nodes in phases:
        figures = phase_figures(probe.frames, probe.groups, probe.costmaps, probe.commands, first, last)
        results.append({"rate_hz": rate, **figures, **loss_figures(figures["frames"], before, after)})
        last_nodes[rate] = nodes
    by_rate = {str(rate): merge_phases([r for r in results if r["rate_hz"] == rate]) for rate in rates}
    for rate in rates:  # the nodes' own timings from the end of the rate's last phase
        nodes = last_nodes[rate]
        by_rate[str(rate)]["budget"] = latency_budget(by_rate[str(rate)], nodes["segmentation"],
                                                      nodes["costmap"], nodes["planner"])
        by_rate[str(rate)]["nodes"] = nodes
    costmap_values, planner_values = (probe.node_values.get(k, {}) for k in (COSTMAP_STATUS, PLANNER_STATUS))
    return {"robot": cfg.robot, "camera": camera_name, "encoding": camera.encoding, "width": camera.width,
            "height": camera.height, "image_bytes": len(templates["image"]),
            "profile": "with" if profile_file else "without", "profiles_file": profile_file,
            "publication_mode": os.environ.get("RMW_FASTRTPS_PUBLICATION_MODE", ""),
            "command_type": probe.command_type, "rates_hz": rates, "phase_s": cfg.phase_s, "rounds": cfg.rounds,
            "domain": os.environ.get("ROS_DOMAIN_ID"), "node_params": seg_params, "composed": cfg.composed,
            "nodes_from": cfg.nodes_from,
            "phases": results,
            "by_rate": by_rate, "segmentation_node": final, "costmap_node": costmap_values,
            "planner_node": planner_values, "planner_state": probe.planner_state, "memory_pss_mib": memory,
            "load_average": load}


def configuration_env(profile: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of one run ("with" or "without" the shipped profile: `dds.profile_environment`)."""
    return profile_environment(os.environ if base is None else base, profile == "with")


def run_configuration(camera_name: str, profile: str, cfg: StackBenchConfig, domain: int) -> dict:
    """`measure_stack` in a process of its own, its environment with or without the profile."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "stack.json"
        cmd = [sys.executable, "-m", "ganav_ros.latency_bench", "--one", camera_name, "--domain", str(domain),
               "--json", str(out), "--config", json.dumps(asdict(cfg))]
        try:
            done = subprocess.run(cmd, env=configuration_env(profile), capture_output=True, text=True,
                                  timeout=cfg.expected_s())
        except subprocess.TimeoutExpired as exc:
            raise GanavError(f"latency bench: {camera_name} {profile} profile: no result within "
                             f"{cfg.expected_s():.0f} s") from exc
        if done.returncode != 0 or not out.is_file():
            lines = (done.stderr or done.stdout).strip().splitlines()
            raise GanavError(f"latency bench: {camera_name} {profile} profile: "
                             f"{lines[-1][:300] if lines else 'exited with ' + str(done.returncode)}")
        return json.loads(out.read_text())


def measure_replay(bag: Path) -> dict:
    from .replay import installed, replay

    with tempfile.TemporaryDirectory() as tmp:
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as reader:  # every topic this install can publish (no tf2_msgs on PyPI)
            topics = sorted({c.topic for c in reader.connections if installed(c.msgtype)})
            size = sum(f.stat().st_size for f in bag.iterdir() if f.is_file())
        settle = 0.3
        report = replay(bag, max_speed=True, record=Path(tmp) / "copy", record_topics=topics, settle=settle,
                        progress=False, log=lambda *a: None)
    messages = sum(report.published.values())
    wall = max(report.wall_s - settle, 1e-9)
    return {"bag": str(bag), "messages": messages, "recorded": sum(report.recorded.values()),
            "bag_duration_s": report.bag_duration_s, "wall_s": wall, "x_real_time": report.bag_duration_s / wall,
            "messages_per_s": messages / wall, "mb_per_s": size / 1e6 / wall}


def _fmt(value, digits: int = 0) -> str:
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) else f"{value:.{digits}f}"


def _camera_label(stack: dict) -> str:
    return Camera(stack["encoding"], stack["width"], stack["height"]).label


def _cells(r: dict) -> list[str]:
    if not r:
        return ["-"] * 4
    return [_fmt(r.get("lost_pct"), 1), _fmt(r.get("unanswered_pct"), 1),
            _fmt(r["camera_to_cmd_vel"]["median_ms"]), _fmt(r["camera_to_cmd_vel"]["p95_ms"])]


def print_report(result: dict) -> None:
    stacks = result.get("stacks", [])
    if stacks:
        s = stacks[0]
        print(f"Stack over DDS ({s['robot']}, segmentation {s['node_params']}); camera stamp to /cmd_vel; "
              f"{s['rounds']} interleaved rounds of {s['phase_s']:g} s per rate; load average at the start "
              f"{' / '.join(f'{x:.1f}' for x in result.get('load_average', []))}")
        print(f"{'':>24}{'with the profile':^32}{'without a profile':^32}")
        print(f"{'camera':>17}{'rate':>7}" + f"{'lost %':>8}{'unans %':>8}{'median':>8}{'p95':>8}" * 2)
        for label, rate, with_, without in side_by_side(stacks, _camera_label):
            print(f"{label:>17}{float(rate):>5g}Hz" + "".join(f"{c:>8}" for c in _cells(with_) + _cells(without)))
        for s in stacks:
            print(f"segmentation_node after {s['camera']} ({s['profile']} profile): {s['segmentation_node']}")
            for rate, figures in s["by_rate"].items():
                b = figures.get("budget") or {}
                parts = ", ".join(f"{k} {_fmt(v)}" for k, v in (b.get("stages_ms") or {}).items())
                print(f"  {float(rate):g} Hz budget (medians, ms): {parts}; camera to /cmd_vel "
                      f"{_fmt(b.get('camera_to_cmd_vel_ms'))} = {_fmt(b.get('ratio_to_inference'), 2)} x inference")
                for d in figures.get("drift") or []:
                    if d.get("slope_ms_per_s") is not None:
                        print(f"  {float(rate):g} Hz over {d['seconds']:.0f} s: median "
                              f"{_fmt(d['first_third_median_ms'])} ms in the first third, "
                              f"{_fmt(d['last_third_median_ms'])} ms in the last, "
                              f"trend {d['slope_ms_per_s']:+.2f} ms/s")
    replay = result.get("replay")
    if replay:
        print(f"Bag replay --max into a recorder: {replay['messages']} messages of {replay['bag_duration_s']:.1f} s "
              f"in {replay['wall_s']:.2f} s = {replay['x_real_time']:.1f}x real time, "
              f"{replay['messages_per_s']:.0f} msg/s, {replay['mb_per_s']:.1f} MB/s")


def _config(args) -> StackBenchConfig:
    from ganav_core.inference import FAST_INPUT_SIZE

    params = {"checkpoint": args.checkpoint, "backend": args.backend, "device": args.device,
              "threads": args.threads, "input_size": list(FAST_INPUT_SIZE)}
    return StackBenchConfig(robot=args.robot, rates_hz=tuple(args.rates), phase_s=args.phase, rounds=args.rounds,
                            warmup_s=args.warmup, segmentation=params, composed=args.composed,
                            nodes_from=args.nodes_from)


def _one(camera_name: str, config_json: str, json_path: str | None) -> int:
    """A child run: one stack in this process's environment (the parent set the profile, or none)."""
    try:
        values = json.loads(config_json)
        cfg = StackBenchConfig(**{**values, "rates_hz": tuple(values["rates_hz"])})
    except (ValueError, TypeError, KeyError) as exc:
        print(f"latency_bench: error: bad --config: {exc}", file=sys.stderr)
        return 2
    try:
        result = measure_stack(camera_name, cfg)
    except GanavError as exc:
        print(f"latency_bench: error: {exc}", file=sys.stderr)
        return 2
    if json_path:
        Path(json_path).write_text(json.dumps(result, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m ganav_ros.latency_bench", description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="jackal")
    p.add_argument("--rates", nargs="+", type=float, default=[10.0, 30.0], help="camera rates, Hz (default 10 30)")
    p.add_argument("--phase", type=float, default=8.0, help="seconds per rate and round (default 8)")
    p.add_argument("--rounds", type=int, default=2, help="interleaved rounds (default 2)")
    p.add_argument("--warmup", type=float, default=4.0, help="seconds before measuring (default 4)")
    p.add_argument("--checkpoint", default="", help="segmentation checkpoint ('' = the shipped one)")
    p.add_argument("--backend", default="onnxruntime", choices=["onnxruntime", "torch"])
    p.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--nodes-from", default="", metavar="DIR",
                   help="run the nodes of the checkout at DIR (its code and params/) under this checkout's probe")
    p.add_argument("--composed", action="store_true",
                   help="the three nodes in one process (ganav-ros launch --composed), not one process each")
    p.add_argument("--cameras", nargs="+", choices=list(CAMERAS), default=list(CAMERAS),
                   help="camera configurations, one stack run each per profile (default: all)")
    p.add_argument("--profiles", nargs="+", choices=PROFILES, default=list(PROFILES),
                   help="with params/dds/fastdds_large_frames.xml, without any profile, or both (default)")
    p.add_argument("--bag", default=str(params_dir().parent / "bags" / "sample_trail"),
                   help="bag for the replay figure ('' to skip)")
    p.add_argument("--no-stack", action="store_true", help="only the replay figure")
    p.add_argument("--domain", type=int, default=None,
                   help=f"ROS_DOMAIN_ID (default: the one set, else {DEMO_DOMAIN_ID})")
    p.add_argument("--json", default=None)
    p.add_argument("--one", choices=list(CAMERAS), default=None, help=argparse.SUPPRESS)  # a child run
    p.add_argument("--config", default="{}", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    # Localhost discovery always; the domain given, else the one set, else the demo's.
    domain = int(pin_to_localhost(args.domain, default_profile=False).domain_id)
    if args.one:
        return _one(args.one, args.config, args.json)
    result: dict = {"load_average": list(os.getloadavg()), "command": " ".join(["python -m ganav_ros.latency_bench",
                                                                                *(argv or sys.argv[1:])])}
    try:
        if not args.no_stack:
            cfg = _config(args)
            cfg.check()
            result["stacks"] = [run_configuration(camera, profile, cfg, domain)
                                for camera in args.cameras for profile in args.profiles]
        if args.bag:
            bag = Path(args.bag)
            if not (bag / "metadata.yaml").is_file():
                raise GanavError(f"{bag}: not a rosbag2 folder")
            result["replay"] = measure_replay(bag)
    except GanavError as exc:
        print(f"latency_bench: error: {exc}", file=sys.stderr)
        return 2
    print_report(result)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
