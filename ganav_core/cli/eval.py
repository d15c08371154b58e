"""`ganav eval --checkpoint CK --dataset rugd|rellis|folder --root DIR [--split S] [--json FILE]`."""
from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("eval", help="per-group IoU, mIoU, mAcc, aAcc of a checkpoint on a dataset")
    p.add_argument("--checkpoint", metavar="CK", help="checkpoint (default: the shipped one)")
    p.add_argument("--dataset", required=True, choices=["rugd", "rellis", "folder"])
    p.add_argument("--root", required=True, metavar="DIR", help="the dataset's local folder")
    p.add_argument("--split", default="test", help="split name or list file (default test)")
    p.add_argument("--grouping", help="grouping to score with (default: the checkpoint's)")
    p.add_argument("--max-images", type=int, help="score only N images, evenly spaced over the split")
    p.add_argument("--workers", type=int, default=2, help="loader processes (default 2)")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import evaluate_checkpoint
    from ..inference import default_checkpoint
    from ..metrics import format_table

    ck_path = Path(args.checkpoint) if args.checkpoint else default_checkpoint()
    scored = evaluate_checkpoint(ck_path, args.dataset, args.root, args.split, args.grouping, args.max_images,
                                 args.workers, args.device, progress=True)
    names = scored.grouping.group_names
    print(f"{ck_path.name} ({scored.variant}, grouping {scored.trained_grouping}) on {args.dataset} {args.split}: "
          f"{scored.images} images, IoU per group (%)")
    print(format_table({scored.variant: scored.result}, names, with_acc=True))
    if args.json:
        Path(args.json).write_text(json.dumps({"checkpoint": str(ck_path), "variant": scored.variant,
                                               "dataset": args.dataset, "split": args.split, "images": scored.images,
                                               **scored.result.to_dict(names)}, indent=2))
    return 0
