"""`ganav train --config params/train/NAME.yaml [--resume] [--out DIR]` (torchrun for several GPUs)."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("train", help="train a network from a params/train YAML recipe",
                       description="Train from a recipe. Several GPUs: torchrun --nproc_per_node N "
                                   "-m ganav_core.cli train --config ...")
    p.add_argument("--config", required=True, metavar="FILE", help="training recipe (params/train/*.yaml)")
    p.add_argument("--resume", action="store_true", help="continue from OUT/latest.pt")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the recipe's out_dir or runs/NAME)")
    p.add_argument("--root", metavar="DIR", help="dataset root (overrides data.root)")
    p.add_argument("--iterations", type=int, help="override the recipe's iteration count")
    p.set_defaults(func=run)


def run(args) -> int:
    from dataclasses import replace

    from ..train import load_train_config, train_from_env

    cfg = load_train_config(args.config)
    if args.out:
        cfg = replace(cfg, out_dir=args.out)
    if args.root:
        cfg = replace(cfg, data=replace(cfg.data, root=args.root))
    if args.iterations:
        cfg = replace(cfg, iterations=args.iterations)
    train_from_env(cfg, resume=args.resume)
    return 0
