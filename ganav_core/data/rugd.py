"""RUGD: colour-coded labels, read in the dataset's own layout.

    ROOT/RUGD_frames-with-annotations/<sequence>/<sequence>_<nnnnn>.png   camera frames
    ROOT/RUGD_annotations/<sequence>/<sequence>_<nnnnn>.png               colour labels

Splits: `train`, `val`, `test` (the official split by sequence), `all` (every sequence found), or a
list file (a path, or a name found in ROOT such as `train_ours` for the reference code's random split).
`ganav sim dataset` writes the same layout, so synthetic worlds load through this class too.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GanavError
from ..groups.grouping import RUGD_VOID_ID, Grouping
from ..groups.tables import RUGD_CLASSES, RUGD_VOID_RGB
from .base import Frame, SegmentationDataset, Transform, require_dir, resolve_grouping
from .labels import ColourTable, read_colour_label
from .splits import IMAGE_SUFFIXES, RUGD_OFFICIAL_SPLITS, FrameRef, find_split_file, read_split_file

IMAGE_DIR = "RUGD_frames-with-annotations"
LABEL_DIR = "RUGD_annotations"

# Colour -> class id (void -> RUGD_VOID_ID, which the grouping sends to a group or to ignore).
RUGD_COLOURS = ColourTable([c.rgb for c in RUGD_CLASSES] + [RUGD_VOID_RGB],
                           [c.id for c in RUGD_CLASSES] + [RUGD_VOID_ID])


def rugd_class_ids(label_rgb: np.ndarray, where: str | Path = "label") -> np.ndarray:
    """RUGD colour label (H x W x 3 RGB) -> class ids (H x W uint8, void = 255)."""
    return RUGD_COLOURS.lookup(label_rgb, where)


def _find_image(folder: Path, stem: str) -> Path | None:
    for suffix in IMAGE_SUFFIXES:
        candidate = folder / f"{stem}{suffix}"
        if candidate.is_file():
            return candidate
    return None


class RugdDataset(SegmentationDataset):
    def __init__(self, root: str | Path, split: str = "train", grouping: Grouping | str | Path = "rugd_6",
                 transform: Transform | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise GanavError(f"{self.root}: RUGD root folder not found")
        self.image_dir = require_dir(self.root / IMAGE_DIR, "RUGD image")
        self.label_dir = require_dir(self.root / LABEL_DIR, "RUGD annotation")
        self.split = str(split)
        grouping = resolve_grouping(grouping, "rugd")
        self._colours = RUGD_COLOURS.with_values(grouping.lut)
        super().__init__(self._list_frames(), grouping, transform, where=f"{self.root} (split {self.split})")

    def _list_frames(self) -> list[Frame]:
        if self.split in RUGD_OFFICIAL_SPLITS or self.split == "all":
            if self.split == "all":
                sequences = sorted(p.name for p in self.image_dir.iterdir() if p.is_dir())
            else:
                sequences = list(RUGD_OFFICIAL_SPLITS[self.split])
            refs = []
            for sequence in sequences:
                folder = require_dir(self.image_dir / sequence, f"RUGD sequence {sequence!r} (split {self.split})")
                refs += [FrameRef(sequence, p.stem) for p in sorted(folder.iterdir())
                         if p.suffix.lower() in IMAGE_SUFFIXES]
            return [self._frame(ref, None) for ref in refs]
        split_file = find_split_file(self.root, self.split)
        if split_file is None:
            raise GanavError(
                f"{self.root}: no split {self.split!r}; use train, val, test, all, or a list file of frame names"
            )
        return [self._frame(ref, split_file) for ref in read_split_file(split_file)]

    def _frame(self, ref: FrameRef, split_file: Path | None) -> Frame:
        # Frame names are <sequence>_<index>; a bare name in a list file gives its sequence that way.
        sequence = ref.sequence or ref.stem.rsplit("_", 1)[0]
        image = _find_image(self.image_dir / sequence, ref.stem)
        source = f" (listed in {split_file})" if split_file else ""
        if image is None:
            raise GanavError(f"{self.image_dir / sequence / ref.stem}.png: image not found{source}")
        label = self.label_dir / sequence / f"{ref.stem}.png"
        if not label.is_file():
            raise GanavError(f"{label}: label not found for image {image}{source}")
        return Frame(f"{sequence}/{ref.stem}", image, label)

    def read_group_label(self, path: Path) -> np.ndarray:
        return self._colours.lookup(read_colour_label(path), path)
