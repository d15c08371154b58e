"""Evaluation over a dataset: resize to the test scale, predict, score at the label's resolution."""
from __future__ import annotations

import torch
from torch.utils.data import DataLoader, Subset

from .data.base import SegmentationDataset
from .data.transforms import EvalTransform, TransformConfig
from .metrics import MetricResult, SegmentationMetric
from .model.blocks import resize


@torch.no_grad()
def evaluate_model(model: torch.nn.Module, dataset: SegmentationDataset, transform: TransformConfig | None = None,
                   device: str | torch.device = "cpu", max_images: int | None = None, workers: int = 0,
                   progress: bool = False) -> MetricResult:
    """mIoU etc. of `model` on `dataset` (mmseg convention: counts summed over all images)."""
    was_training = model.training
    model.eval()
    dataset.transform = EvalTransform(transform)
    data = dataset if max_images is None or max_images >= len(dataset) else Subset(dataset, range(max_images))
    loader = DataLoader(data, batch_size=1, num_workers=workers)
    metric = SegmentationMetric(dataset.num_groups, device=device)
    items = loader
    if progress:
        from tqdm import tqdm

        items = tqdm(loader, desc="eval", unit="img", dynamic_ncols=True)
    for image, label in items:
        image, label = image.to(device), label.to(device)
        logits = resize(model(image).float(), tuple(label.shape[-2:]))
        metric.update(logits.argmax(1), label)
    model.train(was_training)
    return metric.compute()
