"""`ganav bench model`: img/s per variant with torch eager and onnxruntime, measured interleaved."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import torch

from ..errors import GanavError
from ..export import export_onnx, onnx_session, run_onnx
from ..model import VARIANTS, build_model
from .timing import interleaved_rates

REFERENCE_VARIANT = "segformer-b0"


def add_arguments(p) -> None:
    p.add_argument("--variant", nargs="+", default=list(VARIANTS), choices=VARIANTS, metavar="V")
    p.add_argument("--size", nargs=2, type=int, default=[300, 375], metavar=("H", "W"))
    p.add_argument("--threads", type=int, default=2, help="intra-op threads for both backends (default 2)")
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    p.add_argument("--iterations", type=int, default=3, help="images per candidate per round (default 3)")
    p.add_argument("--spin-wait", action="store_true",
                   help="onnxruntime's idle threads busy-wait between operators (the node's spin_wait: true)")
    p.add_argument("--baseline", metavar="DIR", help="also time the networks and ONNX export of the checkout at "
                   "DIR (e.g. `git worktree add /tmp/base HEAD` before a change), interleaved")


def run(args) -> int:
    height, width = args.size
    if min(height, width, args.threads, args.rounds, args.iterations) <= 0:
        raise GanavError("bench model: --size, --threads, --rounds and --iterations must be positive")
    torch.set_num_threads(args.threads)
    image = torch.randn(1, 3, height, width)
    array = image.numpy()
    code = {"current": (build_model, export_onnx)}
    if args.baseline:
        from .baseline import baseline_module

        code["baseline"] = (baseline_module(args.baseline, "model").build_model,
                            baseline_module(args.baseline, "export").export_onnx)
    candidates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for variant in args.variant:
            for which, (build, export) in code.items():
                torch.manual_seed(0)
                model = build(variant=variant).eval()  # speed does not depend on the weights
                session = onnx_session(export(model, Path(tmp) / f"{variant}.{which}.onnx", height, width),
                                       args.threads, spin_wait=args.spin_wait)

                def eager(model=model):
                    with torch.inference_mode():
                        model(image)

                candidates[(variant, "torch", which)] = eager
                candidates[(variant, "onnxruntime", which)] = lambda session=session: run_onnx(session, array)
        keyed = {"|".join(key): fn for key, fn in candidates.items()}
        rates = interleaved_rates(keyed, args.rounds, args.iterations)
    rows = []
    for (variant, backend, which) in candidates:
        r = rates[f"{variant}|{backend}|{which}"]
        ref = rates.get(f"{REFERENCE_VARIANT}|{backend}|{which}")
        row = {"variant": variant, "backend": backend, "img_per_s": r["median"], "min": r["min"],
               "max": r["max"], "ratio_to_segformer_b0": r["median"] / ref["median"] if ref else None}
        if args.baseline:
            row["code"] = which
            row["speedup_over_baseline"] = r["median"] / rates[f"{variant}|{backend}|baseline"]["median"]
        rows.append(row)
    print(f"Model speed at {height} x {width} (H x W), batch 1, {args.threads} threads, "
          f"median of {args.rounds} interleaved rounds x {args.iterations} images"
          + (f"; baseline: the checkout at {args.baseline}" if args.baseline else ""))
    print(f"{'variant':<14}{'backend':<13}{'code':<10}{'img/s':>8}{'range':>15}{'x segformer-b0':>16}"
          + (f"{'x baseline':>12}" if args.baseline else ""))
    for row in rows:
        ratio = f"{row['ratio_to_segformer_b0']:.2f}" if row["ratio_to_segformer_b0"] else "-"
        rng = f"{row['min']:.1f}-{row['max']:.1f}"
        print(f"{row['variant']:<14}{row['backend']:<13}{row.get('code', 'current'):<10}{row['img_per_s']:>8.1f}"
              f"{rng:>15}{ratio:>16}" + (f"{row['speedup_over_baseline']:>12.2f}" if args.baseline else ""))
    if args.json:
        Path(args.json).write_text(json.dumps({"size": [height, width], "threads": args.threads,
                                               "spin_wait": args.spin_wait, "rounds": args.rounds,
                                               "results": rows}, indent=2))
    return 0
