"""`ganav sim dataset|preview`: synthetic training data in the RUGD layout, and documentation pictures."""
from __future__ import annotations

import json
import sys


def register(sub) -> None:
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
    p.set_defaults(func=_dataset)

    p = sim_sub.add_parser("preview", help="write a rendered frame, its ground-truth overlay and a top-down map")
    p.add_argument("--out", required=True, help="output folder for the PNG files")
    p.add_argument("--scenario", default="trail", choices=SCENARIOS)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--robot", default="jackal", help="robot name (params/robots) or robot file")
    p.add_argument("--distance", type=float, help="metres along the expert route for the frame "
                   "(default: the view showing the most water)")
    p.set_defaults(func=_preview)


def _dataset(args) -> int:
    from ..sim.dataset import write_dataset
    from ..sim.world import SCENARIOS

    def progress(done: int, total: int) -> None:
        if done % 50 == 0 or done == total:
            print(f"  {done}/{total} frames", file=sys.stderr)

    report = write_dataset(args.out, args.n, args.seed, scenarios=tuple(args.scenario or SCENARIOS),
                           width=args.width, height=args.height, frames_per_world=args.frames_per_world,
                           progress=progress)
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
