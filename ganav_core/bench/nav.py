"""`ganav bench nav`: the paper's navigation table in the synthetic worlds, closed loop in the core.

    ganav bench nav --scenarios walkway trail dirt_road off_road --trials 10 --robot jackal \
        --workers 2 --json out/nav/nav.json --out out/nav

Each trial (scenario, seed) is driven by every planner: elevation only (TERP-like), GA-Nav
segmentation + elevation (the shipped checkpoint, or --checkpoint), ground truth + elevation
(the upper bound) and SegFormer-B0 + elevation (the shipped SegFormer-B0, trained like the GA-Nav one, or
--segformer-checkpoint). Prints the table in
the paper's layout beside the paper's figures, the acceptance checks (GA-Nav against elevation only and
ground truth, nav_bench/report.py TARGETS) and each failed trial's cause (nav_bench/failures.py), and writes
the JSON, one PNG of trajectories per scenario and one picture per failed trial (OUT/failures/).
"""
from __future__ import annotations

import platform
import time
from pathlib import Path

from ..errors import GanavError

NO_SEGFORMER = "no trained segformer-b0 checkpoint is installed (pass --segformer-checkpoint to add it)"


def add_arguments(p) -> None:
    from ..nav_bench.config import PLANNERS
    from ..sim.world import SCENARIOS

    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), metavar="S",
                   help=f"scenarios (default all: {' '.join(SCENARIOS)})")
    p.add_argument("--trials", type=int, default=3, help="trials per scenario, seeds --seed .. --seed+N-1 (default 3)")
    p.add_argument("--seed", type=int, default=1, help="first seed (default 1)")
    p.add_argument("--robot", default="jackal", help="jackal or husky (or a robot file)")
    p.add_argument("--planners", nargs="+", metavar="P", default=None,
                   help=f"of {', '.join(PLANNERS)} (default: all four; segformer only where its checkpoint exists)")
    p.add_argument("--checkpoint", default=None, help="GA-Nav checkpoint (default: the shipped one)")
    p.add_argument("--segformer-checkpoint", default=None,
                   help="segformer-b0 checkpoint (default: the shipped one, trained like the GA-Nav checkpoint)")
    p.add_argument("--truth-grouping", default=None, metavar="NAME|FILE",
                   help="RUGD grouping the ground-truth planner drives on (default: the GA-Nav checkpoint's)")
    p.add_argument("--backend", choices=["onnxruntime", "torch"], default="onnxruntime")
    p.add_argument("--threads", type=int, default=1, help="inference threads per worker (default 1)")
    p.add_argument("--workers", type=int, default=1, help="trial processes in parallel (default 1)")
    p.add_argument("--projection", choices=["flat", "elevation"], default=None,
                   help="costmap mask projection (default: params/costmap.yaml's)")
    p.add_argument("--camera-size", nargs=2, type=int, default=None, metavar=("W", "H"),
                   help="camera frames in pixels; the segmenter's network input is the same size, so frames are "
                        "never resized (default 320 240: the node's 2-core setting; 640 480 is the shipped "
                        "checkpoint's own input, ~4x the segmentation and rendering time)")
    p.add_argument("--camera-rate", type=float, default=5.0, help="Hz of segmentation and mask updates (default 5)")
    p.add_argument("--latency", default="0", metavar="measured|SECONDS",
                   help="compute time in the loop: 0 (default: the world waits for each mask and command), "
                        "measured (a mask takes effect the segmentation's wall time after its frame, a command "
                        "the planner's wall time after its inputs), or a fixed delay in seconds from each frame to "
                        "its mask going into the costmap")
    p.add_argument("--goal-fraction", type=float, default=1.0,
                   help="goal at this fraction of the expert route (default 1: the world's goal)")
    p.add_argument("--out", default=None, help="folder for the trajectory PNGs (default: the --json file's, or none)")
    p.add_argument("--markdown", default=None, help="also write the table as markdown to this file")
    p.add_argument("--quiet", action="store_true", help="no line per trial")


def build_run_inputs(args):
    """(planners, segmenter specs, TrialConfig, note for a missing segformer, truth grouping) from the arguments."""
    from ..config import load_config
    from ..inference import SHIPPED_SEGFORMER_CHECKPOINT, default_checkpoint
    from ..nav_bench.config import ELEVATION, GANAV, PLANNERS, SEGFORMER, TRUTH, TrialConfig
    from ..nav_bench.runner import SegmenterSpec, check_choices

    segformer = args.segformer_checkpoint or (SHIPPED_SEGFORMER_CHECKPOINT if SHIPPED_SEGFORMER_CHECKPOINT.is_file()
                                              else None)
    planners = args.planners or [p for p in PLANNERS if p != SEGFORMER or segformer]
    check_choices(args.scenarios, planners, args.trials, args.workers)
    if args.threads < 1:
        raise GanavError("--threads must be at least 1")
    size = {"camera_width": args.camera_size[0], "camera_height": args.camera_size[1]} if args.camera_size else {}
    config = load_config(TrialConfig, {**size, "camera_rate": args.camera_rate, "projection": args.projection,
                                       "goal_route_fraction": args.goal_fraction, **latency_settings(args.latency)},
                         where="bench nav")
    specs = {}
    for planner, path in ((GANAV, args.checkpoint), (SEGFORMER, segformer)):
        if planner not in planners:
            continue
        if path is None:
            if planner == SEGFORMER:
                raise GanavError(f"--planners segformer: {NO_SEGFORMER}")
            path = default_checkpoint()
        specs[planner] = SegmenterSpec(str(path), args.backend, args.threads,
                                       input_size=(config.camera_height, config.camera_width))
    missing = NO_SEGFORMER if segformer is None else None  # a row left out by choice needs no note
    # The truth planner drives on that grouping; elevation only is scored by it (selection by group).
    grouped = TRUTH in planners or ELEVATION in planners
    return planners, specs, config, missing, truth_grouping(args) if grouped else None


