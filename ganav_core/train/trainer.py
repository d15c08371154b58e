"""The training loop: SGD + warm-up/poly, combined loss, AMP on CUDA, DDP, validation, checkpoints, resume."""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import torch
import torch.distributed as dist

from ..checkpoint import load_checkpoint, save_checkpoint
from ..config import config_to_dict
from ..data import TrainTransform, make_loader, open_dataset
from ..errors import GanavError
from ..evaluate import evaluate_model
from ..groups.grouping import Grouping
from ..model import Segmentor, build_model, combined_loss
from ..model.weights import load_encoder_weights
from .config import TrainConfig
from .curves import MetricsLog, plot_curves
from .schedule import learning_rate

LATEST = "latest.pt"  # resumable state: weights, optimizer, scaler, iteration
FINAL = "final.pt"  # the trained model: weights and metadata only


def checkpoint_meta(cfg: TrainConfig, grouping: Grouping, iteration: int, metrics: dict | None) -> dict:
    t = cfg.data.transform
    input_size = list(cfg.input_size or (min(t.test_scale_wh), max(t.test_scale_wh)))
    return {"variant": cfg.model.variant, "grouping": grouping.to_metadata(), "input_size": input_size,
            "normalization": {"mean": list(t.mean), "std": list(t.std)}, "iteration": iteration,
            "recipe": config_to_dict(cfg), "metrics": metrics or {}}


def init_from_checkpoint(model: Segmentor, path: str, grouping: Grouping, log=print) -> None:
    """Fine-tuning start: every tensor that fits is loaded; a new grouping re-initialises the classifiers."""
    ck = load_checkpoint(path)
    if ck.model_config.variant != model.cfg.variant:
        raise GanavError(f"{path}: checkpoint is {ck.model_config.variant}, the config trains {model.cfg.variant}")
    old = Grouping.from_metadata(ck.meta["grouping"]) if "grouping" in ck.meta else None
    same_groups = old is not None and old.group_names == grouping.group_names
    own = model.state_dict()
    fresh = [k for k, v in own.items() if k not in ck.state_dict or ck.state_dict[k].shape != v.shape
             or (not same_groups and ".classifier." in k)]
    model.load_state_dict({k: (own[k] if k in fresh else ck.state_dict[k].to(own[k].dtype)) for k in own})
    fresh_inference = [k for k in fresh if not k.startswith("aux_heads.")]
    aux_note = " (auxiliary heads start fresh: the checkpoint holds inference weights only)" \
        if len(fresh_inference) < len(fresh) and not any(k.startswith("aux_heads.") for k in ck.state_dict) else ""
    if fresh_inference:
        why = (f"grouping {grouping.name} has groups {', '.join(grouping.group_names)}; the checkpoint had "
               f"{', '.join(old.group_names) if old else 'no grouping'}")
        log(f"fine-tuning from {path}: re-initialised {len(fresh_inference)} tensors ({why}): "
            f"{', '.join(sorted({k.rsplit('.', 1)[0] for k in fresh_inference}))}{aux_note}")
    else:
        log(f"fine-tuning from {path}: all weights loaded{aux_note}")


class _Distributed:
    def __init__(self, rank: int, world_size: int, device: torch.device) -> None:
        self.rank, self.world_size = rank, world_size
        self.active = world_size > 1
        if self.active and not dist.is_initialized():
            os.environ.setdefault("MASTER_ADDR", "127.0.0.1")  # loopback unless torchrun says otherwise
            os.environ.setdefault("MASTER_PORT", "29517")
            dist.init_process_group("nccl" if device.type == "cuda" else "gloo", rank=rank, world_size=world_size)

    @property
    def main(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        if self.active:
            dist.barrier()

    def close(self) -> None:
        if self.active and dist.is_initialized():
            dist.destroy_process_group()


def _device(cfg: TrainConfig, rank: int) -> torch.device:
    if cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available()):
        if not torch.cuda.is_available():
            raise GanavError("device: cuda asked for, but torch sees no CUDA device (install a CUDA build of torch)")
        torch.cuda.set_device(rank % torch.cuda.device_count())
        return torch.device("cuda", rank % torch.cuda.device_count())
    return torch.device("cpu")


