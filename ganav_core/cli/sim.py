"""`ganav sim dataset|preview|routes`: synthetic training data in the RUGD layout, documentation
pictures, and whether a world is passable for a robot at all."""
from __future__ import annotations

import json
import sys


def register(sub) -> None:
    from ..sim.shift import SHIFT_KINDS
    from ..sim.world import SCENARIOS

    parser = sub.add_parser("sim", help="synthetic worlds: training images, previews")
    sim_sub = parser.add_subparsers(dest="sim_command", metavar="ACTION", required=True)

    p = sim_sub.add_parser("dataset", help="render image/label pairs in the RUGD directory layout")
    p.add_argument("--out", required=True, help="output folder (new or empty)")
    p.add_argument("--n", type=int, required=True, help="number of frames in all")
    p.add_argument("--seed", type=int, required=True, help="seed of the worlds and views")
    p.add_argument("--scenario", action="append", choices=SCENARIOS,
                   help="only this scenario (repeatable); default: all four in turn")
    p.add_argument("--width", type=int, default=688, help="image width (RUGD: 688)")
    p.add_argument("--height", type=int, default=550, help="image height (RUGD: 550)")
    p.add_argument("--frames-per-world", type=int, default=20, help="views of each generated world")
    p.add_argument("--shift", nargs="*", metavar="KIND",
                   help="a held-out set: looks and camera effects outside the training ranges, labels and poses "
                        f"as without; kinds {', '.join(SHIFT_KINDS)} (no kind named: all)")
    p.add_argument("--looks", choices=("standard", "wide"), default="standard",
                   help="wide: lighting, skies, haze, exposure and colours vary more than the standard worlds' and "
                        "stop short of --shift's ranges (a training set); labels and poses as standard")
    p.set_defaults(func=_dataset)

    p = sim_sub.add_parser("preview", help="write a rendered frame, its ground-truth overlay and a top-down map")
    p.add_argument("--out", required=True, help="output folder for the PNG files")
    p.add_argument("--scenario", default="trail", choices=SCENARIOS)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--robot", default="jackal", help="robot name (params/robots) or robot file")
    p.add_argument("--distance", type=float, help="metres along the expert route for the frame "
                   "(default: the view showing the most water)")
    p.set_defaults(func=_preview)

    p = sim_sub.add_parser("routes", help="whether each world has a route from start to goal for the robot, by the "
                                          "stack's own terrain and obstacle rules, with the whole world known")
    p.add_argument("--scenario", action="append", choices=SCENARIOS,
                   help="this scenario (repeatable); default: all four")
    p.add_argument("--seeds", type=int, nargs=2, default=(1, 10), metavar=("FIRST", "LAST"),
                   help="world seeds, inclusive (default 1 10: the navigation table's)")
    p.add_argument("--robot", default="jackal", help="robot name (params/robots) or robot file")
    p.add_argument("--grouping", metavar="NAME|FILE",
                   help="grouping whose group costs price the least-cost route (default: the shipped checkpoint's, "
                        "as the navigation benchmark's ground-truth planner)")
    p.add_argument("--json", metavar="FILE", help="also write the checks as JSON")
    p.set_defaults(func=_routes)


def _routes(args) -> int:
    import math
    from dataclasses import asdict
    from pathlib import Path

    from ..errors import GanavError
    from ..groups.grouping import load_grouping
    from ..nav_bench.routes import full_knowledge_route
    from ..sim.scenarios import make_world
    from ..sim.world import SCENARIOS

    first, last = args.seeds
    if first < 0 or last < first:
        raise GanavError(f"--seeds: want 0 <= FIRST <= LAST, got {first} {last}")
    grouping = load_grouping(args.grouping) if args.grouping else _shipped_grouping()
    rows = []
    for scenario in args.scenario or SCENARIOS:
        found, selections = 0, []
        for seed in range(first, last + 1):
            check = full_knowledge_route(make_world(scenario, seed), args.robot, grouping)
            found += check.exists
            route = f"route {check.length_m:.1f} m" if check.exists else "no route"
            cheapest = ""
            if check.exists and math.isfinite(check.least_cost_selection):
                selections.append(check.least_cost_selection)
                cheapest = (f"; least-cost route {check.least_cost_length_m:.1f} m, "
                            f"{100 * check.least_cost_selection:.1f} % on the most navigable surface")
            print(f"{scenario} seed {seed}: {route} (straight {check.straight_m:.1f} m){cheapest}; terrain too steep "
                  f"or stepped {100 * check.terrain_lethal:.1f} %, blocked {100 * check.blocked:.1f} % of the world",
                  flush=True)
            rows.append({"scenario": scenario, "seed": seed, **asdict(check)})
        mean = f"; least-cost selection {100 * sum(selections) / len(selections):.1f} % mean" if selections else ""
        print(f"{scenario}: {found} of {last - first + 1} worlds have a route for {args.robot}{mean}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"robot": args.robot, "grouping": grouping.name, "worlds": rows},
                                              indent=1, allow_nan=True))
    return 0


def _shipped_grouping():
    from ..checkpoint import load_checkpoint
    from ..groups.grouping import Grouping
    from ..inference import default_checkpoint

    return Grouping.from_metadata(load_checkpoint(default_checkpoint()).meta["grouping"])


def _dataset(args) -> int:
    from ..sim.dataset import write_dataset
    from ..sim.shift import SHIFT_KINDS
    from ..sim.world import SCENARIOS

    def progress(done: int, total: int) -> None:
        if done % 50 == 0 or done == total:
            print(f"  {done}/{total} frames", file=sys.stderr)

    report = write_dataset(args.out, args.n, args.seed, scenarios=tuple(args.scenario or SCENARIOS),
                           width=args.width, height=args.height, frames_per_world=args.frames_per_world,
                           progress=progress, shift=SHIFT_KINDS if args.shift == [] else args.shift,
                           looks=args.looks)
    if report.skipped:
        print(f"{args.out} already holds this dataset; nothing to do")
    else:
        print(json.dumps({"out": str(report.out), "frames": report.frames}))
    return 0


def _preview(args) -> int:
    from ..errors import GanavError
    from ..sim.preview import write_preview

    if args.seed < 0:
        raise GanavError(f"--seed must be a non-negative integer, got {args.seed}")
    files = write_preview(args.out, args.scenario, args.seed, args.robot, args.distance)
    print(json.dumps(files))
    return 0
