"""RELLIS-3D: id labels, in the raw layout the dataset ships or the flattened one of the reference code.

Raw (ROOT is the `Rellis-3D` folder or its parent):
    Rellis-3D/<seq>/pylon_camera_node/frame<nnnnnn>-<stamp>.jpg
    Rellis-3D/<seq>/pylon_camera_node_label_id/frame<nnnnnn>-<stamp>.png
Flattened:
    ROOT/image/<seq>/frame....jpg      ROOT/annotation/<seq>/frame....png

Splits: `all`, or a split file found by name (`train` -> train.lst / train.txt in ROOT, the
Rellis-3D folder or a splits/ folder) or given by path. The official `.lst` files hold
"image label" pairs relative to Rellis-3D/; they work for both layouts.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GanavError
from ..groups.grouping import Grouping
from .base import Frame, SegmentationDataset, Transform, resolve_grouping
from .labels import read_id_label
from .splits import IMAGE_SUFFIXES, RELLIS_CAMERA_DIRS, FrameRef, find_split_file, read_split_file

RAW_FOLDER = "Rellis-3D"
FLAT_IMAGE_DIR, FLAT_LABEL_DIR = "image", "annotation"


class RellisDataset(SegmentationDataset):
    def __init__(self, root: str | Path, split: str = "train", grouping: Grouping | str | Path = "rellis_6",
                 transform: Transform | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise GanavError(f"{self.root}: RELLIS-3D root folder not found")
        self.split = str(split)
        self._locate_layout()
        grouping = resolve_grouping(grouping, "rellis")
        super().__init__(self._list_frames(), grouping, transform, where=f"{self.root} (split {self.split})")

    def _locate_layout(self) -> None:
        if (self.root / FLAT_IMAGE_DIR).is_dir() and (self.root / FLAT_LABEL_DIR).is_dir():
            self.layout = "flat"
            self.data_root = self.root
            return
        self.layout = "raw"
        self.data_root = self.root / RAW_FOLDER if (self.root / RAW_FOLDER).is_dir() else self.root
        if not any((p / RELLIS_CAMERA_DIRS[0]).is_dir() for p in self.data_root.iterdir() if p.is_dir()):
            raise GanavError(
                f"{self.root}: not a RELLIS-3D folder; expected {FLAT_IMAGE_DIR}/ and {FLAT_LABEL_DIR}/, "
                f"or <sequence>/{RELLIS_CAMERA_DIRS[0]}/ (optionally under {RAW_FOLDER}/)"
            )

    def _dirs(self, sequence: str) -> tuple[Path, Path]:
        if self.layout == "flat":
            return self.root / FLAT_IMAGE_DIR / sequence, self.root / FLAT_LABEL_DIR / sequence
        return self.data_root / sequence / RELLIS_CAMERA_DIRS[0], self.data_root / sequence / RELLIS_CAMERA_DIRS[1]

    def _sequences(self) -> list[str]:
        base = self.root / FLAT_IMAGE_DIR if self.layout == "flat" else self.data_root
        return sorted(p.name for p in base.iterdir() if p.is_dir() and self._dirs(p.name)[0].is_dir())

    def _list_frames(self) -> list[Frame]:
        if self.split == "all":
            refs = []
            for sequence in self._sequences():
                image_dir = self._dirs(sequence)[0]
                refs += [FrameRef(sequence, p.stem) for p in sorted(image_dir.iterdir())
                         if p.suffix.lower() in IMAGE_SUFFIXES]
            return [self._frame(ref, None) for ref in refs]
        split_file = find_split_file(self.root, self.split)
        if split_file is None and self.data_root != self.root:
            split_file = find_split_file(self.data_root, self.split)
        if split_file is None:
            raise GanavError(
                f"{self.root}: no split file {self.split}.lst or {self.split}.txt; give a path, or use split 'all'"
            )
        return [self._frame(ref, split_file) for ref in read_split_file(split_file)]

    def _frame(self, ref: FrameRef, split_file: Path | None) -> Frame:
        source = f" (listed in {split_file})" if split_file else ""
        if ref.sequence is None:
            raise GanavError(f"{split_file}: frame {ref.stem!r} has no sequence folder; write <sequence>/{ref.stem}")
        image_dir, label_dir = self._dirs(ref.sequence)
        candidates = (image_dir / f"{ref.stem}{s}" for s in IMAGE_SUFFIXES)
        image = next((path for path in candidates if path.is_file()), None)
        if image is None:
            raise GanavError(f"{image_dir / ref.stem}.jpg: image not found{source}")
        label = label_dir / f"{ref.stem}.png"
        if not label.is_file():
            raise GanavError(f"{label}: label not found for image {image}{source}")
        return Frame(f"{ref.sequence}/{ref.stem}", image, label)

    def read_group_label(self, path: Path) -> np.ndarray:
        return self.grouping.apply(read_id_label(path))
