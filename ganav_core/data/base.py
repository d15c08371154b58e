"""The dataset base class: a list of (name, image, label) frames read on demand, grouping applied at load.

An item is `(image, label)`: the transform's output (by default a normalised float32 3 x H x W tensor
and an int64 H x W tensor of group ids, 255 = ignore). `load_raw(i)` gives what evaluation needs: the
uint8 RGB image, the uint8 group label at the file's resolution and the frame name.

Keys may be an index or an `(index, seed)` pair; `make_loader` sends pairs so every sample draws its
augmentation from its own `numpy.random.Generator`, reproducible whatever the number of workers.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from torch.utils.data import Dataset

from ..errors import GanavError
from ..groups.grouping import Grouping, load_grouping
from .labels import check_same_size, read_image

Transform = Callable[[np.ndarray, np.ndarray, np.random.Generator], Any]


class Frame(NamedTuple):
    name: str  # unique within the dataset, e.g. "trail-7/trail-7_00411"
    image_path: Path
    label_path: Path


class RawSample(NamedTuple):
    name: str
    image: np.ndarray  # H x W x 3 uint8 RGB
    label: np.ndarray  # H x W uint8 group ids, IGNORE_INDEX where unlabelled
    image_path: Path
    label_path: Path


def resolve_grouping(grouping: Grouping | str | Path, dataset: str) -> Grouping:
    grouping = grouping if isinstance(grouping, Grouping) else load_grouping(grouping)
    if grouping.dataset != dataset:
        raise GanavError(f"grouping {grouping.name} is for dataset {grouping.dataset}, not {dataset}")
    return grouping


def require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        raise GanavError(f"{path}: {what} folder not found")
    return path


class SegmentationDataset(Dataset):
    """Frames plus a grouping; subclasses turn a label file into a group-id label (`read_group_label`)."""

    def __init__(self, frames: Sequence[Frame], grouping: Grouping, transform: Transform | None, where: str) -> None:
        if not frames:
            raise GanavError(f"{where}: the split has no frames")
        self.frames = list(frames)
        self.grouping = grouping
        self.transform = transform
        self.where = where
        self._rng: tuple[int, np.random.Generator] | None = None

    # -- what subclasses provide -----------------------------------------------------------------
    def read_group_label(self, path: Path) -> np.ndarray:
        raise NotImplementedError

    # -- reading ---------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.frames)

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.frames]

    @property
    def num_groups(self) -> int:
        return self.grouping.num_groups

    def load_raw(self, index: int) -> RawSample:
        frame = self.frames[index]
        image = read_image(frame.image_path)
        label = self.read_group_label(frame.label_path)
        check_same_size(image, label, frame.image_path, frame.label_path)
        return RawSample(frame.name, image, label, frame.image_path, frame.label_path)

    def _fallback_rng(self) -> np.random.Generator:
        # Plain integer keys: one generator per process, created in that process so forked
        # DataLoader workers do not share a state (torch seeds each worker differently).
        pid = os.getpid()
        if self._rng is None or self._rng[0] != pid:
            self._rng = (pid, np.random.default_rng(torch.initial_seed()))
        return self._rng[1]

    def __getitem__(self, key: int | tuple[int, int]) -> Any:
        if isinstance(key, tuple):
            index, seed = key
            rng = np.random.default_rng(seed)
        else:
            index, rng = key, None
        sample = self.load_raw(int(index))
        transform = self.transform or default_transform()
        return transform(sample.image, sample.label, rng if rng is not None else self._fallback_rng())


_DEFAULT = None


def default_transform() -> Transform:
    """Normalisation only, at the file's resolution."""
    global _DEFAULT
    if _DEFAULT is None:
        from .transforms import NormalizeOnly

        _DEFAULT = NormalizeOnly()
    return _DEFAULT
