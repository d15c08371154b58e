"""`ganav bench NAME`: benchmark commands that print figures (speed is never asserted in tests).

Each benchmark is a module `ganav_core.bench.NAME` with `add_arguments(parser)` and `run(args) -> int`.
"""
from __future__ import annotations

import importlib

# name -> one-line help; the module ganav_core.bench.<name> implements it.
BENCHMARKS = {
    "sim": "ms per camera frame (640x480) and per LiDAR scan of the synthetic sensors, one thread",
    "model": "img/s per variant, torch eager vs onnxruntime, interleaved",
    "segmentation": "the Segmenter per variant and backend at the node's input size, interleaved",
    "precision": "the shipped checkpoint's graph in fp32, int8 and fp16: frames/s interleaved, held-out mIoU",
    "profile": "per-operator onnxruntime time of each variant's graph, and where the GA head's time goes",
    "costmap": "ms per costmap update: a 640x480 group mask plus a 30k-point scan into a 200x200 grid, one thread",
    "planner": "median replan time on a 200x200 costmap and the controller step time, one thread",
    "paper": "the paper's comparison tables: train every row of a plan alike, then score and tabulate them",
    "nav": "the paper's navigation table: closed-loop trials per scenario and planner (success, roughness, ...)",
    "all": "every speed figure (model, segmentation, stack latency over DDS, costmap, planner, sim, replay) "
           "as one report",
}


def register(sub) -> None:
    parser = sub.add_parser("bench", help="benchmarks that print speed figures")
    bench_sub = parser.add_subparsers(dest="benchmark", metavar="NAME", required=True)
    for name, help_text in BENCHMARKS.items():
        module = importlib.import_module(f"ganav_core.bench.{name}")
        p = bench_sub.add_parser(name, help=help_text)
        module.add_arguments(p)
        p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
        p.set_defaults(func=module.run)