@dataclass
class TrainResult:
    checkpoint: Path  # the final checkpoint (written by rank 0)
    model: Segmentor  # this process's trained model
    validation: dict  # the last validation figures (rank 0; empty without validation)


def train(cfg: TrainConfig, resume: bool = False, rank: int = 0, world_size: int = 1,
          progress: bool = True, log=print) -> TrainResult:
    """Train to `cfg.iterations`."""
    device = _device(cfg, rank)
    ddp = _Distributed(rank, world_size, device)
    try:
        return _train(cfg, resume, ddp, device, progress and ddp.main, log if ddp.main else (lambda *_: None))
    finally:
        ddp.close()


def _train(cfg: TrainConfig, resume: bool, ddp: _Distributed, device: torch.device, progress: bool, log) -> TrainResult:
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    out = cfg.output_dir
    torch.manual_seed(cfg.seed)
    grouping_arg = cfg.data.grouping if cfg.data.dataset != "folder" else None
    train_set = open_dataset(cfg.data.dataset, cfg.data.root, cfg.data.train_split, grouping_arg,
                             TrainTransform(cfg.data.transform))
    grouping = train_set.grouping
    val_set = None
    if cfg.data.val_split and ddp.main:
        val_set = open_dataset(cfg.data.dataset, cfg.data.val_root or cfg.data.root, cfg.data.val_split, grouping_arg)
    model_cfg = replace(cfg.model, num_classes=grouping.num_groups)
    model = build_model(model_cfg)
    if cfg.encoder_weights:
        naming = load_encoder_weights(model.backbone, cfg.encoder_weights)
        log(f"encoder weights from {cfg.encoder_weights} ({naming} naming)")
    if cfg.init_checkpoint and not resume:
        init_from_checkpoint(model, cfg.init_checkpoint, grouping, log)
    model.to(device).train()
    net: torch.nn.Module = model
    if ddp.active:
        if device.type == "cuda":
            net = torch.nn.SyncBatchNorm.convert_sync_batchnorm(net)
        device_ids = [device.index] if device.type == "cuda" else None
        net = torch.nn.parallel.DistributedDataParallel(net, device_ids=device_ids)
    optimizer = torch.optim.SGD(model.parameters(), lr=cfg.optim.lr, momentum=cfg.optim.momentum,
                                weight_decay=cfg.optim.weight_decay)
    use_amp = cfg.amp and device.type == "cuda"
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp)
    metrics_log = MetricsLog(out / "metrics.jsonl")
    start = 0
    latest = out / LATEST
    if resume:
        if not latest.is_file():
            raise GanavError(f"{latest}: nothing to resume (no {LATEST} in {out})")
        state = torch.load(latest, map_location="cpu", weights_only=True)
        model.load_state_dict(state["state_dict"])
        optimizer.load_state_dict(state["optimizer"])
        scaler.load_state_dict(state["scaler"])
        start = int(state["iteration"])
        log(f"resumed {latest} at iteration {start}")
    elif ddp.main and metrics_log.path.exists():
        metrics_log.path.unlink()  # a fresh run starts a fresh log
    loader = make_loader(train_set, cfg.batch_size, shuffle=True, workers=cfg.data.workers, seed=cfg.seed,
                         drop_last=True, rank=ddp.rank, world_size=ddp.world_size, pin_memory=device.type == "cuda")
    per_epoch = len(loader)
    if per_epoch == 0:
        raise GanavError(f"{cfg.data.root}: {len(train_set)} training images cannot fill one batch of "
                         f"{cfg.batch_size} per process")
    loader.sampler.set_epoch(start // per_epoch, (start % per_epoch) * cfg.batch_size)
    epoch = start // per_epoch
    batches = iter(loader)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.iterations, initial=start, desc=cfg.name, unit="it", dynamic_ncols=True)
    last_val: dict = {}
    window_start, window_loss, window_parts, window_n = time.perf_counter(), 0.0, {}, 0
    window_grad_max, window_clipped = 0.0, 0
    for iteration in range(start, cfg.iterations):
        try:
            images, labels = next(batches)
        except StopIteration:
            epoch += 1
            loader.sampler.set_epoch(epoch)
            batches = iter(loader)
            images, labels = next(batches)
        lr = learning_rate(iteration, cfg.iterations, cfg.optim)
        for group in optimizer.param_groups:
            group["lr"] = lr
        images, labels = images.to(device, non_blocking=True), labels.to(device, non_blocking=True)
        with torch.autocast(device.type, dtype=torch.float16, enabled=use_amp):
            output = net(images)
            loss, parts = combined_loss(output, labels, cfg.loss)
        if not math.isfinite(loss.item()):
            raise GanavError(f"training diverged at iteration {iteration + 1} (loss {loss.item()}); lower optim.lr")
        optimizer.zero_grad(set_to_none=True)
        scaler.scale(loss).backward()
        scaler.unscale_(optimizer)  # the norm below is of the true gradient (a no-op without AMP)
        clip = cfg.optim.grad_clip_norm
        grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), clip if clip is not None else math.inf).item()
        if not use_amp and not math.isfinite(grad_norm):
            raise GanavError(f"training diverged at iteration {iteration + 1} (gradient norm {grad_norm}); "
                             "lower optim.lr or set optim.grad_clip_norm")
        scaler.step(optimizer)  # skips the step when AMP's scaled gradient overflowed
        scaler.update()
        window_loss += loss.item()
        window_n += 1
        if math.isfinite(grad_norm):  # AMP's overflowed (skipped) steps are not the gradient's size
            window_grad_max = max(window_grad_max, grad_norm)
        window_clipped += int(clip is not None and grad_norm > clip)
        for k, v in parts.items():
            window_parts[k] = window_parts.get(k, 0.0) + v
        done = iteration + 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{loss.item():.3f}", lr=f"{lr:.2e}")
        if ddp.main and (done % cfg.log_interval == 0 or done == cfg.iterations):
            seconds = (time.perf_counter() - window_start) / window_n
            metrics_log.write({"kind": "train", "iter": done, "epoch": epoch, "lr": lr, "loss": window_loss / window_n,
                               "loss_parts": {k: v / window_n for k, v in window_parts.items()},
                               "grad_norm_max": window_grad_max, "clipped_steps": window_clipped,
                               "s_per_iter": seconds, "eta_s": seconds * (cfg.iterations - done)})
            window_start, window_loss, window_parts, window_n = time.perf_counter(), 0.0, {}, 0
            window_grad_max, window_clipped = 0.0, 0
        if val_set is not None and (done % cfg.val_interval == 0 or done == cfg.iterations):
            result = evaluate_model(model, val_set, cfg.data.transform, device, cfg.data.val_max_images)
            last_val = result.to_dict(grouping.group_names)
            metrics_log.write({"kind": "val", "iter": done, **last_val})
            log(f"iteration {done}: validation mIoU {result.miou:.2f}%")
        if ddp.main and (done % cfg.checkpoint_interval == 0 or done == cfg.iterations):
            _save_latest(latest, model, optimizer, scaler, done, checkpoint_meta(cfg, grouping, done, last_val))
        ddp.barrier()
    if bar is not None:
        bar.close()
    final = out / FINAL
    if ddp.main:
        save_checkpoint(final, model, checkpoint_meta(cfg, grouping, cfg.iterations, last_val),
                        half=cfg.half_checkpoint, include_aux=False)
        plot_curves(metrics_log.read(), out / "curves.png", cfg.name)
        log(f"wrote {final}, {metrics_log.path} and {out / 'curves.png'}")
    return TrainResult(final, model, last_val)


def _save_latest(path: Path, model, optimizer, scaler, iteration: int, meta: dict) -> None:
    tmp = path.with_name(path.name + ".partial")
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": model.state_dict(), "optimizer": optimizer.state_dict(), "scaler": scaler.state_dict(),
                "iteration": iteration, "meta": meta}, tmp)
    tmp.replace(path)


def train_from_env(cfg: TrainConfig, resume: bool = False) -> TrainResult:
    """Entry under torchrun: RANK / WORLD_SIZE from the environment (one process when absent)."""
    rank, world = int(os.environ.get("RANK", 0)), int(os.environ.get("WORLD_SIZE", 1))
    return train(cfg, resume=resume, rank=rank, world_size=world)
