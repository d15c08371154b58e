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

The node's Segmenter (the shipped GA-Nav-r16 on onnxruntime, 2 threads, network input 240 x 320 by
default) segments the synthetic camera's frames interleaved with the updates, on every core as the
node runs it, so the update reads as a share of the inference it follows: two frames per round, the
first right after the costmap's work (as in the node), the second back to back (the faster figure,
which the target uses). Target: the update's median at most half of the Segmenter's.
`--baseline DIR` adds the costmap of another checkout (a worktree of an earlier commit) to the
interleaving, for before and after.
"""
from __future__ import annotations

import json
import os
import time
from functools import partial

import numpy as np

from ..errors import GanavError

TARGET_MS = 15.0
SEGMENTER_TARGET_RATIO = 0.5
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
    p.add_argument("--segmenter", choices=["onnxruntime", "torch", "none"], default="onnxruntime",
                   help="backend of the Segmenter timed beside the updates (default onnxruntime; none: leave it out)")
    p.add_argument("--segmenter-size", nargs=2, type=int, default=[240, 320], metavar=("H", "W"),
                   help="the Segmenter's network input (default 240 320)")
    p.add_argument("--segmenter-threads", type=int, default=2)
    p.add_argument("--checkpoint", default=None, help="the Segmenter's checkpoint (default: the shipped one)")
    p.add_argument("--baseline", metavar="DIR", help="also time the costmap of the checkout at DIR (e.g. `git "
                   "worktree add /tmp/base HEAD` before a change), interleaved, and print the speed-up")


class _OneThread:
    """One OpenCV thread on one core for the costmap, as the target says; `released()` gives the
    Segmenter back every core and OpenCV's threads, as the node runs it."""

    def __init__(self) -> None:
        import cv2

        self._cv2 = cv2
        self.cv2_threads = cv2.getNumThreads()
        self.cores = os.sched_getaffinity(0) if hasattr(os, "sched_setaffinity") else None

    def pin(self) -> None:
        self._cv2.setNumThreads(1)  # the update has no BLAS products: numpy stays on one thread by itself
        if self.cores is not None:
            os.sched_setaffinity(0, {min(self.cores)})

    def release(self) -> None:
        self._cv2.setNumThreads(self.cv2_threads)
        if self.cores is not None:
            os.sched_setaffinity(0, self.cores)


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
    masks, scans, frames = [], [], []
    for pose in poses[:: max(1, len(poses) // 4)][:4]:  # a few distinct inputs, reused in turn
        rgb, classes = camera.render(pose)
        masks.append(groups_from_classes(classes))
        frames.append(rgb)
        scan = lidar.scan(pose)
        scans.append(np.resize(scan, (args.points, scan.shape[1])))  # tile/trim to exactly --points
    return poses, masks, scans, frames, spec


def run(args) -> int:
    if args.points <= 0 or args.updates <= 0 or args.width < 16 or args.height < 16:
        raise GanavError("bench costmap: --points and --updates must be positive and the image at least 16x16")
    if args.bump_radius is not None and not 0.0 <= args.bump_radius <= 5.0:
        raise GanavError(f"bench costmap: --bump-radius {args.bump_radius} is outside 0..5 m")
    if min(*args.segmenter_size, args.segmenter_threads) <= 0:
        raise GanavError("bench costmap: --segmenter-size and --segmenter-threads must be positive")
    threads = _OneThread()
    try:
        return _measure(args, threads)
    finally:
        threads.release()


def _segmenter(args, frame):
    """The node's Segmenter, built and run once before the costmap is pinned to one core: onnxruntime
    makes its threads at the first run, and they keep the cores of the thread that made them."""
    if args.segmenter == "none":
        return None
    from ..inference import Segmenter

    segmenter = Segmenter(args.checkpoint, backend=args.segmenter, input_size=tuple(args.segmenter_size),
                          threads=args.segmenter_threads)
    segmenter(frame)
    return segmenter


def _costmap(code, args, spec, lens: bool = False):
    """A costmap built by `code` (costmap, geometry and robots modules: this checkout's or a baseline's)."""
    costmap_module, geometry, robots = code
    bump = {} if args.bump_radius is None else {"bump_radius": args.bump_radius}
    config = costmap_module.CostmapConfig(robot=args.robot, size=args.size, resolution=args.resolution,
                                          projection=args.projection, **bump)
    from ..geometry import CameraModel

    c = CameraModel.from_spec(spec)
    camera = geometry.CameraModel(c.width, c.height, c.fx, c.fy, c.cx, c.cy, *(LENS if lens else ()))
    return costmap_module.Costmap(config, robot=robots.load_robot(args.robot), camera=camera)


def _code(repo: str | None):
    if repo is None:
        from .. import costmap, geometry, robots

        return costmap, geometry, robots
    from .baseline import baseline_module

    return tuple(baseline_module(repo, m) for m in ("costmap", "geometry", "robots"))


def _baseline_costmap(args, spec):
    try:
        return _costmap(_code(args.baseline), args, spec)
    except (AttributeError, ImportError, TypeError, ValueError) as exc:  # an API this benchmark does not know
        raise GanavError(f"--baseline {args.baseline}: its costmap cannot be built here ({exc})") from None


class _Timed:
    """Per-key lists of milliseconds, the first `warmup` rounds left out."""

    def __init__(self, warmup: int) -> None:
        self.warmup, self.round, self.ms = warmup, 0, {}

    def add(self, key: str, seconds: float) -> None:
        if self.round >= self.warmup:
            self.ms.setdefault(key, []).append(seconds * 1e3)

    def stats(self) -> dict:
        return {k: {"median_ms": float(np.median(v)), "p90_ms": float(np.percentile(v, 90))}
                for k, v in self.ms.items()}


def _update(costmap, scan, mask, stamp, pose, timed: _Timed, prefix: str = "") -> None:
    c0, t0 = time.process_time(), time.perf_counter()
    costmap.update_scan(scan, stamp, pose)
    t1 = time.perf_counter()
    costmap.update_mask(mask, stamp + 1, pose)
    t2 = time.perf_counter()
    costmap.grid()
    t3, c3 = time.perf_counter(), time.process_time()
    for key, value in (("scan", t1 - t0), ("mask", t2 - t1), ("grid", t3 - t2), ("total", t3 - t0),
                       ("total_cpu", c3 - c0)):
        timed.add(prefix + key, value)


def _measure(args, threads: _OneThread) -> int:
    from ..robots import load_robot

    profile = load_robot(args.robot)
    poses, masks, scans, frames, spec = _inputs(args, profile)
    segmenter = _segmenter(args, frames[0])
    code = _code(None)
    costmap, lensed = _costmap(code, args, spec), _costmap(code, args, spec, lens=True)
    baseline = _baseline_costmap(args, spec) if args.baseline else None
    threads.pin()
    stamp = 1_000_000_000
    timed = _Timed(warmup=3)  # the first three rounds warm caches up and are not counted

    def lens_update(scan, mask, stamp, pose) -> None:
        if args.projection == "elevation":  # the same heights to project onto (not timed)
            lensed.update_scan(scan, stamp, pose)
        start = time.perf_counter()
        lensed.update_mask(mask, stamp + 1, pose)
        timed.add("mask_lens", time.perf_counter() - start)

    def segment(frame) -> None:
        # Twice: the first frame finds caches and threads as the costmap left them (as in the node), the
        # second runs right after it (as a Segmenter benchmark times it, the faster figure).
        threads.release()
        for key in ("segmenter_after_update", "segmenter"):
            start = time.perf_counter()
            segmenter(frame)
            timed.add(key, time.perf_counter() - start)
        threads.pin()

    for i in range(args.updates + 3):
        timed.round = i
        pose = poses[i % len(poses)].matrix()
        inputs = (scans[i % len(scans)], masks[i % len(masks)], stamp, pose)
        steps = [partial(_update, costmap, *inputs, timed), partial(lens_update, *inputs)]
        if baseline is not None:
            steps.append(partial(_update, baseline, *inputs, timed, "baseline_"))
        if segmenter is not None:
            steps.append(partial(segment, frames[i % len(frames)]))
        # Alternate the order, so neither update always finds the caches warm.
        for step in (steps if i % 2 == 0 else steps[::-1]):
            step()
        stamp += 100_000_000
    stats = timed.stats()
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
    extra = {}
    if baseline is not None:
        extra["baseline"] = str(args.baseline)
        extra["speedup"] = stats["baseline_total"]["median_ms"] / max(stats["total"]["median_ms"], 1e-9)
        print(f"baseline (the checkout at {args.baseline}), interleaved: " + ", ".join(
            f"{key} {stats['baseline_' + key]['median_ms']:.2f}" for key in ("scan", "mask", "grid", "total"))
            + f" ms median; this checkout's update is {extra['speedup']:.2f}x as fast")
    if segmenter is not None:
        h, w = args.segmenter_size
        ratio = stats["total"]["median_ms"] / max(stats["segmenter"]["median_ms"], 1e-9)
        extra["segmenter_ratio"] = ratio
        extra["segmenter_spec"] = {"variant": segmenter.meta.get("variant"), "backend": args.segmenter,
                                   "input_size": [h, w], "threads": args.segmenter_threads}
        verdict = "meets" if ratio <= SEGMENTER_TARGET_RATIO else "misses"
        print(f"segmenter: {segmenter.meta.get('variant')} on {args.segmenter} at {h} x {w}, "
              f"{args.segmenter_threads} threads, interleaved: {stats['segmenter']['median_ms']:.1f} "
              f"({stats['segmenter']['p90_ms']:.1f}) ms back to back, "
              f"{stats['segmenter_after_update']['median_ms']:.1f} ms on a frame right after an update; "
              f"the update takes {ratio:.2f}x the back-to-back median (target <= {SEGMENTER_TARGET_RATIO}x; "
              f"{verdict} it)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"width": args.width, "height": args.height, "points": args.points, "rows": rows, "cols": cols,
                       "projection": args.projection, "robot": args.robot, **stats,
                       "lens": {"distortion_model": model, "distortion": list(coefficients)},
                       "lens_ratio": lens_ratio, **extra}, f, indent=1)
    return 0
