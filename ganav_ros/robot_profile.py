"""`ganav-ros robot-profile`: a robot file whose mounts, base frame and base height come from a bag's TF.

    ganav-ros robot-profile --from-bag BAG [--robot jackal] [--base base_link]
        [--camera-frame F] [--lidar-frame F] [--footprint base_footprint] [--tf] --out FILE

The bag's /tf_static (and /tf with `--tf`) gives the tree; the base robot file gives everything
else (limits, camera and LiDAR specs, command, planner, costmap sections and their comments). The
camera frame is the optical frame its images carry (camera_color_optical_frame on a RealSense),
the LiDAR frame the one its clouds carry (os_lidar on an Ouster). Without `--camera-frame` /
`--lidar-frame` the profile's own frames are used where the bag has them; a sensor the bag does
not describe keeps the profile's mount, and the output says so. No rclpy needed.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ganav_core.bags.tf import read_bag_transforms
from ganav_core.robot_file import frames_in_tree, mount_section, profile_from_tree, write_profile
from ganav_core.robots import load_robot
from ganav_core.tf_tree import DEFAULT_FOOTPRINT, TransformTree


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--from-bag", required=True, metavar="BAG", help="rosbag2 folder holding /tf_static")
    p.add_argument("--robot", default="jackal", help="base robot profile: jackal, husky or a robot file (default "
                                                     "jackal); every section but the mounts comes from it")
    p.add_argument("--base", default="base_link", help="the robot's base frame (default base_link)")
    p.add_argument("--camera-frame", metavar="F", help="the camera's optical frame, as its images carry it "
                                                        "(default: the profile's camera_mount.frame)")
    p.add_argument("--lidar-frame", metavar="F", help="the frame the LiDAR's clouds carry "
                                                       "(default: the profile's lidar_mount.frame)")
    p.add_argument("--footprint", default=DEFAULT_FOOTPRINT,
                   help=f"the frame on the ground under the robot, for base_height (default {DEFAULT_FOOTPRINT})")
    p.add_argument("--tf", action="store_true", help="also read /tf (moving joints; their last poses)")
    p.add_argument("--out", required=True, metavar="FILE", help="the robot file to write (YAML)")


def _mount_line(name: str, section: dict) -> str:
    return f"{name}: " + ", ".join(f"{k} {v}" for k, v in section.items())


def _shown(path: Path) -> str:
    """A path relative to the working directory where it lies below it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _hints(tree: TransformTree, kind: str) -> str:
    if kind == "camera":
        optical = tree.optical_frames()
        return f"its optical frames: {', '.join(optical)}; pass --camera-frame" if optical else "pass --camera-frame"
    return "pass --lidar-frame"


def run(args) -> int:
    base = load_robot(args.robot)
    bag = read_bag_transforms(args.from_bag, dynamic=args.tf)
    tree = bag.tree
    found = frames_in_tree(base, tree, args.camera_frame, args.lidar_frame, args.footprint)
    profile = profile_from_tree(base, tree, args.base, args.camera_frame, args.lidar_frame, args.footprint)
    out = Path(args.out)
    bag_name = Path(args.from_bag).name
    comments = {}
    if found.camera:
        comments["camera_mount"] = f"camera body in {args.base}, from {bag_name}'s TF {args.base} -> {found.camera}"
    if found.lidar:
        comments["lidar_mount"] = f"lidar frame in {args.base}, from {bag_name}'s TF {args.base} -> {found.lidar}"
    command = ["ganav-ros robot-profile --from-bag", str(args.from_bag), "--robot", str(args.robot)]
    for flag, value, default in (("--base", args.base, "base_link"), ("--camera-frame", args.camera_frame, None),
                                 ("--lidar-frame", args.lidar_frame, None),
                                 ("--footprint", args.footprint, DEFAULT_FOOTPRINT)):
        if value is not None and value != default:
            command += [flag, value]
    header = (f"Made by `{' '.join(command + (['--tf'] if args.tf else []))} --out {out.name}`:\n"
              f"robot.base_frame, robot.base_height and the mounts from the bag's TF ({', '.join(bag.topics)}),\n"
              f"every other section from {_shown(base.path)}.")
    write_profile(base.path, base, profile, out, header, comments)
    written = load_robot(out)  # what the nodes will read
    print(f"read {bag.transforms} transforms ({len(tree.frames)} frames) from {', '.join(bag.topics)}")
    print(f"robot: base_frame {written.base_frame}, base_height {written.base_height:g} m"
          + ("" if found.footprint else f" (kept: no {args.footprint} in the bag)"))
    for name, kind, frame in (("camera_mount", "camera", found.camera), ("lidar_mount", "lidar", found.lidar)):
        mount = getattr(written, name)
        if frame is None:
            print(f"{name}: kept the {base.name} profile's (frame {mount.frame!r} is not in the bag; "
                  f"{_hints(tree, kind)})")
        else:
            print(_mount_line(name, mount_section(mount)))
    rotation = getattr(written.camera_mount, "rotation", None)
    if found.camera and rotation is not None and rotation[2][0] > 0.9:
        # The body's x (the optical z) points up: likely a body frame (z up) given for the optical frame.
        print(f"warning: {found.camera} looks like a camera body frame (z up), not its optical frame (z forward); "
              "pass the frame the images carry")
    print(f"wrote {out}")
    return 0

