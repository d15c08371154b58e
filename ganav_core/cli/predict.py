"""`ganav predict --checkpoint CK IMAGE... --out DIR`: group masks and overlays as PNG."""
from __future__ import annotations

from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("predict", help="write group masks and overlays for images")
    p.add_argument("images", nargs="+", metavar="IMAGE")
    p.add_argument("--checkpoint", metavar="CK", help="checkpoint (default: the shipped one)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--size", nargs=2, type=int, metavar=("H", "W"),
                   help="network input size (default: the checkpoint's)")
    p.add_argument("--device", default="cpu")
    p.set_defaults(func=run)


def run(args) -> int:
    import cv2

    from ..data.labels import read_image
    from ..groups.grouping import overlay
    from ..inference import Segmenter

    segmenter = Segmenter(args.checkpoint, device=args.device, input_size=tuple(args.size) if args.size else None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for image_path in map(Path, args.images):
        rgb = read_image(image_path)
        mask = segmenter(rgb)
        cv2.imwrite(str(out / f"{image_path.stem}_groups.png"), mask)
        blend = overlay(rgb, mask, segmenter.grouping, alpha=0.5)
        cv2.imwrite(str(out / f"{image_path.stem}_overlay.png"), cv2.cvtColor(blend, cv2.COLOR_RGB2BGR))
        shares = ", ".join(f"{name} {100 * (mask == i).mean():.0f}%" for i,
                           name in enumerate(segmenter.grouping.group_names)
                           if (mask == i).any())
        print(f"{image_path}: {shares}")
    print(f"wrote {2 * len(args.images)} PNG files to {out}")
    return 0
