"""Reading images and label PNGs, and turning colour labels into class ids, all vectorised.

Every problem with a file (missing, unreadable, wrong kind, unknown colour) is a GanavError naming it.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import cv2
import numpy as np

from ..errors import GanavError

# Keep the pixel layout as stored: a JPEG's EXIF rotation must not turn the image against its label.
_COLOUR_FLAGS = cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION


def _read(path: Path, flags: int) -> np.ndarray:
    if not path.is_file():
        raise GanavError(f"{path}: file not found")
    try:
        data = np.fromfile(path, dtype=np.uint8)  # also reads non-ASCII paths, unlike cv2.imread
    except OSError as exc:
        raise GanavError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    image = cv2.imdecode(data, flags) if data.size else None
    if image is None:
        raise GanavError(f"{path}: not a readable image (corrupt or unsupported format)")
    return image


def read_image(path: str | Path) -> np.ndarray:
    """An RGB uint8 image (H x W x 3)."""
    path = Path(path)
    image = _read(path, _COLOUR_FLAGS)
    if image.dtype != np.uint8:
        raise GanavError(f"{path}: expected an 8-bit image, got {image.dtype}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_colour_label(path: str | Path) -> np.ndarray:
    """A colour-coded label as RGB uint8 (H x W x 3)."""
    return read_image(path)


def read_id_label(path: str | Path) -> np.ndarray:
    """A label PNG of class ids (H x W uint8). A 3-channel file with equal channels is accepted."""
    path = Path(path)
    label = _read(path, cv2.IMREAD_UNCHANGED)
    if label.ndim == 3:
        if label.shape[2] == 4:
            label = label[:, :, :3]
        if not (np.array_equal(label[:, :, 0], label[:, :, 1]) and np.array_equal(label[:, :, 0], label[:, :, 2])):
            raise GanavError(f"{path}: expected a single-channel label of class ids, got a colour image")
        label = label[:, :, 0]
    if label.dtype != np.uint8:
        top = int(label.max()) if label.size else 0
        if label.dtype.kind not in "ui" or top > 255 or (label.size and int(label.min()) < 0):
            raise GanavError(f"{path}: class ids must be 0..255, found {top} ({label.dtype})")
        label = label.astype(np.uint8)
    return np.ascontiguousarray(label)


def check_same_size(image: np.ndarray, label: np.ndarray, image_path: Path, label_path: Path) -> None:
    if image.shape[:2] != label.shape[:2]:
        raise GanavError(
            f"{label_path}: label is {label.shape[1]} x {label.shape[0]} but image {image_path} is "
            f"{image.shape[1]} x {image.shape[0]} (W x H)"
        )


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 -> (...) uint32 holding 0xRRGGBB."""
    rgb = np.asarray(rgb)
    return (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2].astype(np.uint32)


class ColourTable:
    """Colour -> value lookup without per-pixel Python: pack RGB to 24 bits, hash by a modulus.

    The modulus is the smallest one that gives every known colour its own slot, so a lookup is one
    `%` and two gathers; a pixel whose slot holds another colour is unknown.
    """

    MAX_MODULUS = 1 << 16

    def __init__(self, colours: Iterable[Sequence[int]], values: Iterable[int]) -> None:
        colours = np.asarray(list(colours), dtype=np.int64).reshape(-1, 3)
        values = np.asarray(list(values), dtype=np.int64)
        if len(colours) != len(values) or not len(colours):
            raise ValueError("ColourTable needs one value per colour")
        if (colours < 0).any() or (colours > 255).any() or (values < 0).any() or (values > 255).any():
            raise ValueError("colours and values must be 0..255")
        packed = pack_rgb(colours.astype(np.uint8)).astype(np.int64)
        unique, first = np.unique(packed, return_index=True)
        if len(unique) != len(packed):
            twice = next(i for i in range(len(packed)) if i not in set(first.tolist()))
            raise GanavError(f"colour {tuple(int(c) for c in colours[twice])} is given to two classes")
        self.modulus = next((m for m in range(len(packed), self.MAX_MODULUS)
                             if len(np.unique(packed % m)) == len(packed)), 1 << 24)
        # Slots no colour uses hold a key no 24-bit colour can equal.
        self.slot_keys = np.full(self.modulus, 1 << 24, dtype=np.uint32)
        self.slot_values = np.zeros(self.modulus, dtype=np.uint8)
        slots = packed % self.modulus
        self.slot_keys[slots] = packed
        self.slot_values[slots] = values

    def with_values(self, values_lut: np.ndarray) -> ColourTable:
        """The same colours mapped through a 256-entry table (e.g. class id -> group id)."""
        table = object.__new__(ColourTable)
        table.modulus, table.slot_keys = self.modulus, self.slot_keys
        table.slot_values = np.asarray(values_lut, dtype=np.uint8)[self.slot_values]
        return table

    def lookup(self, rgb: np.ndarray, where: str | Path) -> np.ndarray:
        """RGB label (H x W x 3 uint8) -> values (H x W uint8); an unknown colour is a GanavError."""
        packed = pack_rgb(rgb)
        slots = packed % np.uint32(self.modulus)
        known = self.slot_keys[slots] == packed
        if not known.all():
            bad = packed[~known]
            first = int(bad[0])
            colour = (first >> 16, (first >> 8) & 255, first & 255)
            kinds = np.unique(bad).size
            more = f" and {kinds - 1} other unknown colours" if kinds > 1 else ""
            raise GanavError(
                f"{where}: unknown label colour {colour} in {bad.size} pixels{more}; "
                "it is not in the dataset's colour table"
            )
        return self.slot_values[slots]
