"""`ganav bag make|info`: record a synthetic rosbag2 MCAP bag, or summarise one (ganav_core.bags.inspect)."""
from __future__ import annotations

import json


def register(sub) -> None:
    from ..sim.world import SCENARIOS

    parser = sub.add_parser("bag", help="synthetic rosbag2 (MCAP) bags")
    bag_sub = parser.add_subparsers(dest="bag_command", metavar="ACTION", required=True)

    p = bag_sub.add_parser("make", help="drive the expert route in a synthetic world and record a bag")
    p.add_argument("--out", required=True, help="bag folder to create (new or empty)")
    p.add_argument("--scenario", required=True, help=f"one of {', '.join(SCENARIOS)}")
    p.add_argument("--seed", type=int, required=True, help="world seed (non-negative)")
    p.add_argument("--duration", type=float, required=True, help="seconds of driving to record")
    p.add_argument("--robot", default="jackal", help="jackal, husky, or a robot file")
    p.add_argument("--compressed", action="store_true", help="JPEG /camera/image_raw/compressed instead of raw rgb8")
    p.add_argument("--jpeg-quality", type=int, default=90)
    p.add_argument("--width", type=int, help="camera width (default: the robot's camera)")
    p.add_argument("--height", type=int, help="camera height (default: the robot's camera)")
    p.add_argument("--lidar-azimuth-step", type=float, help="LiDAR azimuth step in degrees (default: the robot's)")
    p.add_argument("--odometry-noise", action="store_true", help="noisy wheel odometry (drifts)")
    p.add_argument("--no-lidar-noise", action="store_true", help="exact LiDAR ranges")
    p.set_defaults(func=_make)

    p = bag_sub.add_parser("info", help="per topic type, count, rate and frames, and the stack's wiring, as JSON "
                                        "(`ganav-ros bag info` prints it as a table)")
    p.add_argument("bag", help="bag folder")
    p.set_defaults(func=_info)


def _make(args) -> int:
    from ..bags.make import MakeBagConfig, make_bag

    config = MakeBagConfig(
        scenario=args.scenario, seed=args.seed, duration=args.duration, robot=args.robot,
        compressed=args.compressed, jpeg_quality=args.jpeg_quality, width=args.width, height=args.height,
        odometry_noise=args.odometry_noise, lidar_noise=not args.no_lidar_noise,
        lidar_azimuth_step=args.lidar_azimuth_step,
    )
    report = make_bag(args.out, config)
    if report.skipped:
        print(f"{args.out} already holds this bag; nothing to do")
        return 0
    print(json.dumps({
        "out": str(report.path), "counts": report.counts, "image_size": list(report.image_size),
        "mean_points_per_scan": round(sum(report.points_per_scan) / max(1, len(report.points_per_scan))),
        "distance_m": round(report.distance_m, 2), "route_length_m": round(report.route_length_m, 1),
        "reached_goal": report.reached_goal, "events": report.events, "seconds": round(report.seconds, 1),
    }))
    return 0


def _info(args) -> int:
    from ..bags.inspect import inspect_bag

    print(json.dumps(inspect_bag(args.bag).to_dict(), indent=1))
    return 0
