"""`ganav-ros`: the ROS side's command line (replay and record bags, what a bag holds and how to wire it;
launch and demo come with the stack; robot-profile writes a robot file from a bag's TF)."""
from __future__ import annotations

import argparse
import sys

from ganav_core.errors import GanavError, os_error_line


def _replay(args) -> int:
    from ganav_core.bags.recording import RecordingConfig

    from .replay import replay

    report = replay(args.bag, rate=args.rate, max_speed=args.max, topics=args.topics, record=args.record,
                    record_topics=args.record_topics, wait=args.wait, settle=args.settle,
                    record_config=RecordingConfig(chunk_age=args.record_chunk_age).validate(),
                    progress=not args.quiet, clock=args.clock, remap=args.remap, namespace=args.namespace,
                    strip_namespace=args.strip_namespace, start_offset=args.start_offset,
                    duration=args.duration, passes=None if args.loop else 1)
    sources = {out: topic for topic, out in report.names.items() if out != topic}
    for topic, n in sorted(report.published.items()):
        print(f"published {n:6d} {topic}" + (f"  (bag {sources[topic]})" if topic in sources else ""))
    for topic, n in sorted(report.recorded.items()):
        print(f"recorded  {n:6d} {topic}")
    if report.interrupted:
        print("interrupted; the recording is closed and readable", file=sys.stderr)
        return 130
    passes = f" x {report.passes} passes" if report.passes > 1 else ""
    print(f"bag {report.bag_duration_s:.1f} s{passes} played in {report.wall_s:.1f} s")
    return 0


def _bag_recover(args) -> int:
    from ganav_core.bags.salvage import recover_bag

    for line in recover_bag(args.input, args.output).lines():
        print(line)
    return 0


def _bag_reindex(args) -> int:
    from ganav_core.bags.salvage import reindex_bag

    bag = reindex_bag(args.bag)
    print(f"{args.bag}/metadata.yaml written: {bag.describe()}")
    if bag.damaged:
        print(f"the bag is damaged; `ganav-ros bag recover {args.bag} OUT` writes a complete copy", file=sys.stderr)
    return 0


def _record(args) -> int:
    from ganav_core.bags.recording import RecordingConfig

    from .record import record

    config = RecordingConfig(chunk_size=args.chunk_size, chunk_age=args.chunk_age, compression=args.compression,
                             max_bag_size=args.max_bag_size, max_bag_duration=args.max_bag_duration,
                             fsync=not args.no_fsync).validate()
    counts, error = record(args.out, args.topics, config, duration=args.duration)
    for topic, n in sorted(counts.items()):
        print(f"recorded {n:6d} {topic}")
    if error:
        print(f"ganav-ros record: error: {error}", file=sys.stderr)
        return 1
    return 0


def _bag_info(args) -> int:
    import json

    from ganav_core.bags.inspect import format_inspection, inspect_bag

    inspection = inspect_bag(args.bag)
    print(json.dumps(inspection.to_dict(), indent=1) if args.json else format_inspection(inspection))
    return 0


def _launch(args) -> int:
    from .launcher import launch

    return launch(args.robot, args.sim, args.seed, args.params, namespace=args.namespace,
                  use_sim_time=args.use_sim_time, dry_run=args.dry_run, composed=args.composed)


def _demo(args) -> int:
    from pathlib import Path

    from .demo import print_summary, run_demo

    summary = run_demo(args.out, args.scenario, args.seed, args.robot, args.goal_fraction,
                       wall_time_limit=args.time_limit, checkpoint=args.checkpoint)
    print_summary(summary, Path(args.out))
    return 0 if summary.reached else 1


