"""`ganav bench planner`: median replan time on a 200 x 200 costmap and the controller's step time.

The costmap is synthetic (seeded): graded terrain costs, unknown patches, a pond and scattered
obstacles, the robot at the centre, goals inside and beyond the window. A replan is what the node
does per costmap and goal: inflate and price the grid, search, smooth. One thread (OpenCV pinned).
"""
from __future__ import annotations

import json
import time

import cv2
import numpy as np

from ..errors import GanavError


def add_arguments(p) -> None:
    p.add_argument("--robot", default="jackal")
    p.add_argument("--size", type=int, default=200, help="cells per side (default 200)")
    p.add_argument("--resolution", type=float, default=0.1, help="metres per cell (default 0.1)")
    p.add_argument("--repeats", type=int, default=30, help="timed calls per figure (default 30)")
    p.add_argument("--seed", type=int, default=0)


def synthetic_costmap(size: int, resolution: float, seed: int):
    """A robot-centred CostGrid with terrain, unknown cells, a pond and obstacles."""
    from ..grid import CostGrid

    rng = np.random.default_rng(seed)
    coarse = rng.random((max(2, size // 20), max(2, size // 20))).astype(np.float32)
    terrain = cv2.resize(coarse, (size, size), interpolation=cv2.INTER_CUBIC)
    data = (np.clip(terrain, 0, 1) * 60).astype(np.int8)
    data[rng.random((size, size)) < 0.1] = -1
    yy, xx = np.mgrid[:size, :size]
    data[np.hypot(yy - size * 0.7, (xx - size * 0.6) * 0.6) < size * 0.12] = 100  # pond
    for _ in range(size // 4):
        r, c = rng.integers(0, size, 2)
        cv2.circle(data, (int(c), int(r)), int(rng.integers(1, 4)), 100, -1)
    centre = size // 2
    data[centre - 5 : centre + 6, centre - 5 : centre + 6] = 0  # the robot's own spot
    half = size * resolution / 2
    return CostGrid(data, resolution, -half, -half)


def _stats(values) -> dict:
    a = np.asarray(values) * 1e3
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)), "min_ms": float(a.min())}


def run(args) -> int:
    from ..planner import DwaController, load_planner_config, plan_path, prepare_grid
    from ..robots import load_robot

    if args.size < 20 or args.repeats <= 0 or args.resolution <= 0:
        raise GanavError("bench planner: --size must be at least 20, --repeats and --resolution positive")
    cv2.setNumThreads(1)
    profile = load_robot(args.robot)
    config = load_planner_config(args.robot)
    grid = synthetic_costmap(args.size, args.resolution, args.seed)
    half = args.size * args.resolution / 2
    goals = {"in_window": (0.9 * half, 0.85 * half), "beyond_window": (8 * half, 3 * half)}
    rows = {}
    plans = {}
    for name, goal in goals.items():
        prepare_s, search_s, total_s = [], [], []
        for _ in range(args.repeats + 1):
            t0 = time.perf_counter()
            pgrid = prepare_grid(grid, config.search, profile)
            t1 = time.perf_counter()
            plan = plan_path(pgrid, (0.0, 0.0), goal, config.search)
            t2 = time.perf_counter()
            prepare_s.append(t1 - t0)
            search_s.append(t2 - t1)
            total_s.append(t2 - t0)
        if not plan.ok:
            raise GanavError(f"bench planner: no path on the synthetic costmap ({plan.detail})")
        plans[name] = (pgrid, plan)
        rows[name] = {"replan": _stats(total_s[1:]), "prepare": _stats(prepare_s[1:]),
                      "search_and_smooth": _stats(search_s[1:]), "path_points": len(plan.path),
                      "path_length_m": plan.length}
    pgrid, plan = plans["in_window"]
    controller = DwaController(config.controller, profile)
    heading = float(np.arctan2(plan.path[5, 1] - plan.path[0, 1], plan.path[5, 0] - plan.path[0, 0]))
    step_s = []
    for _ in range(args.repeats * 10 + 1):
        t0 = time.perf_counter()
        command = controller.command(pgrid, (0.0, 0.0, heading), (0.3, 0.0), plan.path, plan.target)
        step_s.append(time.perf_counter() - t0)
    samples = command.samples
    controller_stats = _stats(step_s[1:])
    print(f"Planner on a {args.size}x{args.size} costmap at {args.resolution} m ({args.robot}), one thread, "
          f"{args.repeats} replans each; median (p90) ms")
    print(f"{'goal':<15}{'replan':>14}{'inflate':>14}{'search+smooth':>16}{'path m':>9}")
    for name, r in rows.items():
        cells = [f"{r[k]['median_ms']:.1f} ({r[k]['p90_ms']:.1f})" for k in ("replan", "prepare", "search_and_smooth")]
        print(f"{name:<15}{cells[0]:>14}{cells[1]:>14}{cells[2]:>16}{r['path_length_m']:>9.1f}")
    print(f"controller step: {controller_stats['median_ms']:.2f} ms median ({controller_stats['p90_ms']:.2f} p90), "
          f"{samples} (v, w) samples x {len(controller.times)} rollout steps")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"robot": args.robot, "size": args.size, "resolution": args.resolution, "replan": rows,
                       "controller_step": controller_stats, "samples": samples,
                       "rollout_steps": len(controller.times)}, f, indent=1)
    return 0