def latency_settings(value: str) -> dict:
    """--latency measured|SECONDS -> TrialConfig's latency and latency_s."""
    if str(value).strip().lower() == "measured":
        return {"latency": "measured"}
    try:
        seconds = float(value)
    except ValueError:
        raise GanavError(f"--latency must be 'measured' or seconds (0 .. 5), got {value!r}") from None
    if not 0.0 <= seconds <= 5.0:
        raise GanavError(f"--latency must be 'measured' or seconds (0 .. 5), got {value!r}")
    return {"latency": "fixed", "latency_s": seconds} if seconds > 0 else {"latency": "none"}


def latency_text(config) -> str:
    if config.latency == "measured":
        return "measured (masks after the segmentation's wall time, commands after the planner's)"
    if config.latency == "fixed":
        return f"{config.latency_s:g} s from each frame to its mask"
    return "none (the world waits for each mask and command)"


def truth_grouping(args):
    """--truth-grouping, or else the GA-Nav checkpoint's grouping: the truth row is its upper bound."""
    from ..checkpoint import load_checkpoint
    from ..groups import Grouping, load_grouping
    from ..inference import default_checkpoint

    # A grouping of another dataset than RUGD is refused by run_benchmark.
    if args.truth_grouping:
        return load_grouping(args.truth_grouping)
    path = args.checkpoint or default_checkpoint()
    if not Path(path).is_file():
        raise GanavError(f"{path}: checkpoint not found (its grouping is the truth planner's)")
    meta = load_checkpoint(path).meta
    if "grouping" not in meta:
        raise GanavError(f"{path}: the checkpoint names no grouping; pass --truth-grouping")
    return Grouping.from_metadata(meta["grouping"])


def run(args) -> int:
    from ..nav_bench.report import (
        format_failure_causes,
        format_failure_causes_markdown,
        format_markdown,
        format_outcomes,
        format_table,
        format_targets,
        summarise,
        write_failure_pngs,
        write_json,
        write_trajectory_pngs,
    )
    from ..nav_bench.runner import run_benchmark

    planners, specs, config, missing, truth = build_run_inputs(args)

    def progress(done: int, total: int, r) -> None:
        if not args.quiet:
            print(f"[{done}/{total}] {r.scenario} seed {r.seed} {r.planner}: {r.outcome} after {r.sim_time_s:.0f} s "
                  f"sim, {r.path_length_m:.0f} m, selection {100 * r.selection:.0f} % "
                  f"(by group {100 * r.group_selection:.0f} %), {r.wall_time_s:.0f} s wall",
                  flush=True)

    started = time.strftime("%Y-%m-%d %H:%M")
    run_ = run_benchmark(args.scenarios, args.trials, args.robot, planners, specs, config, args.seed, args.workers,
                         progress, truth)
    summary = summarise(run_)
    print(f"\nNavigation in the synthetic worlds: {args.robot}, {args.trials} trials per scenario (seeds {args.seed}.."
          f"{args.seed + args.trials - 1}), camera {config.camera_width}x{config.camera_height} at "
          f"{config.camera_rate:g} Hz, LiDAR {config.lidar_rate:g} Hz"
          + (f"; ground truth grouped by {truth.name}" if truth else "") + f"; latency {latency_text(config)}")
    print(format_table(run_, summary, missing))
    print(format_outcomes(run_, summary) + "\n")
    print(format_failure_causes(run_) + "\n")
    print(format_targets(summary))
    per_trial = {p: summary["overall"][p]["wall_time_per_trial_s"] for p in planners}
    print("wall time per trial: " + ", ".join(f"{p} {v:.0f} s" for p, v in per_trial.items() if v is not None)
          + f"; the run took {run_.wall_time_s:.0f} s with {args.workers} worker(s)")
    out = Path(args.out) if args.out else (Path(args.json).parent if args.json else None)
    extra = {"started": started, "machine": machine_description(), "missing_segformer": missing}
    if out is not None:
        for path in write_trajectory_pngs(out, run_):
            print(f"wrote {path}")
        failures = write_failure_pngs(out, run_)
        if failures:
            print(f"wrote {len(failures)} failure picture(s) to {out / 'failures'}")
    if args.json:
        write_json(Path(args.json), run_, summary, extra)
        print(f"wrote {args.json}")
    if args.markdown:
        Path(args.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(args.markdown).write_text(format_markdown(run_, summary, missing) + "\n\n" + format_targets(summary)
                                       + "\n\n```\n" + format_outcomes(run_, summary) + "\n```\n\n"
                                       + format_failure_causes_markdown(run_) + "\n")
        print(f"wrote {args.markdown}")
    return 0


def machine_description() -> str:
    from .machine import cpu_model, usable_cores

    return (f"{cpu_model()}, {usable_cores()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")
