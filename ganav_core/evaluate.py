"""Evaluation over a dataset: resize to the test scale, predict, score at the label's resolution."""
from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import DataLoader, Subset

from .data.base import SegmentationDataset
from .data.transforms import EvalTransform, TransformConfig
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
