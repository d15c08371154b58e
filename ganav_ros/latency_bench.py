"""`python -m ganav_ros.latency_bench`: the stack's latency over real DDS, and bag replay speed.

The segmentation, costmap and planner nodes run as processes (as `ganav-ros launch` starts them);
a probe node in this process plays the robot: a 640 x 480 rgb8 camera at 10 or 30 Hz (phases
interleaved: 10, 30, 10, 30, ...), CameraInfo with each frame, a LiDAR scan at 10 Hz, odometry at
50 Hz and a goal, all stamped with the wall clock as they go out, and listens to /ganav/groups,
/ganav/costmap and /cmd_vel.

Latency of a camera frame = arrival of the first /cmd_vel after the first costmap that arrived
after that frame's group mask, minus the frame's stamp: everything a frame goes through before
the robot can act on it (segmentation, transport, costmap integration and its 5 Hz publishing, the
planner's 10 Hz control tick). Frames the segmentation node never answered are drops (it keeps
only the newest frame, so a slow CPU drops instead of queueing).

Replay: `ganav-ros replay --max` of the sample bag into a recorder of all its topics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ganav_core.errors import GanavError
from ganav_core.paths import params_dir

from .dds import localhost_dds

STAMP = struct.Struct("<iI")  # builtin_interfaces/Time right after the 4-byte CDR encapsulation header


def _restamp(template: bytes, stamp_ns: int) -> bytes:
    buf = bytearray(template)
    STAMP.pack_into(buf, 4, *divmod(stamp_ns, 1_000_000_000))
    return bytes(buf)


def _stamp_of(data: bytes) -> int:
    sec, nsec = STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def _templates(robot: str, jpeg: bool = False) -> dict[str, bytes]:
    """CDR bytes of one camera frame, its CameraInfo, a scan, odometry and the goal (stamps patched later)."""
    from ganav_core.bags import messages as m
    from ganav_core.robots import load_robot
    from ganav_core.sim.camera import CAMERA_FRAME
    from ganav_core.sim.lidar import LIDAR_FRAME
    from ganav_core.sim.scenarios import make_world
    from ganav_core.sim.session import SimSession

    profile = load_robot(robot)
    world = make_world("trail", 1)
    session = SimSession(world, profile, seed=1)
    rgb, _ = session.camera_frame()
    goal = world.goal
    store = m.typestore()
    out = {
        "image": (store.serialize_cdr(m.compressed_image_msg(rgb, 0, CAMERA_FRAME, quality=90), m.COMPRESSED_IMAGE)
                  if jpeg else store.serialize_cdr(m.image_msg(rgb, 0, CAMERA_FRAME), m.IMAGE)),
        "info": store.serialize_cdr(m.camera_info_msg(session.intrinsics, 0, CAMERA_FRAME), m.CAMERA_INFO),
        "points": store.serialize_cdr(m.pointcloud_msg(session.lidar_scan(), 0, LIDAR_FRAME), m.POINT_CLOUD2),
        "odom": store.serialize_cdr(m.odometry_msg(session.odometry(), 0), m.ODOMETRY),
        "goal": store.serialize_cdr(m.pose_stamped_msg(goal.x, goal.y, 0.0, goal.yaw, 0), m.POSE_STAMPED),
    }
    for name, data in out.items():
        if bytes(data[:2]) != b"\x00\x01":
            raise GanavError(f"{name}: expected little-endian CDR, got encapsulation {bytes(data[:4])!r}")
    return {k: bytes(v) for k, v in out.items()}


class Probe:
    """The robot side: publishes sensors on a schedule and timestamps what comes back."""

    def __init__(self, templates: dict[str, bytes], jpeg: bool = False) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import OccupancyGrid, Odometry
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image, PointCloud2

        self.templates = templates
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("ganav_latency_probe", context=self.context)
        sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        n = self.node
        camera = (CompressedImage, "/camera/image_raw/compressed") if jpeg else (Image, "/camera/image_raw")
        self.pubs = {"image": n.create_publisher(*camera, sensor),
                     "info": n.create_publisher(CameraInfo, "/camera/camera_info", sensor),
                     "points": n.create_publisher(PointCloud2, "/lidar/points", sensor),
                     "odom": n.create_publisher(Odometry, "/odom", reliable),
                     "goal": n.create_publisher(PoseStamped, "/goal_pose", latched)}
        self.frames: list[int] = []  # camera stamps published
        self.groups: list[tuple[int, int]] = []  # (arrival ns, stamp ns)
        self.costmaps: list[tuple[int, int]] = []
        self.commands: list[int] = []  # arrival ns
        self.diagnostics: dict[str, dict[str, str]] = {}
        n.create_subscription(Image, "/ganav/groups", lambda d: self.groups.append((time.time_ns(), _stamp_of(d))),
                              sensor, raw=True)
        n.create_subscription(OccupancyGrid, "/ganav/costmap",
                              lambda d: self.costmaps.append((time.time_ns(), _stamp_of(d))), latched, raw=True)
        n.create_subscription(Twist, "/cmd_vel", lambda d: self.commands.append(time.time_ns()), reliable, raw=True)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.executor.add_node(n)
        self._spin = threading.Thread(target=self.executor.spin, daemon=True)
        self._spin.start()

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def publish(self, key: str, stamp_ns: int) -> None:
        self.pubs[key].publish(_restamp(self.templates[key], stamp_ns))

    def drive(self, camera_hz: float, seconds: float, stop: threading.Event | None = None) -> tuple[int, int]:
        """Publish on schedule for `seconds`; returns the (first, last) camera stamps of the span."""
        period = {"odom": 1 / 50, "points": 1 / 10, "image": 1 / camera_hz}
        start = time.monotonic()
        due = {k: start for k in period}
        first = last = None
        while time.monotonic() - start < seconds and not (stop and stop.is_set()):
            key = min(due, key=due.get)
            delay = due[key] - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamp = time.time_ns()
            if key == "image":
                self.publish("image", stamp)
                self.publish("info", stamp)
                self.frames.append(stamp)
                first = stamp if first is None else first
                last = stamp
            else:
                self.publish(key, stamp)
            due[key] += period[key]
        return first, last

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _first_after(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """For each t, the first of the sorted `times` strictly after it (NaN when none)."""
    i = np.searchsorted(times, t, side="right")
    out = np.full(len(t), np.nan)
    ok = i < len(times)
    out[ok] = times[i[ok]]
    return out


def phase_figures(frames, groups, costmaps, commands, first: int, last: int) -> dict:
    """Latency figures of the camera frames stamped in [first, last] (all times in ns)."""
    frames = np.asarray([f for f in frames if first <= f <= last], np.int64)
    answered = {}
    for arrival, stamp in groups:
        if first <= stamp <= last and stamp not in answered:
            answered[stamp] = arrival
    stamps = np.asarray(sorted(answered), np.int64)
    g = np.asarray([answered[s] for s in stamps], float)
    k = _first_after(np.asarray(sorted(a for a, _ in costmaps), float), g)
    c = _first_after(np.asarray(sorted(commands), float), k)
    done = np.isfinite(c)

    def stats(values_ns) -> dict:
        ms = np.asarray(values_ns, float) / 1e6
        if not ms.size:
            return {"median_ms": None, "p95_ms": None}
        return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95))}

    published = int(frames.size)
    return {"frames": published, "answered": int(stamps.size),
            "dropped_pct": 100.0 * (1 - stamps.size / published) if published else None,
            "camera_to_cmd_vel": stats(c[done] - stamps[done]), "camera_to_groups": stats(g - stamps),
            "groups_to_costmap": stats((k - g)[np.isfinite(k)]), "costmap_to_cmd_vel": stats((c - k)[done])}


def measure_stack(robot: str, rates: list[float], phase_s: float, rounds: int, warmup_s: float,
                  node_params: dict, jpeg: bool = False, ready_timeout: float = 120.0) -> dict:
    """One stack, camera rates interleaved; `jpeg`: the camera as CompressedImage (JPEG quality 90)."""
    from .launcher import Stack, stack_spec

    templates = _templates(robot, jpeg)
    node_params = {**node_params, "compressed": jpeg}
    overrides = {"segmentation_node": node_params, "costmap_node": {}, "planner_node": {}}
    stack = Stack(stack_spec(robot, None, overrides=overrides), echo=lambda line: None)
    domain = os.environ["ROS_DOMAIN_ID"]
    probe = Probe(templates, jpeg)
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

    try:
        probe.publish("goal", time.time_ns())
        deadline = time.monotonic() + ready_timeout
        while not (probe.groups and probe.costmaps and probe.commands):  # every node is up and answering
            check()
            if time.monotonic() > deadline:
                raise GanavError(f"latency bench: no answer from the stack within {ready_timeout:.0f} s")
            probe.drive(rates[0], 0.5)
        probe.drive(rates[0], warmup_s)
        phases = []
        for _ in range(rounds):
            for rate in rates:
                first, last = probe.drive(rate, phase_s)
                phases.append((rate, first, last))
                check()
        time.sleep(1.0)  # the last frames' answers
        diagnostics = dict(probe.diagnostics)
    finally:
        probe.close()
        watching.set()
        watcher.join()
        stack.stop()
    results = []
    for rate, first, last in phases:
        last_usable = last - int(0.5e9)  # frames at the very end may not have had time to reach /cmd_vel
        results.append({"rate_hz": rate, **phase_figures(probe.frames, probe.groups, probe.costmaps,
                                                           probe.commands, first, last_usable)})
    by_rate = {str(rate): _merge([r for r in results if r["rate_hz"] == rate]) for rate in rates}
    seg = diagnostics.get("ganav/segmentation_node", {})
    return {"robot": robot, "camera": "jpeg" if jpeg else "rgb8", "image_bytes": len(templates["image"]),
            "rates_hz": rates, "phase_s": phase_s, "rounds": rounds, "domain": domain,
            "node_params": node_params, "phases": results, "by_rate": by_rate,
            "segmentation_node": {k: seg.get(k) for k in ("received", "processed", "dropped", "lost", "rate_hz",
                                                           "inference_median_ms", "inference_p95_ms") if k in seg}
            or seg}


def _merge(phases: list[dict]) -> dict:
    """Phases of one rate together: counts summed, medians and p95 as the frame-weighted mean of the phases."""
    frames = sum(p["frames"] for p in phases)
    answered = sum(p["answered"] for p in phases)
    out = {"frames": frames, "answered": answered,
           "dropped_pct": 100.0 * (1 - answered / frames) if frames else None}
    for key in ("camera_to_cmd_vel", "camera_to_groups", "groups_to_costmap", "costmap_to_cmd_vel"):
        out[key] = {}
        for stat in ("median_ms", "p95_ms"):
            values = [(p[key][stat], p["answered"]) for p in phases if p[key][stat] is not None]
            weight = sum(w for _, w in values)
            out[key][stat] = sum(v * w for v, w in values) / weight if weight else None
    return out


def measure_replay(bag: Path) -> dict:
    from .replay import replay

    with tempfile.TemporaryDirectory() as tmp:
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as reader:
            topics = sorted({c.topic for c in reader.connections})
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


def print_report(result: dict) -> None:
    for stack in result.get("stacks", []):
        print(f"Stack latency over DDS ({stack['robot']}, {stack['camera']} camera of {stack['image_bytes']} bytes; "
              f"segmentation {stack['node_params']}), camera stamp to "
              f"/cmd_vel; {stack['rounds']} interleaved rounds of {stack['phase_s']:g} s per rate")
        print(f"{'input':>7}{'frames':>8}{'answered':>10}{'dropped %':>11}{'median ms':>11}{'p95 ms':>8}"
              f"{'seg ms':>8}{'costmap ms':>12}{'planner ms':>12}")
        for rate, r in stack["by_rate"].items():
            print(f"{float(rate):>5g}Hz{r['frames']:>8}{r['answered']:>10}{_fmt(r['dropped_pct'], 1):>11}"
                  f"{_fmt(r['camera_to_cmd_vel']['median_ms']):>11}{_fmt(r['camera_to_cmd_vel']['p95_ms']):>8}"
                  f"{_fmt(r['camera_to_groups']['median_ms']):>8}{_fmt(r['groups_to_costmap']['median_ms']):>12}"
                  f"{_fmt(r['costmap_to_cmd_vel']['median_ms']):>12}")
        print(f"segmentation_node diagnostics at the end: {stack['segmentation_node']}")
    replay = result.get("replay")
    if replay:
        print(f"Bag replay --max into a recorder: {replay['messages']} messages of {replay['bag_duration_s']:.1f} s "
              f"in {replay['wall_s']:.2f} s = {replay['x_real_time']:.1f}x real time, "
              f"{replay['messages_per_s']:.0f} msg/s, {replay['mb_per_s']:.1f} MB/s")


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
    p.add_argument("--images", nargs="+", choices=["rgb8", "jpeg"], default=["rgb8", "jpeg"],
                   help="camera transports, one stack run each (default rgb8 jpeg)")
    p.add_argument("--bag", default=str(params_dir().parent / "bags" / "sample_trail"),
                   help="bag for the replay figure ('' to skip)")
    p.add_argument("--no-stack", action="store_true", help="only the replay figure")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: one from the process id)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    localhost_dds(args.domain if args.domain is not None else 101 + os.getpid() % 100)
    result: dict = {}
    try:
        if not args.no_stack:
            if min(args.rates) <= 0 or args.phase <= 0 or args.rounds < 1:
                raise GanavError("--rates and --phase must be positive, --rounds at least 1")
            from ganav_core.inference import FAST_INPUT_SIZE

            params = {"checkpoint": args.checkpoint, "backend": args.backend, "device": args.device,
                      "threads": args.threads, "input_size": list(FAST_INPUT_SIZE)}
            result["stacks"] = [measure_stack(args.robot, args.rates, args.phase, args.rounds, args.warmup, params,
                                              jpeg=kind == "jpeg") for kind in args.images]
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