def _robot_profile(args) -> int:
    from .robot_profile import run

    return run(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ganav-ros", description="GA-Nav ROS 2 tools")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    p = sub.add_parser("replay", help="play a rosbag2 bag into the ROS graph, optionally recording topics")
    p.add_argument("bag", help="rosbag2 folder (MCAP or sqlite3 storage)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    speed.add_argument("--max", action="store_true", help="as fast as subscribers acknowledge")
    p.add_argument("--topics", nargs="+", metavar="T", help="play only these topics (the bag's names)")
    p.add_argument("--remap", nargs="+", action="extend", default=[], metavar="FROM:=TO",
                   help="publish bag topic FROM as TO (repeatable); TO is inside --namespace")
    p.add_argument("--strip-namespace", metavar="PREFIX",
                   help="drop PREFIX from the bag topics under it, e.g. /j100_0000 (remapped topics excepted)")
    p.add_argument("--namespace", metavar="NS", help="publish every topic under /NS, except /tf, /tf_static, "
                                                     "/clock, /diagnostics, /rosout, /parameter_events")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="SEC",
                   help="skip the first SEC seconds of bag time")
    p.add_argument("--duration", type=float, metavar="SEC", help="play SEC seconds of bag time from the start point")
    p.add_argument("--loop", action="store_true", help="play the bag (or the window) again and again until "
                                                       "Ctrl-C or SIGTERM")
    p.add_argument("--record", metavar="OUT", help="record into this new rosbag2 folder (MCAP storage)")
    p.add_argument("--record-topics", nargs="+", metavar="T", default=[], help="topics to record")
    p.add_argument("--record-chunk-age", type=float, default=1.0, metavar="SEC",
                   help="the recording writes a chunk out once its oldest message is this old (default 1)")
    p.add_argument("--wait", type=float, default=3.0, help="seconds to wait for subscribers/publishers (default 3)")
    p.add_argument("--settle", type=float, default=1.0, help="seconds to keep recording after the last message")
    p.add_argument("--clock", action="store_true", help="publish the bag time on /clock (for use_sim_time)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_replay)
    p = sub.add_parser("bag", help="what a bag holds and how to wire it into the stack")
    bag_sub = p.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    q = bag_sub.add_parser("info", help="per topic: type, count, rate, frames; the stack's inputs and the replay "
                                        "command that wires them",
                           description="Reads the bag once: per topic its type, message count, rate and first and "
                                       "last time, the frame ids of the first messages; then which topics the "
                                       "stack can use as camera, CameraInfo, LiDAR and odometry, and the "
                                       "`ganav-ros replay` remaps that feed them to it.")
    q.add_argument("bag", help="rosbag2 folder (MCAP or sqlite3 storage)")
    q.add_argument("--json", action="store_true", help="everything as one JSON object")
    q.set_defaults(func=_bag_info)
    q = bag_sub.add_parser("recover", help="a complete, indexed copy of a cut-off or torn bag",
                           description="Reads every complete message of IN (a bag folder, or one .mcap or .db3 "
                                       "file) without needing its summary, footer or metadata.yaml, and writes them "
                                       "into the new bag OUT (MCAP with summary and index, and metadata.yaml).")
    q.add_argument("input", metavar="IN", help="damaged bag folder or storage file")
    q.add_argument("output", metavar="OUT", help="new bag folder to write")
    q.set_defaults(func=_bag_recover)
    q = bag_sub.add_parser("reindex", help="regenerate a bag's metadata.yaml from its storage files "
                                           "(as `ros2 bag reindex`)")
    q.add_argument("bag", help="bag folder (MCAP or sqlite3 storage)")
    q.set_defaults(func=_bag_reindex)
    p = sub.add_parser("record", help="record live topics into a crash-tolerant rosbag2 bag (as `ros2 bag record`)",
                       description="Subscribes to each topic as its publisher appears and writes the raw messages "
                                   "into a new rosbag2 folder (MCAP storage). Chunks are written out by size and "
                                   "age, so a crash loses at most about --chunk-age seconds; Ctrl-C or SIGTERM "
                                   "closes the bag.")
    p.add_argument("topics", nargs="+", metavar="TOPIC", help="topics to record")
    p.add_argument("-o", "--out", required=True, help="new bag folder")
    p.add_argument("--chunk-age", type=float, default=1.0, metavar="SEC",
                   help="write a chunk out once its oldest message is this old (default 1)")
    p.add_argument("--chunk-size", type=int, default=4 << 20, metavar="BYTES",
                   help="write a chunk out at this size (default 4 MiB)")
    p.add_argument("--compression", choices=["zstd", "none"], default="zstd", help="chunk compression (default zstd)")
    p.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES", help="split files at this size (0: never)")
    p.add_argument("--max-bag-duration", type=float, default=0.0, metavar="SEC",
                   help="split files after this much bag time (0: never)")
    p.add_argument("--duration", type=float, default=0.0, metavar="SEC", help="stop after SEC seconds (0: Ctrl-C)")
    p.add_argument("--no-fsync", action="store_true", help="do not force each chunk to disk (faster; a power cut "
                                                          "may then lose more than a crash)")
    p.set_defaults(func=_record)
    from ganav_core.sim.world import SCENARIOS

    p = sub.add_parser("launch", help="start the stack, one process per node or --composed (Ctrl-C stops it)",
                       description="The same nodes, parameter files and parameters as "
                                   "`ros2 launch ganav_ros ganav.launch.py`, one process per node, or the "
                                   "segmentation, costmap and planner nodes in one process (--composed).")
    p.add_argument("--robot", default="jackal", help="robot profile: jackal, husky (params/robots/) or a robot file")
    p.add_argument("--namespace", default="", help="namespace for every node, e.g. robot1 (default: none)")
    p.add_argument("--sim", metavar="SCENARIO", choices=SCENARIOS,
                   help=f"also run sim_node on this synthetic world ({', '.join(SCENARIOS)})")
    p.add_argument("--seed", type=int, default=1, help="world seed for --sim (default 1)")
    sim_time = p.add_mutually_exclusive_group()
    sim_time.add_argument("--use-sim-time", dest="use_sim_time", action="store_true", default=None,
                          help="every node on /clock time (default: on exactly with --sim)")
    sim_time.add_argument("--no-sim-time", dest="use_sim_time", action="store_false", help="wall-clock time")
    p.add_argument("--params", nargs="+", default=[], metavar="FILE",
                   help="extra ROS parameter files for every node, applied in order after the shipped ones")
    p.add_argument("--composed", action="store_true",
                   help="segmentation, costmap and planner nodes in one process (ganav_stack): masks and "
                        "costmaps pass inside it (less memory, not lower latency)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the DDS settings and each node's command; start nothing")
    p.set_defaults(func=_launch)
    p = sub.add_parser("demo", help="the stack closed-loop on a synthetic world, recorded, with a summary")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--scenario", default="walkway", choices=["walkway", "trail", "dirt_road", "off_road"])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--robot", default="jackal")
    p.add_argument("--goal-fraction", type=float, default=0.5,
                   help="goal at this fraction of the expert route (default 0.5; 1 = the world's goal)")
    p.add_argument("--time-limit", type=float, default=900.0, help="wall seconds before giving up (default 900)")
    p.add_argument("--checkpoint", help="segmentation checkpoint (default: the shipped one)")
    p.set_defaults(func=_demo)
    from .robot_profile import add_arguments

    p = sub.add_parser("robot-profile", help="a robot file with the mounts, base frame and base height of a bag's TF",
                       description="Reads /tf_static from a bag and writes the base robot file with its camera and "
                                   "LiDAR mounts, robot.base_frame and robot.base_height from it.")
    add_arguments(p)
    p.set_defaults(func=_robot_profile)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "replay" and args.record and not args.record_topics:
        print("ganav-ros replay: error: --record needs --record-topics", file=sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except (GanavError, OSError) as exc:
        name = " ".join([args.command, *([args.bag_command] if getattr(args, "bag_command", None) else [])])
        line = os_error_line(exc) if isinstance(exc, OSError) else exc
        print(f"ganav-ros {name}: error: {line}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
