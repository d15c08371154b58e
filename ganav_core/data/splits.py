"""Split definitions: RUGD's official split by sequence, and split list files.

A list file names one frame per line. Accepted line forms (blank lines and `#` comments skipped):
- `frame` or `sequence/frame`, with or without an extension: the GA-Nav reference code's
  `train_ours.txt` (`trail-7/trail-7_00411`) and any plain list of frame names;
- `image_path label_path` pairs: RELLIS-3D's official `train.lst`
  (`00000/pylon_camera_node/frame000104-1581624663_149.jpg 00000/pylon_camera_node_label_id/...png`).
Each line becomes a `FrameRef(sequence, stem)`; the dataset resolves it in its own layout.
"""
from __future__ import annotations

from pathlib import Path, PurePosixPath
from typing import NamedTuple

from ..errors import GanavError

# The RUGD paper's split by sequence (also the official site's); the reference code's random
# 5210/1401/833-image split comes as list files (train_ours.txt, val_ours.txt, test_ours.txt).
RUGD_OFFICIAL_SPLITS: dict[str, tuple[str, ...]] = {
    "train": ("park-2", "trail", "trail-3", "trail-4", "trail-6", "trail-9", "trail-10", "trail-11",
              "trail-12", "trail-14", "trail-15", "village"),
    "val": ("park-8", "trail-5"),
    "test": ("creek", "park-1", "trail-7", "trail-13"),
}

# Sub-folders of the raw RELLIS-3D layout that the flattened layout (and frame names) leave out.
RELLIS_CAMERA_DIRS = ("pylon_camera_node", "pylon_camera_node_label_id")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")


class FrameRef(NamedTuple):
    sequence: str | None  # None when the line names only the frame
    stem: str


def _parse_path(text: str) -> FrameRef:
    path = PurePosixPath(text.replace("\\", "/"))
    parts = [p for p in path.parts if p not in (".", "") and p not in RELLIS_CAMERA_DIRS]
    stem = parts[-1]
    if PurePosixPath(stem).suffix.lower() in IMAGE_SUFFIXES:
        stem = PurePosixPath(stem).stem
    sequence = "/".join(parts[:-1]) or None
    return FrameRef(sequence, stem)


def read_split_file(path: str | Path) -> list[FrameRef]:
    """The frames a list file names, in file order; a missing, empty or malformed file is a GanavError."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise GanavError(f"{path}: cannot read split file ({exc.strerror or exc})") from exc
    frames: list[FrameRef] = []
    for number, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.split()
        if len(fields) > 2:
            raise GanavError(f"{path}:{number}: expected a frame name or an 'image label' pair, got {raw.strip()!r}")
        frames.append(_parse_path(fields[0]))
    if not frames:
        raise GanavError(f"{path}: split file names no frames")
    return frames


def find_split_file(root: Path, split: str, suffixes: tuple[str, ...] = (".txt", ".lst")) -> Path | None:
    """`split` as a path to a file, else `root/split`, `root/split.txt|.lst`, `root/splits/...`."""
    given = Path(split)
    if given.is_file():
        return given
    for folder in (root, root / "splits", root / "split"):
        for suffix in ("",) + suffixes:
            candidate = folder / f"{split}{suffix}"
            if candidate.is_file():
                return candidate
    return None
