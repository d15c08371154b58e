"""A user's own camera data: a folder of images, label PNGs and a small `dataset.yaml`.

    ROOT/images/<name>.png|jpg     (sub-folders allowed: the name is then `sub/frame`)
    ROOT/labels/<name>.png         class ids (single channel) or colours, as dataset.yaml says
    ROOT/dataset.yaml
    ROOT/train.txt, val.txt, ...   optional list files of frame names (or under ROOT/splits/)

dataset.yaml:

    name: my_farm                        # optional, default the folder name
    labels: ids                          # ids | colours; optional when the classes make it plain
    classes:
      - {name: unlabelled, id: 0}
      - {name: path, id: 1}
      - {name: grass, id: 2, colour: [0, 102, 0]}   # colours for `labels: colours`
    groups:                              # as in params/groups/*.yaml
      smooth: [path]
      rough: [grass]
    ignore: [unlabelled]
    palette: {}                          # optional for the six standard group names

Splits: `all` (every image), or a list file by name or path.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..config import read_yaml
from ..errors import GanavError
from ..groups.grouping import build_grouping
from .base import Frame, SegmentationDataset, Transform, require_dir
from .labels import ColourTable, read_colour_label, read_id_label
from .splits import IMAGE_SUFFIXES, find_split_file, read_split_file

CONFIG_FILE = "dataset.yaml"
ALLOWED_KEYS = {"name", "labels", "classes", "groups", "ignore", "palette", "description"}


def _parse_classes(doc: Mapping[str, Any], where: str) -> tuple[list[tuple[int, str]], str, list[tuple[int, ...]]]:
    """(id, name) per class, the label format, and the colours (colour labels only)."""
    entries = doc.get("classes")
    if not isinstance(entries, list) or not entries:
        raise GanavError(f"{where}: 'classes' must list the classes, e.g. - {{name: grass, id: 1}}")
    for i, entry in enumerate(entries):
        if not isinstance(entry, Mapping) or not isinstance(entry.get("name"), str):
            raise GanavError(f"{where}: classes[{i}] needs a name, e.g. {{name: grass, id: 1}}")
        unknown = set(entry) - {"name", "id", "colour", "color"}
        if unknown:
            raise GanavError(f"{where}: classes[{i}] ({entry['name']}): unknown key {sorted(unknown)[0]!r}")
    has_id = all("id" in e for e in entries)
    has_colour = all(("colour" in e or "color" in e) for e in entries)
    fmt = doc.get("labels") or ("colours" if has_colour and not has_id else "ids")
    if fmt not in ("ids", "colours"):
        raise GanavError(f"{where}: labels must be 'ids' or 'colours', got {fmt!r}")
    if fmt == "ids" and not has_id:
        missing = next(e["name"] for e in entries if "id" not in e)
        raise GanavError(f"{where}: class {missing!r} has no id (labels: ids)")
    if fmt == "colours" and not has_colour:
        missing = next(e["name"] for e in entries if "colour" not in e and "color" not in e)
        raise GanavError(f"{where}: class {missing!r} has no colour (labels: colours)")
    classes, colours, seen = [], [], {}
    for i, entry in enumerate(entries):
        cid = entry.get("id", i)
        if isinstance(cid, bool) or not isinstance(cid, int) or not 0 <= cid <= 254:
            raise GanavError(f"{where}: class {entry['name']!r}: id must be an integer 0..254, got {cid!r}")
        for key, value in (("id", cid), ("name", entry["name"])):
            if (key, value) in seen:
                raise GanavError(f"{where}: classes {seen[(key, value)]!r} and {entry['name']!r} share {key} {value!r}")
            seen[(key, value)] = entry["name"]
        classes.append((cid, entry["name"]))
        if fmt == "colours":
            colour = entry.get("colour", entry.get("color"))
            if (not isinstance(colour, list) or len(colour) != 3
                    or not all(isinstance(v, int) and 0 <= v <= 255 for v in colour)):
                raise GanavError(f"{where}: class {entry['name']!r}: colour must be [R, G, B] 0..255, got {colour!r}")
            colours.append(tuple(colour))
    return classes, fmt, colours


class FolderDataset(SegmentationDataset):
    def __init__(self, root: str | Path, split: str = "all", transform: Transform | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise GanavError(f"{self.root}: dataset folder not found")
        self.image_dir = require_dir(self.root / "images", "image")
        self.label_dir = require_dir(self.root / "labels", "label")
        self.split = str(split)
        config = self.root / CONFIG_FILE
        if not config.is_file():
            raise GanavError(f"{config}: not found; it names the classes, their label ids or colours and their groups")
        doc = read_yaml(config)
        where = str(config)
        if not isinstance(doc, Mapping):
            raise GanavError(f"{where}: expected a mapping with 'classes' and 'groups'")
        unknown = sorted(set(doc) - ALLOWED_KEYS)
        if unknown:
            raise GanavError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(ALLOWED_KEYS))}")
        classes, self.label_format, colours = _parse_classes(doc, where)
        name = str(doc.get("name") or self.root.resolve().name)
        grouping = build_grouping(doc, classes, name=name, dataset=name, where=where)
        if self.label_format == "colours":
            self._colours = ColourTable(colours, [cid for cid, _ in classes]).with_values(grouping.lut)
        else:
            self._known = np.zeros(256, dtype=bool)
            self._known[[cid for cid, _ in classes]] = True
        super().__init__(self._list_frames(), grouping, transform, where=f"{self.root} (split {self.split})")

    def _list_frames(self) -> list[Frame]:
        if self.split == "all":
            images = sorted(p for p in self.image_dir.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
            names = [p.relative_to(self.image_dir).with_suffix("").as_posix() for p in images]
            return [self._frame(n, None) for n in names]
        split_file = find_split_file(self.root, self.split)
        if split_file is None:
            raise GanavError(f"{self.root}: no split file {self.split}.txt (in the folder or splits/); "
                             "give a path, or use split 'all'")
        names = [f"{r.sequence}/{r.stem}" if r.sequence else r.stem for r in read_split_file(split_file)]
        return [self._frame(n, split_file) for n in names]

    def _frame(self, name: str, split_file: Path | None) -> Frame:
        source = f" (listed in {split_file})" if split_file else ""
        candidates = (self.image_dir / f"{name}{s}" for s in IMAGE_SUFFIXES)
        image = next((path for path in candidates if path.is_file()), None)
        if image is None:
            raise GanavError(f"{self.image_dir / name}.png: image not found{source}")
        label = self.label_dir / f"{name}.png"
        if not label.is_file():
            raise GanavError(f"{label}: label not found for image {image}{source}")
        return Frame(name, image, label)

    def read_group_label(self, path: Path) -> np.ndarray:
        if self.label_format == "colours":
            return self._colours.lookup(read_colour_label(path), path)
        ids = read_id_label(path)
        known = self._known[ids]
        if not known.all():
            bad = np.unique(ids[~known])
            raise GanavError(f"{path}: label ids {', '.join(map(str, bad[:5].tolist()))} are not classes "
                             f"in {self.root / CONFIG_FILE}")
        return self.grouping.apply(ids)
