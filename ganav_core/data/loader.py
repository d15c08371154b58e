"""DataLoader construction with reproducible augmentation.

The sampler hands the dataset `(index, seed)` keys: the order and the per-sample seeds come from
`(seed, epoch)` only, so a run is reproduced exactly whatever the number of workers, and ranks of a
distributed run share one permutation and take disjoint slices of it (as DistributedSampler).
"""
from __future__ import annotations

import random
from collections.abc import Iterator

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler


class SeededSampler(Sampler):
    """Yields `(index, sample_seed)`; each new iteration is the next epoch (or `set_epoch` for resume)."""

    def __init__(self, size: int, shuffle: bool, seed: int, rank: int = 0, world_size: int = 1) -> None:
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} outside world size {world_size}")
        self.size, self.shuffle, self.seed = size, shuffle, seed
        self.rank, self.world_size = rank, world_size
        self.epoch = 0
        self.skip = 0
        self._explicit_epoch = False

    def set_epoch(self, epoch: int, skip: int = 0) -> None:
        """Replay epoch `epoch`, starting `skip` samples in (a resumed run continues mid-epoch)."""
        self.epoch = epoch
        self.skip = skip
        self._explicit_epoch = True

    def __len__(self) -> int:
        return -(-self.size // self.world_size)  # ceil: short ranks repeat the start, as DistributedSampler

    def keys(self, epoch: int) -> list[tuple[int, int]]:
        rng = np.random.default_rng([self.seed, epoch])
        order = rng.permutation(self.size) if self.shuffle else np.arange(self.size)
        seeds = rng.integers(0, 2**63 - 1, size=self.size)  # one per dataset index, per epoch
        total = len(self) * self.world_size
        order = np.resize(order, total)  # pad by wrapping so every rank gets len(self) samples
        mine = order[self.rank::self.world_size]
        return [(int(i), int(seeds[i])) for i in mine]

    def __iter__(self) -> Iterator[tuple[int, int]]:
        epoch, skip = self.epoch, self.skip
        if not self._explicit_epoch:
            self.epoch += 1
        self._explicit_epoch = False
        self.skip = 0
        return iter(self.keys(epoch)[skip:])


def seed_worker(worker_id: int) -> None:
    """Seed Python's and NumPy's global generators from torch's per-worker seed; one OpenCV thread."""
    worker_seed = torch.initial_seed() % 2**32
    random.seed(worker_seed)
    np.random.seed(worker_seed)
    cv2.setNumThreads(1)


def make_loader(
    dataset: Dataset,
    batch_size: int,
    shuffle: bool,
    workers: int = 0,
    seed: int = 0,
    drop_last: bool = False,
    *,
    rank: int = 0,
    world_size: int = 1,
    pin_memory: bool = False,
) -> DataLoader:
    """A DataLoader over `dataset` whose order and augmentation are fixed by `seed` (and the epoch).

    `loader.sampler.set_epoch(e)` replays epoch `e` (resume); otherwise each pass is the next epoch.
    """
    sampler = SeededSampler(len(dataset), shuffle, seed, rank, world_size)
    generator = torch.Generator()
    generator.manual_seed(seed)
    return DataLoader(
        dataset,
        batch_size=batch_size,
        sampler=sampler,
        num_workers=workers,
        drop_last=drop_last,
        worker_init_fn=seed_worker if workers > 0 else None,
        generator=generator,
        persistent_workers=workers > 0,
        pin_memory=pin_memory,
        # Workers start from a clean server process: a plain fork can deadlock when the parent's
        # OpenCV or compression thread pools were busy at fork time.
        multiprocessing_context="forkserver" if workers > 0 else None,
    )
