"""`ganav bench segmentation`: the Segmenter (preprocess, network, upsample, argmax) on 640 x 480 camera
frames at the node's input size, per variant and backend, measured interleaved; `--baseline DIR` adds
the same Segmenters from another checkout (a worktree of an earlier commit) to the interleaving."""
from __future__ import annotations

import contextlib
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from ..checkpoint import save_checkpoint
from ..errors import GanavError
from ..groups.grouping import load_grouping
from ..inference import Segmenter, shipped_input_size
from ..model import VARIANTS, build_model
from .baseline import sessions_that_sleep

INT8_BACKEND = "onnxruntime int8"
IDLE_GAP_S = 0.05  # after a frame, before the next: what threads that busy-wait burn meanwhile


def cpu_after_frame(segmenter, frame, samples: int = 5) -> float:
    """Median process CPU ms in the IDLE_GAP_S after a frame: idle threads that busy-wait for the next
    frame (onnxruntime's spinning, OpenMP's) take cores the rest of the stack needs."""
    spent = []
    for _ in range(samples):
        segmenter(frame)
        start = time.process_time()
        time.sleep(IDLE_GAP_S)
        spent.append((time.process_time() - start) * 1e3)
    return float(np.median(spent))


def add_arguments(p) -> None:
    p.add_argument("--variant", nargs="+", default=list(VARIANTS), choices=VARIANTS, metavar="V")
    p.add_argument("--backend", nargs="+", default=["torch", "onnxruntime"], choices=["torch", "onnxruntime"])
    p.add_argument("--size", nargs=2, type=int, default=None, metavar=("H", "W"),
                   help="network input size (default: the shipped checkpoint's, the node's default)")
    p.add_argument("--frame", nargs=2, type=int, default=[480, 640], metavar=("H", "W"), help="camera frame size")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--int8", nargs="*", default=[], choices=VARIANTS, metavar="V",
                   help="variants also timed with precision int8 (onnxruntime; the graph is built first, about "
                        "half a minute each), as backend 'onnxruntime int8'")
    p.add_argument("--spin-wait", action="store_true",
                   help="onnxruntime's idle threads busy-wait between operators and frames (the node's "
                        "spin_wait: true; the baseline's sessions then keep their own policy)")
    p.add_argument("--baseline", metavar="DIR", help="also time the Segmenter of the checkout at DIR (e.g. "
                   "`git worktree add /tmp/base HEAD` before a change), interleaved, and print the speed-ups")


def run(args) -> int:
    args.size = list(args.size or shipped_input_size())
    if min(*args.size, *args.frame, args.threads, args.rounds, args.iterations) <= 0:
        raise GanavError("bench segmentation: sizes, --threads, --rounds and --iterations must be positive")
    torch.set_num_threads(args.threads)
    frame = np.random.default_rng(0).integers(0, 256, (*args.frame, 3), dtype=np.uint8)
    meta = {"grouping": load_grouping("rugd_6").to_metadata(), "input_size": list(args.size)}
    segmenters = {}
    code = {"current": Segmenter}
    if args.baseline:
        from .baseline import baseline_module

        code["baseline"] = baseline_module(args.baseline, "inference").Segmenter
    with tempfile.TemporaryDirectory() as tmp:
        for variant in args.variant:
            ck = save_checkpoint(Path(tmp) / f"{variant}.pt", build_model(variant=variant, aux_heads=False), meta)
            for backend in args.backend:
                for which, segmenter_class in code.items():
                    # the baseline's sessions sleep too: interleaved sessions must not spin on each other's cores
                    policy = contextlib.nullcontext() if args.spin_wait else sessions_that_sleep()
                    extra = {"spin_wait": True} if args.spin_wait and which == "current" else {}
                    with policy:
                        segmenters[(variant, backend, which)] = segmenter_class(ck, backend=backend,
                                                                                threads=args.threads, **extra)
            if variant in args.int8:
                segmenters[(variant, INT8_BACKEND, "current")] = Segmenter(ck, backend="onnxruntime",
                                                                           threads=args.threads, precision="int8",
                                                                           spin_wait=args.spin_wait)
        latencies = {key: [] for key in segmenters}
        for seg in segmenters.values():
            seg(frame)  # warm-up (and the ONNX export)
        for _ in range(args.rounds):
            for key, seg in segmenters.items():
                for _ in range(args.iterations):
                    start = time.perf_counter()
                    seg(frame)
                    latencies[key].append(time.perf_counter() - start)
        cpu_after = {key: cpu_after_frame(seg, frame) for key, seg in segmenters.items()}
    rows = []
    for (variant, backend, which), values in latencies.items():
        ms = np.asarray(values) * 1e3
        row = {"variant": variant, "backend": backend, "img_per_s": 1.0 / statistics.median(values),
               "latency_median_ms": float(np.median(ms)), "latency_p95_ms": float(np.percentile(ms, 95)),
               "cpu_after_ms": cpu_after[(variant, backend, which)]}
        if args.baseline:
            row["code"] = which
        rows.append(row)
    if args.baseline:
        base = {(r["variant"], r["backend"]): r["img_per_s"] for r in rows if r["code"] == "baseline"}
        for r in rows:
            # int8 against the earlier code's fp32 onnxruntime: what a user of that code ran
            against = "onnxruntime" if r["backend"] == INT8_BACKEND else r["backend"]
            r["speedup_over_baseline"] = r["img_per_s"] / base[(r["variant"], against)]
    print(f"Segmenter on {args.frame[1]}x{args.frame[0]} frames, network input {args.size[0]} x {args.size[1]} "
          f"(H x W), {args.threads} threads, {args.rounds} interleaved rounds x {args.iterations} frames"
          + (f"; baseline: the checkout at {args.baseline}" if args.baseline else ""))
    print(f"{'variant':<14}{'backend':<18}{'code':<10}{'img/s':>8}{'median ms':>11}{'p95 ms':>9}{'cpu after':>11}"
          + (f"{'x baseline':>12}" if args.baseline else ""))
    for r in rows:
        print(f"{r['variant']:<14}{r['backend']:<18}{r.get('code', 'current'):<10}{r['img_per_s']:>8.1f}"
              f"{r['latency_median_ms']:>11.1f}{r['latency_p95_ms']:>9.1f}{r['cpu_after_ms']:>11.1f}"
              + (f"{r['speedup_over_baseline']:>12.2f}" if args.baseline else ""))
    if args.json:
        Path(args.json).write_text(json.dumps({"input_size": args.size, "frame": args.frame, "threads": args.threads,
                                               "spin_wait": args.spin_wait, "idle_gap_ms": IDLE_GAP_S * 1e3,
                                               "results": rows}, indent=2))
    return 0
