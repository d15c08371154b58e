"""`ganav-ros`: the ROS side's command line (replay and record bags; launch and demo come with the stack;
robot-profile writes a robot file from a bag's TF)."""
from __future__ import annotations

import argparse
import sys

from ganav_core.errors import GanavError


def _replay(args) -> int:
    from .replay import replay

    report = replay(args.bag, rate=args.rate, max_speed=args.max, topics=args.topics, record=args.record,
                    record_topics=args.record_topics, wait=args.wait, settle=args.settle,
                    progress=not args.quiet, clock=args.clock)
    for topic, n in sorted(report.published.items()):
        print(f"published {n:6d} {topic}")
    for topic, n in sorted(report.recorded.items()):
        print(f"recorded  {n:6d} {topic}")
    if report.interrupted:
        print("interrupted; the recording is closed and readable", file=sys.stderr)
        return 130
    print(f"bag {report.bag_duration_s:.1f} s played in {report.wall_s:.1f} s")
    return 0


def _launch(args) -> int:
    from .launcher import launch

    return launch(args.robot, args.sim, args.seed, args.params, namespace=args.namespace,
                  use_sim_time=args.use_sim_time, dry_run=args.dry_run)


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
    p.add_argument("--topics", nargs="+", metavar="T", help="play only these topics")
    p.add_argument("--record", metavar="OUT", help="record into this new rosbag2 folder (MCAP storage)")
    p.add_argument("--record-topics", nargs="+", metavar="T", default=[], help="topics to record")
    p.add_argument("--wait", type=float, default=3.0, help="seconds to wait for subscribers/publishers (default 3)")
    p.add_argument("--settle", type=float, default=1.0, help="seconds to keep recording after the last message")
    p.add_argument("--clock", action="store_true", help="publish the bag time on /clock (for use_sim_time)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_replay)
    from ganav_core.sim.world import SCENARIOS

    p = sub.add_parser("launch", help="start the stack, one process per node (Ctrl-C stops it)",
                       description="The same nodes, parameter files and parameters as "
                                   "`ros2 launch ganav_ros ganav.launch.py`, one process per node.")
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
    except GanavError as exc:
        print(f"ganav-ros {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
