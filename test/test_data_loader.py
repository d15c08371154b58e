"""DataLoader: the seed fixes order and augmentation, whatever the number of workers; ranks split the data."""
import numpy as np
import torch

from ganav_core.data import SeededSampler, TrainTransform, TransformConfig, make_loader
from ganav_core.data.base import Frame, RawSample, SegmentationDataset
from ganav_core.groups import load_grouping


class InMemory(SegmentationDataset):
    """Frames generated from their index, so the test needs no files."""

    def __init__(self, n, transform):
        frames = [Frame(f"f{i}", None, None) for i in range(n)]
        super().__init__(frames, load_grouping("rugd_6"), transform, where="memory")

    def load_raw(self, index):
        rng = np.random.default_rng(index)
        image = rng.integers(0, 256, size=(40, 48, 3), dtype=np.uint8)
        label = rng.integers(0, 6, size=(40, 48)).astype(np.uint8)
        return RawSample(f"f{index}", image, label, None, None)


def _dataset(n=10):
    cfg = TransformConfig(image_scale_wh=(48, 40), crop_size_hw=(24, 24))
    return InMemory(n, TrainTransform(cfg))


def _epoch(loader):
    return [(x.clone(), y.clone()) for x, y in loader]


def test_workers_do_not_change_the_batches():
    ds = _dataset()
    serial = make_loader(ds, batch_size=3, shuffle=True, workers=0, seed=5, drop_last=True)
    parallel = make_loader(ds, batch_size=3, shuffle=True, workers=2, seed=5, drop_last=True)
    a1, a2 = _epoch(serial), _epoch(serial)
    b1, b2 = _epoch(parallel), _epoch(parallel)
    assert len(a1) == 3  # 10 samples, batches of 3, last dropped
    for (xa, ya), (xb, yb) in zip(a1 + a2, b1 + b2):
        assert torch.equal(xa, xb) and torch.equal(ya, yb)
    # a new epoch draws a new order and new augmentation
    assert not all(torch.equal(x1, x2) for (x1, _), (x2, _) in zip(a1, a2))
    # replaying an epoch (resume) gives it back
    serial.sampler.set_epoch(1)
    for (xa, _), (xr, _) in zip(a2, _epoch(serial)):
        assert torch.equal(xa, xr)


def test_other_seed_other_order():
    first = [k for k, _ in SeededSampler(50, True, seed=1)]
    assert sorted(first) == list(range(50))
    assert first != [k for k, _ in SeededSampler(50, True, seed=2)]
    assert [k for k, _ in SeededSampler(5, False, seed=1)] == [0, 1, 2, 3, 4]


def test_ranks_take_disjoint_equal_shares():
    shards = [list(SeededSampler(10, True, seed=3, rank=r, world_size=3)) for r in range(3)]
    assert [len(s) for s in shards] == [4, 4, 4]  # 10 padded to 12 by wrapping
    indices = [i for s in shards for i, _ in s]
    assert set(indices) == set(range(10)) and len(indices) == 12
    seeds = {i: seed for s in shards for i, seed in s}
    assert all(seeds[i] == seed for s in shards for i, seed in s)  # a repeated index keeps its seed
