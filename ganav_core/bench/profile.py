"""`ganav bench profile`: where each variant's onnxruntime time goes, per operator type and per part of
the network (backbone, decode head and, inside the GA head, fusion, attention, merge), from
onnxruntime's own per-node profile. The shares tell which part a faster graph has to change."""
from __future__ import annotations

import json
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from ..errors import GanavError
from ..export import INPUT_NAME, export_onnx
from ..model import VARIANTS, build_model

# Node-name prefixes (the exporter names nodes after module paths) -> the part of the network.
PARTS = (
    ("/backbone/", "backbone"),
    ("/decode_head/attention/", "head: attention"),
    ("/decode_head/attention_proj", "head: attention"),
    ("/decode_head/stage_convs", "head: per-stage convs + resizes"),
    ("/decode_head/linear_projections", "head: per-stage convs + resizes"),
    *((f"/decode_head/{op}", "head: per-stage convs + resizes")
      for op in ("Resize", "Gather", "MatMul", "Mul", "Add", "Sub")),
    ("/decode_head/Concat", "head: fusion conv"),
    ("/decode_head/fuse", "head: fusion conv"),
    ("/decode_head/linear_fuse", "head: fusion conv"),
    ("/decode_head/activation", "head: fusion conv"),  # SegFormer's fusion conv, fused into its ReLU
    ("/decode_head/merge", "head: merge conv"),
    ("/decode_head/", "head: other"),
)


def add_arguments(p) -> None:
    p.add_argument("--variant", nargs="+", default=["ganav-r16", "segformer-b0"], choices=VARIANTS, metavar="V")
    p.add_argument("--size", nargs=2, type=int, default=[300, 375], metavar=("H", "W"))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--runs", type=int, default=10, help="profiled runs after 3 warm-up runs (default 10)")
    p.add_argument("--top", type=int, default=12, help="operator types and nodes listed (default 12)")


def part_of(node_name: str) -> str:
    """Which part of the network an onnxruntime node belongs to, from its name (fused nodes keep the
    name of one of their inputs, and layout reorders onnxruntime inserts have none: "other")."""
    for prefix, part in PARTS:
        if prefix in node_name:
            return part
    return "other (layout reorders, final resize)"


def profile_graph(path: Path, size: tuple[int, int], threads: int, runs: int, prefix: Path) -> dict:
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads, options.inter_op_num_threads = threads, 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.enable_profiling, options.profile_file_prefix = True, str(prefix)
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    x = np.random.default_rng(0).standard_normal((1, 3, *size)).astype(np.float32)
    for _ in range(3):
        session.run(None, {INPUT_NAME: x})
    start = time.perf_counter()
    for _ in range(runs):
        session.run(None, {INPUT_NAME: x})
    wall_ms = (time.perf_counter() - start) / runs * 1e3
    events = json.loads(Path(session.end_profiling()).read_text())
    nodes = [e for e in events if e.get("cat") == "Node" and e["name"].endswith("_kernel_time")]
    by_op, by_part, by_node = Counter(), Counter(), Counter()
    for e in nodes:
        name, op = e["name"][: -len("_kernel_time")], e["args"]["op_name"]
        by_op[op] += e["dur"]
        by_part[part_of(name)] += e["dur"]
        by_node[f"{name} ({op})"] += e["dur"]
    total_runs = runs + 3
    per_run = lambda c: {k: v / total_runs / 1e3 for k, v in c.most_common()}  # noqa: E731  us -> ms per run
    return {"wall_ms": wall_ms, "kernel_ms": sum(by_op.values()) / total_runs / 1e3, "by_op": per_run(by_op),
            "by_part": per_run(by_part), "by_node": per_run(by_node)}


def run(args) -> int:
    height, width = args.size
    if min(height, width, args.threads, args.runs, args.top) <= 0:
        raise GanavError("bench profile: --size, --threads, --runs and --top must be positive")
    torch.set_num_threads(args.threads)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for variant in args.variant:
            path = export_onnx(build_model(variant=variant, aux_heads=False).eval(), Path(tmp) / f"{variant}.onnx",
                               height, width)
            results[variant] = profile_graph(path, (height, width), args.threads, args.runs, Path(tmp) / variant)
    print(f"onnxruntime profile at {height} x {width} (H x W), {args.threads} threads, {args.runs} runs: "
          "ms per image (share of the kernel time)")
    for variant, r in results.items():
        total = r["kernel_ms"]
        print(f"\n{variant}: {r['wall_ms']:.1f} ms per image wall, {total:.1f} ms in kernels")
        for title, table in (("by part", r["by_part"]), ("by operator", r["by_op"]), ("slowest nodes", r["by_node"])):
            print(f"  {title}:")
            for name, ms in list(table.items())[: args.top]:
                print(f"    {name[:78]:<80}{ms:8.2f} ({100 * ms / total:4.1f} %)")
    if args.json:
        Path(args.json).write_text(json.dumps({"size": [height, width], "threads": args.threads, "runs": args.runs,
                                               "results": results}, indent=2))
    return 0
