"""`ganav export`: write the inference graph of a checkpoint (or of a random-weight variant) as ONNX."""
from __future__ import annotations

from ..checkpoint import load_checkpoint
from ..errors import GanavError
from ..export import export_onnx
from ..model import VARIANTS, build_model


def register(sub) -> None:
    p = sub.add_parser("export", help="export the inference graph to ONNX")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", metavar="CK", help="GA-Nav checkpoint to export")
    src.add_argument("--variant", choices=VARIANTS, help="export random weights of a variant (for speed tests)")
    p.add_argument("--onnx", required=True, metavar="FILE", help="output .onnx file")
    p.add_argument("--size", nargs=2, type=int, metavar=("H", "W"),
                   help="input height and width (default: the checkpoint's input size, else 300 375)")
    p.set_defaults(func=run)


def run(args) -> int:
    size = args.size
    if args.checkpoint:
        ck = load_checkpoint(args.checkpoint)
        model = ck.build()
        size = size or ck.meta.get("input_size")
    else:
        model = build_model(variant=args.variant).eval()
    height, width = size or (300, 375)
    if height <= 0 or width <= 0:
        raise GanavError(f"--size: height and width must be positive, got {height} {width}")
    path = export_onnx(model, args.onnx, int(height), int(width))
    print(f"wrote {path} ({model.cfg.variant}, input 1x3x{height}x{width}, "
          f"output logits 1x{model.cfg.num_classes}x{height}x{width})")
    return 0
