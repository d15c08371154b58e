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


def run(args) -> int:
    height, width = args.size
    if min(height, width, args.threads, args.rounds, args.iterations) <= 0:
        raise GanavError("bench model: --size, --threads, --rounds and --iterations must be positive")
    torch.set_num_threads(args.threads)
    image = torch.randn(1, 3, height, width)
    array = image.numpy()
    candidates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for variant in args.variant:
            model = build_model(variant=variant).eval()  # speed does not depend on the weights
            session = onnx_session(export_onnx(model, Path(tmp) / f"{variant}.onnx", height, width), args.threads)

            def eager(model=model):
                with torch.inference_mode():
                    model(image)

            candidates[(variant, "torch")] = eager
            candidates[(variant, "onnxruntime")] = lambda session=session: run_onnx(session, array)
        keyed = {f"{v}|{b}": fn for (v, b), fn in candidates.items()}
        rates = interleaved_rates(keyed, args.rounds, args.iterations)
    rows = []
    for (variant, backend) in candidates:
        r = rates[f"{variant}|{backend}"]
        ref = rates.get(f"{REFERENCE_VARIANT}|{backend}")
        rows.append({"variant": variant, "backend": backend, "img_per_s": r["median"], "min": r["min"],
                     "max": r["max"], "ratio_to_segformer_b0": r["median"] / ref["median"] if ref else None})
    print(f"Model speed at {height} x {width} (H x W), batch 1, {args.threads} threads, "
          f"median of {args.rounds} interleaved rounds x {args.iterations} images")
    print(f"{'variant':<14}{'backend':<13}{'img/s':>8}{'range':>15}{'x segformer-b0':>16}")
    for row in rows:
        ratio = f"{row['ratio_to_segformer_b0']:.2f}" if row["ratio_to_segformer_b0"] else "-"
        rng = f"{row['min']:.1f}-{row['max']:.1f}"
        print(f"{row['variant']:<14}{row['backend']:<13}{row['img_per_s']:>8.1f}{rng:>15}{ratio:>16}")
    if args.json:
        Path(args.json).write_text(json.dumps({"size": [height, width], "threads": args.threads,
                                               "rounds": args.rounds, "results": rows}, indent=2))
    return 0
