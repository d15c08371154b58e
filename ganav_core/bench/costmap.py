"""`ganav bench costmap`: milliseconds per costmap update (one group mask plus one LiDAR scan, then
the fused grid), one thread pinned to one core.

Inputs come from the synthetic world once (a 640x480 ground-truth group mask and LiDAR scans
trimmed or tiled to exactly --points points); the robot then drives along the route so the
window shifts between updates as it does on a robot. Target: 15 ms median for a 640x480 mask
plus a 30k-point scan into a 200x200 grid.

Beside it, the same mask goes into a second costmap whose camera has a lens (plumb_bob, k1 = -0.3)
and the same window, interleaved with the first (alternately before and after it), so the cost of
projecting through the lens reads as a ratio of two figures measured together. Target: at most
1.5x the update without the lens.
"""
from __future__ import annotations

import json
import os
import time

import numpy as np

from ..errors import GanavError

TARGET_MS = 15.0
LENS = ("plumb_bob", (-0.3, 0.0, 0.0, 0.0, 0.0))  # a strong barrel lens, as wide-angle cameras have
LENS_TARGET_RATIO = 1.5


def add_arguments(p) -> None:
    p.add_argument("--robot", default="jackal")
    p.add_argument("--scenario", default="trail", help="synthetic world the inputs come from (default trail)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--points", type=int, default=30000, help="points per scan (default 30000)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--size", type=float, default=20.0, help="window side in metres (default 20: 200x200 cells)")
    p.add_argument("--resolution", type=float, default=0.1)
    p.add_argument("--projection", choices=["flat", "elevation"], default="flat")
    p.add_argument("--updates", type=int, default=60, help="timed updates (default 60)")
    p.add_argument("--bump-radius", type=float, default=None,
                   help="costmap bump_radius in m (default 0.4; the obstacle radius, 0.9, turns it off)")


def _one_thread() -> set | None:
    """One OpenCV thread on one core, as the target says; returns the cores to restore after."""
    import cv2

    cv2.setNumThreads(1)  # the update has no BLAS products: numpy stays on one thread by itself
    if not hasattr(os, "sched_setaffinity"):
        return None
    cores = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(cores)})
    return cores


