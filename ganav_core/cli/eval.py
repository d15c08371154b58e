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
    from ..checkpoint import load_checkpoint
    from ..config import load_config
    from ..data import open_dataset
    from ..data.transforms import TransformConfig
    from ..errors import GanavError
    from ..evaluate import evaluate_model
    from ..groups.grouping import Grouping, load_grouping
    from ..inference import default_checkpoint
    from ..metrics import format_table

    ck_path = Path(args.checkpoint) if args.checkpoint else default_checkpoint()
    ck = load_checkpoint(ck_path)
    if "grouping" not in ck.meta:
        raise GanavError(f"{ck_path}: checkpoint has no grouping metadata")
    trained = Grouping.from_metadata(ck.meta["grouping"])
    if args.dataset == "folder":
        dataset = open_dataset("folder", args.root, args.split)
        if dataset.grouping.group_names != trained.group_names:
            raise GanavError(f"{args.root}: dataset groups {', '.join(dataset.grouping.group_names)} differ from the "
                             f"checkpoint's {', '.join(trained.group_names)}")
    else:
        if args.grouping:
            grouping = load_grouping(args.grouping)
            if grouping.dataset == trained.dataset:
                trained.check_same(grouping)
        else:
            grouping = trained if trained.dataset == args.dataset else load_grouping(f"{args.dataset}_6")
        if grouping.group_names != trained.group_names:
            raise GanavError(f"grouping {grouping.name} has groups {', '.join(grouping.group_names)}; the checkpoint "
                             f"was trained on {', '.join(trained.group_names)} ({trained.name})")
        dataset = open_dataset(args.dataset, args.root, args.split, grouping)
    recipe = ck.meta.get("recipe", {}).get("data", {}).get("transform")
    transform = load_config(TransformConfig, recipe, where="transform") if recipe else TransformConfig(
        test_scale_wh=tuple(reversed(ck.meta.get("input_size", (300, 375)))))
    model = ck.build().to(args.device)
    result = evaluate_model(model, dataset, transform, args.device, args.max_images, args.workers, progress=True)
    n = min(len(dataset), args.max_images or len(dataset))
    print(f"{ck_path.name} ({ck.model_config.variant}, grouping {trained.name}) on {args.dataset} {args.split}: "
          f"{n} images, IoU per group (%)")
    print(format_table({ck.model_config.variant: result}, trained.group_names, with_acc=True))
    if args.json:
        Path(args.json).write_text(json.dumps({"checkpoint": str(ck_path), "variant": ck.model_config.variant,
                                               "dataset": args.dataset, "split": args.split, "images": n,
                                               **result.to_dict(trained.group_names)}, indent=2))
    return 0
