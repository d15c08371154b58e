"""Tiny datasets in the real layouts, built by the tests (no download)."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ganav_core.groups import RUGD_CLASSES

# A scene grammar: sky on top, then a band of trees, then ground of one of these classes, a water pond.
_SKY, _TREE, _WATER = 6, 3, 5
_GROUNDS = (9, 2, 0)  # asphalt, grass, dirt
_TINT = {6: (120, 160, 230), 3: (30, 110, 30), 5: (40, 90, 160), 9: (90, 90, 95), 2: (60, 140, 50), 0: (130, 90, 50)}


def scene(rng: np.random.Generator, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """(RGB image, RUGD class ids) of a random simple scene."""
    ids = np.full((h, w), _GROUNDS[rng.integers(len(_GROUNDS))], dtype=np.uint8)
    horizon = int(h * rng.uniform(0.25, 0.45))
    ids[:horizon] = _SKY
    ids[horizon:horizon + max(2, h // 10)] = _TREE
    cy, cx = int(h * rng.uniform(0.65, 0.85)), int(w * rng.uniform(0.2, 0.8))
    yy, xx = np.mgrid[:h, :w]
    ids[((yy - cy) / (h * 0.1)) ** 2 + ((xx - cx) / (w * 0.2)) ** 2 < 1] = _WATER
    rgb = np.zeros((h, w, 3), dtype=np.float32)
    for cid, tint in _TINT.items():
        rgb[ids == cid] = tint
    rgb += rng.normal(0, 12, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8), ids


def rugd_colour_label(ids: np.ndarray) -> np.ndarray:
    table = np.zeros((256, 3), dtype=np.uint8)
    for c in RUGD_CLASSES:
        table[c.id] = c.rgb
    return table[ids]


def make_rugd_tree(root: Path, sequences=("seq-a", "seq-b"), frames: int = 4, size=(48, 64), seed: int = 0) -> Path:
    """RUGD_frames-with-annotations/<seq>/<seq>_NNNNN.png + RUGD_annotations/<seq>/... (colour labels)."""
    rng = np.random.default_rng(seed)
    for seq in sequences:
        img_dir = root / "RUGD_frames-with-annotations" / seq
        lab_dir = root / "RUGD_annotations" / seq
        img_dir.mkdir(parents=True, exist_ok=True)
        lab_dir.mkdir(parents=True, exist_ok=True)
        for i in range(frames):
            rgb, ids = scene(rng, *size)
            name = f"{seq}_{i:05d}.png"
            cv2.imwrite(str(img_dir / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
            cv2.imwrite(str(lab_dir / name), cv2.cvtColor(rugd_colour_label(ids), cv2.COLOR_RGB2BGR))
    return root
