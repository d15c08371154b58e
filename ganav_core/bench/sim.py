"""`ganav bench sim`: milliseconds per camera frame and per LiDAR scan of the synthetic sensors.

The robot drives the expert route of each scenario; frames and scans are timed one by one with
one thread (OpenCV and BLAS pinned to one), and both wall-clock and process CPU time are
printed, the latter being the steadier figure on a busy machine. Targets: 50 ms per 640x480
frame and 30 ms per scan, so closed-loop runs can hold 10 Hz.
"""
from __future__ import annotations

import json
import time

import numpy as np

from ..errors import GanavError

CAMERA_TARGET_MS = 50.0
LIDAR_TARGET_MS = 30.0


def add_arguments(p) -> None:
    from ..sim.world import SCENARIOS

    p.add_argument("--scenario", nargs="+", default=list(SCENARIOS), choices=SCENARIOS, metavar="S")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--robot", default="jackal")
    p.add_argument("--frames", type=int, default=15, help="frames and scans timed per scenario (default 15)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--runs", type=int, default=1,
                   help="timed passes over the poses (default 1); several show how much a busy machine varies")


def _one_thread() -> None:
    import cv2

    cv2.setNumThreads(1)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # numpy's element-wise work is single-threaded anyway
        pass


def _stats(values: list[float]) -> dict:
    a = np.asarray(values) * 1e3
    return {"median_ms": float(np.median(a)), "mean_ms": float(a.mean()), "min_ms": float(a.min()),
            "p90_ms": float(np.percentile(a, 90))}


def run(args) -> int:
    from ..robots import CameraSpec, load_robot
    from ..sim.camera import CameraRenderer
    from ..sim.expert import expert_route
    from ..sim.lidar import Lidar
    from ..sim.preview import pose_on_route
    from ..sim.scenarios import make_world

    if args.frames <= 0 or args.runs <= 0 or args.width < 16 or args.height < 16:
        raise GanavError("bench sim: --frames and --runs must be positive and the image at least 16x16")
    _one_thread()
    profile = load_robot(args.robot)
    spec = CameraSpec(width=args.width, height=args.height, horizontal_fov_deg=profile.camera.horizontal_fov_deg)
    rows = []
    for scenario in args.scenario:
        world = make_world(scenario, args.seed)
        path = expert_route(world, profile)
        camera = CameraRenderer(world, spec, profile.camera_mount)
        lidar = Lidar(world, profile.lidar, profile.lidar_mount, seed=args.seed)
        poses = [pose_on_route(world, path, d, profile.footprint_half_x, profile.footprint_half_y)
                 for d in np.linspace(2.0, max(3.0, min(60.0, len(path) * 0.25 - 2.0)), args.frames)]
        camera.render(poses[0])  # warm-up: caches, page faults
        lidar.scan(poses[0])
        timing = {"camera_wall": [], "camera_cpu": [], "lidar_wall": [], "lidar_cpu": []}
        points = []
        run_medians = []  # camera cpu median of each pass
        for _ in range(args.runs):
            for pose in poses:
                w0, c0 = time.perf_counter(), time.process_time()
                camera.render(pose)
                w1, c1 = time.perf_counter(), time.process_time()
                points.append(len(lidar.scan(pose)))
                w2, c2 = time.perf_counter(), time.process_time()
                timing["camera_wall"].append(w1 - w0)
                timing["camera_cpu"].append(c1 - c0)
                timing["lidar_wall"].append(w2 - w1)
                timing["lidar_cpu"].append(c2 - c1)
            run_medians.append(float(np.median(timing["camera_cpu"][-len(poses):])) * 1e3)
        rows.append({"scenario": scenario, "obstacles": len(world.obstacles), "points_per_scan": float(np.mean(points)),
                     "camera_cpu_run_medians_ms": run_medians, **{k: _stats(v) for k, v in timing.items()}})
    print(f"Synthetic sensors, one thread: camera {args.width}x{args.height}, LiDAR {profile.lidar.beams} beams "
          f"x {int(round(360 / profile.lidar.azimuth_step_deg))} azimuths; {args.frames} poses per scenario, "
          f"median (p90) ms" + (f", {args.runs} passes" if args.runs > 1 else ""))
    print(f"{'scenario':<11}{'camera wall':>14}{'camera cpu':>14}{'lidar wall':>14}{'lidar cpu':>14}{'points':>9}")
    for r in rows:
        columns = ("camera_wall", "camera_cpu", "lidar_wall", "lidar_cpu")
        cells = [f"{r[k]['median_ms']:.1f} ({r[k]['p90_ms']:.0f})" for k in columns]
        print(f"{r['scenario']:<11}" + "".join(f"{c:>14}" for c in cells) + f"{r['points_per_scan']:>9.0f}")
    if args.runs > 1:
        for r in rows:
            spread = r["camera_cpu_run_medians_ms"]
            print(f"{r['scenario']:<11}camera cpu median of each pass: " + ", ".join(f"{m:.1f}" for m in spread))
    camera_cpu = float(np.median([r["camera_cpu"]["median_ms"] for r in rows]))
    lidar_cpu = float(np.median([r["lidar_cpu"]["median_ms"] for r in rows]))
    print(f"targets: camera <= {CAMERA_TARGET_MS:.0f} ms (cpu median {camera_cpu:.1f}), "
          f"LiDAR <= {LIDAR_TARGET_MS:.0f} ms (cpu median {lidar_cpu:.1f})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"width": args.width, "height": args.height, "robot": args.robot, "rows": rows,
                       "camera_cpu_median_ms": camera_cpu, "lidar_cpu_median_ms": lidar_cpu}, f, indent=1)
    return 0
