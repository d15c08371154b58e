"""Evaluation over a dataset: resize to the test scale, predict, score at the label's resolution."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Subset

from .data.base import SegmentationDataset
from .data.transforms import EvalTransform, TransformConfig
from .groups.grouping import Grouping
from .inference import upsample_logits
from .metrics import MetricResult, SegmentationMetric


@torch.no_grad()
def evaluate_model(model: torch.nn.Module, dataset: SegmentationDataset, transform: TransformConfig | None = None,
                   device: str | torch.device = "cpu", max_images: int | None = None, workers: int = 0,
                   progress: bool = False) -> MetricResult:
    """mIoU etc. of `model` on `dataset` (mmseg convention: counts summed over all images)."""
    was_training = model.training
    model.eval()
    dataset.transform = EvalTransform(transform)
    data = dataset
    if max_images is not None and max_images < len(dataset):
        # Evenly spaced, so a capped run still sees every sequence (datasets are ordered by sequence).
        data = Subset(dataset, np.linspace(0, len(dataset) - 1, max_images).round().astype(int).tolist())
    loader = DataLoader(data, batch_size=1, num_workers=workers)
    metric = SegmentationMetric(dataset.num_groups)
    items = loader
    if progress:
        from tqdm import tqdm

        items = tqdm(loader, desc="eval", unit="img", dynamic_ncols=True)
    for image, label in items:
        logits = model(image.to(device))[0].float().cpu().numpy()
        mask = upsample_logits(logits, tuple(label.shape[-2:])).argmax(axis=2)
        metric.update(torch.from_numpy(mask)[None], label)
    model.train(was_training)
    return metric.compute()


@dataclass(frozen=True)
class CheckpointScore:
    result: MetricResult
    grouping: Grouping  # the grouping scored with
    trained_grouping: str  # the checkpoint's grouping name
    variant: str
    images: int


def evaluate_checkpoint(checkpoint: str | Path, dataset: str, root: str | Path, split: str = "test",
                        grouping: str | None = None, max_images: int | None = None, workers: int = 2,
                        device: str = "cpu", progress: bool = False) -> CheckpointScore:
    """`ganav eval`: a checkpoint scored on a dataset at its recipe's test scale, in its own grouping
    (or `grouping`, which must have the same groups)."""
    from .checkpoint import load_checkpoint
    from .config import load_config
    from .data import open_dataset
    from .errors import GanavError
    from .groups.grouping import load_grouping

    ck_path = Path(checkpoint)
    ck = load_checkpoint(ck_path)
    if "grouping" not in ck.meta:
        raise GanavError(f"{ck_path}: checkpoint has no grouping metadata")
    trained = Grouping.from_metadata(ck.meta["grouping"])
    if dataset == "folder":
        data = open_dataset("folder", root, split)
        if data.grouping.group_names != trained.group_names:
            raise GanavError(f"{root}: dataset groups {', '.join(data.grouping.group_names)} differ from the "
                             f"checkpoint's {', '.join(trained.group_names)}")
        scored_with = data.grouping
    else:
        if grouping:
            scored_with = load_grouping(grouping)
            if scored_with.dataset == trained.dataset:
                trained.check_same(scored_with)
        else:
            scored_with = trained if trained.dataset == dataset else load_grouping(f"{dataset}_6")
        if scored_with.group_names != trained.group_names:
            raise GanavError(f"grouping {scored_with.name} has groups {', '.join(scored_with.group_names)}; the "
                             f"checkpoint was trained on {', '.join(trained.group_names)} ({trained.name})")
        data = open_dataset(dataset, root, split, scored_with)
    recipe = ck.meta.get("recipe", {}).get("data", {}).get("transform")
    transform = load_config(TransformConfig, recipe, where="transform") if recipe else TransformConfig(
        test_scale_wh=tuple(reversed(ck.meta.get("input_size", (300, 375)))))
    model = ck.build().to(device)
    result = evaluate_model(model, data, transform, device, max_images, workers, progress=progress)
    return CheckpointScore(result, scored_with, trained.name, ck.model_config.variant,
                           min(len(data), max_images or len(data)))