def _inputs(args, profile):
    """(poses, masks, scans) from the synthetic world along its expert route."""
    from ..robots import CameraSpec
    from ..sim.camera import CameraRenderer
    from ..sim.expert import expert_route
    from ..sim.lidar import Lidar
    from ..sim.preview import pose_on_route
    from ..sim.scenarios import make_world
    from ..sim.world import groups_from_classes

    world = make_world(args.scenario, args.seed)
    spec = CameraSpec(width=args.width, height=args.height, horizontal_fov_deg=profile.camera.horizontal_fov_deg)
    camera = CameraRenderer(world, spec, profile.camera_mount)
    lidar = Lidar(world, profile.lidar, profile.lidar_mount, seed=args.seed)
    route = expert_route(world, profile)
    poses = [pose_on_route(world, route, d, profile.footprint_half_x, profile.footprint_half_y)
             for d in np.linspace(2.0, 2.0 + 0.1 * args.updates, args.updates)]
    masks, scans = [], []
    for pose in poses[:: max(1, len(poses) // 4)][:4]:  # a few distinct inputs, reused in turn
        masks.append(groups_from_classes(camera.render(pose)[1]))
        scan = lidar.scan(pose)
        scans.append(np.resize(scan, (args.points, scan.shape[1])))  # tile/trim to exactly --points
    return poses, masks, scans, spec


def run(args) -> int:
    if args.points <= 0 or args.updates <= 0 or args.width < 16 or args.height < 16:
        raise GanavError("bench costmap: --points and --updates must be positive and the image at least 16x16")
    if args.bump_radius is not None and not 0.0 <= args.bump_radius <= 5.0:
        raise GanavError(f"bench costmap: --bump-radius {args.bump_radius} is outside 0..5 m")
    cores = _one_thread()
    try:
        return _measure(args)
    finally:
        if cores is not None:
            os.sched_setaffinity(0, cores)


def _measure(args) -> int:
    from ..costmap import Costmap, CostmapConfig
    from ..geometry import CameraModel
    from ..robots import load_robot

    profile = load_robot(args.robot)
    poses, masks, scans, spec = _inputs(args, profile)
    bump = {} if args.bump_radius is None else {"bump_radius": args.bump_radius}
    config = CostmapConfig(robot=args.robot, size=args.size, resolution=args.resolution, projection=args.projection,
                           **bump)
    pinhole = CameraModel.from_spec(spec)
    costmap = Costmap(config, robot=profile, camera=pinhole)
    lens_camera = CameraModel(pinhole.width, pinhole.height, pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, *LENS)
    lensed = Costmap(config, robot=profile, camera=lens_camera)
    stamp = 1_000_000_000
    timings = {"scan": [], "mask": [], "grid": [], "total": [], "total_cpu": [], "mask_lens": []}

    def lens_update(scan, mask, pose) -> float:
        if args.projection == "elevation":  # the same heights to project onto (not timed)
            lensed.update_scan(scan, stamp, pose)
        start = time.perf_counter()
        lensed.update_mask(mask, stamp + 1, pose)
        return time.perf_counter() - start

    for i in range(args.updates + 3):  # the first three warm caches up and are not counted
        pose = poses[i % len(poses)].matrix()
        scan, mask = scans[i % len(scans)], masks[i % len(masks)]
        lens_first = i % 2 == 1  # alternate the order, so neither update always finds the caches warm
        lens_s = lens_update(scan, mask, pose) if lens_first else 0.0
        c0, t0 = time.process_time(), time.perf_counter()
        costmap.update_scan(scan, stamp, pose)
        t1 = time.perf_counter()
        costmap.update_mask(mask, stamp + 1, pose)
        t2 = time.perf_counter()
        costmap.grid()
        t3, c3 = time.perf_counter(), time.process_time()
        if not lens_first:
            lens_s = lens_update(scan, mask, pose)
        stamp += 100_000_000
        if i >= 3:
            for key, value in zip(timings, (t1 - t0, t2 - t1, t3 - t2, t3 - t0, c3 - c0, lens_s)):
                timings[key].append(value * 1e3)
    stats = {k: {"median_ms": float(np.median(v)), "p90_ms": float(np.percentile(v, 90))} for k, v in timings.items()}
    lens_ratio = stats["mask_lens"]["median_ms"] / max(stats["mask"]["median_ms"], 1e-9)
    rows, cols = costmap.window.rows, costmap.window.cols
    print(f"Costmap update, one thread: {args.width}x{args.height} mask + {args.points} points into {rows}x{cols} "
          f"cells ({args.projection} projection, {args.robot}); {args.updates} updates, median (p90) ms")
    labels = {"scan": "scan (wall)", "mask": "mask (wall)", "mask_lens": "mask (lens)", "grid": "grid (wall)",
              "total": "total (wall)", "total_cpu": "total (cpu)"}
    for key, label in labels.items():
        print(f"{label:<14}{stats[key]['median_ms']:>8.2f} ({stats[key]['p90_ms']:.2f})")
    verdict = "meets" if stats["total"]["median_ms"] <= TARGET_MS else "misses"
    print(f"target: total <= {TARGET_MS:.0f} ms median ({verdict} it; process CPU time is the steadier figure "
          "on a busy machine)")
    lens_verdict = "meets" if lens_ratio <= LENS_TARGET_RATIO else "misses"
    model, coefficients = LENS
    print(f"lens: the mask update through a {model} lens (k1 = {coefficients[0]}), interleaved with the one "
          f"without, takes {lens_ratio:.2f}x its median (target <= {LENS_TARGET_RATIO}x; {lens_verdict} it)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"width": args.width, "height": args.height, "points": args.points, "rows": rows, "cols": cols,
                       "projection": args.projection, "robot": args.robot, **stats,
                       "lens": {"distortion_model": model, "distortion": list(coefficients)},
                       "lens_ratio": lens_ratio}, f, indent=1)
    return 0
