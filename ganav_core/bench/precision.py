"""`ganav bench precision --root DIR`: the shipped checkpoint's onnxruntime graph in fp32, int8 (QDQ,
calibrated on synthetic frames) and fp16, each as the Segmenter runs it: frames/s interleaved in one
run, held-out mIoU on the same frames, and how far the logits move from fp32's."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import torch

from ..checkpoint import load_checkpoint
from ..errors import GanavError
from ..groups.grouping import Grouping
from ..inference import Segmenter, default_checkpoint, upsample_logits
from ..metrics import SegmentationMetric
from ..quantize import INT8_OP_SETS, convert_fp16, quantize_int8
from .timing import interleaved_rates

PATHS = ("fp32", *INT8_OP_SETS, "fp16")


def add_arguments(p) -> None:
    p.add_argument("--root", required=True, metavar="DIR",
                   help="held-out frames in the RUGD layout (`ganav sim dataset --seed 9000 ...`)")
    p.add_argument("--split", default="all", help="split of --root (default all)")
    p.add_argument("--calibration", required=True, metavar="DIR",
                   help="calibration frames in the RUGD layout, none of them held out or trained on")
    p.add_argument("--calibration-frames", type=int, default=32, help="frames the int8 ranges come from (32)")
    p.add_argument("--checkpoint", help="checkpoint (default: the shipped one)")
    p.add_argument("--size", nargs=2, type=int, metavar=("H", "W"), help="network input (default: the checkpoint's)")
    p.add_argument("--paths", nargs="+", default=list(PATHS), choices=PATHS, help="precisions to compare")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds (default 5)")
    p.add_argument("--iterations", type=int, default=3, help="frames per path per round (default 3)")
    p.add_argument("--max-images", type=int, help="score N held-out frames, evenly spaced (default all)")


def _open(root: str, split: str, grouping: Grouping):
    from ..data import open_dataset

    return open_dataset(grouping.dataset, root, split, grouping)


def _spaced(n: int, limit: int | None) -> list[int]:
    if limit is None or limit >= n:
        return list(range(n))
    return sorted(set(np.linspace(0, n - 1, limit).round().astype(int).tolist()))


def run(args) -> int:
    if min(args.calibration_frames, args.threads, args.rounds, args.iterations, args.max_images or 1) <= 0:
        raise GanavError("bench precision: counts and --threads must be positive")
    torch.set_num_threads(args.threads)
    ck_path = Path(args.checkpoint) if args.checkpoint else default_checkpoint()
    grouping = Grouping.from_metadata(load_checkpoint(ck_path).meta["grouping"])
    held_out, calibration = _open(args.root, args.split, grouping), _open(args.calibration, "all", grouping)
    size = tuple(args.size) if args.size else None
    fp32 = Segmenter(ck_path, backend="onnxruntime", threads=args.threads, input_size=size)
    segmenters = {"fp32": fp32}
    with tempfile.TemporaryDirectory() as tmp:
        inputs = [fp32.preprocess(calibration.load_raw(i).image).copy()
                  for i in _spaced(len(calibration), args.calibration_frames)]
        for path in args.paths:
            if path == "fp32":
                continue
            out = Path(tmp) / f"{path}.onnx"
            if path == "fp16":
                convert_fp16(fp32.onnx_path, out)
            else:
                quantize_int8(fp32.onnx_path, out, inputs, INT8_OP_SETS[path])
            segmenters[path] = Segmenter(ck_path, backend="onnxruntime", threads=args.threads,
                                         input_size=fp32.input_size, onnx_model=out)
        # fp32 first: the other paths' masks are compared with its mask of the same frame.
        segmenters = {p: segmenters[p] for p in sorted(args.paths, key=lambda p: p != "fp32") if p in segmenters}
        frame = held_out.load_raw(0).image
        rates = interleaved_rates({p: (lambda s=s: s(frame)) for p, s in segmenters.items()}, args.rounds,
                                  args.iterations)
        metrics = {p: SegmentationMetric(grouping.num_groups) for p in segmenters}
        logit_diff = dict.fromkeys(segmenters, 0.0)
        agree = {p: [0, 0] for p in segmenters}
        frames = _spaced(len(held_out), args.max_images)
        for i in frames:
            sample = held_out.load_raw(i)
            reference = fp32.network_logits(sample.image).copy()
            ref_mask = None
            for p, seg in segmenters.items():
                logits = reference if seg is fp32 else seg.network_logits(sample.image).copy()
                logit_diff[p] = max(logit_diff[p], float(np.abs(logits - reference).max()))
                # The Segmenter's mask from these logits (what segment() does), not a second network run.
                mask = upsample_logits(logits, sample.image.shape[:2]).argmax(axis=2).astype(np.uint8)
                ref_mask = mask if p == "fp32" else ref_mask
                metrics[p].update(torch.from_numpy(mask.astype(np.int64))[None],
                                  torch.from_numpy(sample.label.astype(np.int64))[None])
                if ref_mask is not None:
                    agree[p][0] += int((mask == ref_mask).sum())
                    agree[p][1] += mask.size
    rows = []
    base_rate = rates["fp32"]["median"] if "fp32" in rates else None
    base_miou = None
    for p in segmenters:
        result = metrics[p].compute()
        miou = float(result.miou)
        base_miou = miou if p == "fp32" else base_miou
        rows.append({"path": p, "img_per_s": rates[p]["median"], "min": rates[p]["min"], "max": rates[p]["max"],
                     "speedup_over_fp32": rates[p]["median"] / base_rate if base_rate else None,
                     "miou": miou, "miou_change": miou - base_miou if base_miou is not None else None,
                     "max_abs_logit_diff": logit_diff[p],
                     "mask_agreement_pct": 100.0 * agree[p][0] / agree[p][1] if agree[p][1] else None})
    h, w = fp32.input_size
    print(f"Segmenter precisions, {ck_path.name} at {h} x {w}, onnxruntime {args.threads} threads; speed: median of "
          f"{args.rounds} interleaved rounds x {args.iterations} frames; mIoU on {len(frames)} frames of {args.root}; "
          f"int8 ranges from {len(inputs)} frames of {args.calibration}")
    print(f"{'path':<11}{'img/s':>7}{'x fp32':>8}{'mIoU':>8}{'change':>8}{'max |dlogit|':>14}{'same mask %':>13}")
    for r in rows:
        def cell(v, fmt):
            return "-" if v is None else format(v, fmt)
        print(f"{r['path']:<11}{r['img_per_s']:>7.1f}{cell(r['speedup_over_fp32'], '.2f'):>8}{r['miou']:>8.2f}"
              f"{cell(r['miou_change'], '+.2f'):>8}{r['max_abs_logit_diff']:>14.3f}"
              f"{cell(r['mask_agreement_pct'], '.2f'):>13}")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "checkpoint": str(ck_path), "input_size": [h, w], "threads": args.threads, "rounds": args.rounds,
            "held_out": {"root": args.root, "split": args.split, "frames": len(frames)},
            "calibration": {"root": args.calibration, "frames": len(inputs)}, "results": rows}, indent=2))
    return 0
