"""`ganav model-info`: parameters, GMACs and GFLOPs per variant, beside the paper's figures."""
from __future__ import annotations

import json

from ..model import VARIANTS, build_model
from ..model.complexity import count_complexity

# The GA-Nav paper's complexity table (Guan et al., RA-L 2022): params (M) and "GFLOPs" (mmcv
# multiply-adds) at 688 x 550 (W x H).
PAPER = {"ganav-r8": (6.94, 18.69), "ganav-r16": (6.57, 7.7), "ganav-r32": (6.21, 4.54),
         "segformer-b0": (3.72, 9.29)}
PAPER_SIZE = (550, 688)


def register(sub) -> None:
    p = sub.add_parser("model-info", help="parameters, GMACs and GFLOPs per variant")
    p.add_argument("--variant", nargs="+", default=list(VARIANTS), choices=VARIANTS, metavar="V",
                   help=f"variants to count (default: all of {', '.join(VARIANTS)})")
    p.add_argument("--size", nargs=2, type=int, default=list(PAPER_SIZE), metavar=("H", "W"),
                   help="input height and width (default 550 688: RUGD's 688 x 550 image)")
    p.add_argument("--num-classes", type=int, default=6, help="output groups (default 6)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import GanavError

    height, width = args.size
    if height <= 0 or width <= 0:
        raise GanavError(f"--size: height and width must be positive, got {height} {width}")
    rows = []
    for variant in args.variant:
        model = build_model(variant=variant, num_classes=args.num_classes)
        row = count_complexity(model, height, width, variant).as_dict()
        if model.cfg.head_kind == "ga":
            # The reference code sizes the attention projection by the bottleneck stage (64/160/256).
            reference = build_model(variant=variant, num_classes=args.num_classes, attention_out_channels=None)
            row["params_reference_widths"] = reference.inference_parameters()
        if (height, width) == PAPER_SIZE and variant in PAPER:
            row["paper_params_m"], row["paper_gflops"] = PAPER[variant]
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"Model complexity at {height} x {width} (H x W), batch 1, {args.num_classes} groups")
    print("GMACs (modules) = the paper's 'GFLOPs' (mmcv counts conv/linear/norm/activation modules, "
          "not attention matmuls)")
    header = (f"{'variant':<14}{'params M':>9}{'+aux M':>8}{'GMACs mod':>11}{'GMACs attn':>11}"
              f"{'GMACs all':>11}{'GFLOPs all':>11}{'ref. M':>8}{'paper M':>9}{'paper GFLOPs':>13}")
    print(header)
    print("-" * len(header))
    for r in rows:
        paper_m = f"{r['paper_params_m']:.2f}" if "paper_params_m" in r else "-"
        paper_g = f"{r['paper_gflops']:.2f}" if "paper_gflops" in r else "-"
        ref_m = f"{r['params_reference_widths'] / 1e6:.2f}" if "params_reference_widths" in r else "-"
        print(f"{r['variant']:<14}{r['params'] / 1e6:>9.2f}{r['params_with_aux'] / 1e6:>8.2f}"
              f"{r['gmacs_modules']:>11.2f}{r['gmacs_attention']:>11.2f}{r['gmacs_total']:>11.2f}"
              f"{r['gflops_total']:>11.2f}{ref_m:>8}{paper_m:>9}{paper_g:>13}")
    if any("params_reference_widths" in r for r in rows):
        print("ref. M: parameters with the reference code's attention projection width, the bottleneck stage's "
              "channels (64 / 160 / 256 for r8 / r16 / r32; model.attention_out_channels: null); here 64 for all. "
              "The paper's three parameter figures are these three, in reverse order (docs/model.md).")
    return 0
