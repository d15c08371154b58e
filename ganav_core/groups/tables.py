"""Terrain groups and the dataset class tables (the GA-Nav paper's groups; the RUGD and RELLIS-3D
datasets' own class lists). Data only, no logic.

Group ids keep the reference code's order so checkpoints stay comparable.
"""
from __future__ import annotations

from typing import NamedTuple

IGNORE_INDEX = 255


class TerrainGroup(NamedTuple):
    id: int
    name: str
    rgb: tuple[int, int, int]


GROUPS: tuple[TerrainGroup, ...] = (
    TerrainGroup(0, "background", (0, 0, 0)),
    TerrainGroup(1, "smooth", (0, 128, 0)),
    TerrainGroup(2, "rough", (255, 255, 0)),
    TerrainGroup(3, "bumpy", (255, 128, 0)),
    TerrainGroup(4, "forbidden", (255, 0, 0)),
    TerrainGroup(5, "obstacle", (0, 0, 128)),
)
GROUP_NAMES: tuple[str, ...] = tuple(g.name for g in GROUPS)


class DatasetClass(NamedTuple):
    id: int
    name: str
    rgb: tuple[int, int, int]


# RUGD: train id = official id - 1; the void colour (0, 0, 0) maps to IGNORE_INDEX.
RUGD_CLASSES: tuple[DatasetClass, ...] = (
    DatasetClass(0, "dirt", (108, 64, 20)),
    DatasetClass(1, "sand", (255, 229, 204)),
    DatasetClass(2, "grass", (0, 102, 0)),
    DatasetClass(3, "tree", (0, 255, 0)),
    DatasetClass(4, "pole", (0, 153, 153)),
    DatasetClass(5, "water", (0, 128, 255)),
    DatasetClass(6, "sky", (0, 0, 255)),
    DatasetClass(7, "vehicle", (255, 255, 0)),
    DatasetClass(8, "container/generic-object", (255, 0, 127)),
    DatasetClass(9, "asphalt", (64, 64, 64)),
    DatasetClass(10, "gravel", (255, 128, 0)),
    DatasetClass(11, "building", (255, 0, 0)),
    DatasetClass(12, "mulch", (153, 76, 0)),
    DatasetClass(13, "rock-bed", (102, 102, 0)),
    DatasetClass(14, "log", (102, 0, 0)),
    DatasetClass(15, "bicycle", (0, 255, 128)),
    DatasetClass(16, "person", (204, 153, 255)),
    DatasetClass(17, "fence", (102, 0, 204)),
    DatasetClass(18, "bush", (255, 153, 204)),
    DatasetClass(19, "sign", (0, 102, 102)),
    DatasetClass(20, "rock", (153, 204, 255)),
    DatasetClass(21, "bridge", (102, 255, 255)),
    DatasetClass(22, "concrete", (101, 101, 11)),
    DatasetClass(23, "picnic-table", (114, 85, 47)),
)
RUGD_VOID_RGB = (0, 0, 0)

# The reference code's 6-group RUGD list (bush -> obstacle there; the paper's table says forbidden).
RUGD_6_GROUPS: tuple[int, ...] = (2, 2, 2, 5, 5, 4, 0, 5, 5, 1, 2, 5, 2, 3, 5, 5, 5, 5, 5, 0, 3, 5, 1, 5)
# The reference code's 4-group list: background / navigable / water / obstacle.
RUGD_4_GROUP_NAMES: tuple[str, ...] = ("background", "navigable", "water", "obstacle")
RUGD_4_GROUPS: tuple[int, ...] = (1, 1, 1, 3, 3, 2, 0, 3, 3, 1, 1, 3, 1, 1, 3, 3, 3, 3, 3, 0, 1, 3, 1, 3)

# RELLIS-3D: sparse ids; ids not listed are void.
RELLIS_CLASSES: tuple[DatasetClass, ...] = (
    DatasetClass(0, "void", (0, 0, 0)),
    DatasetClass(1, "dirt", (108, 64, 20)),
    DatasetClass(3, "grass", (0, 102, 0)),
    DatasetClass(4, "tree", (0, 255, 0)),
    DatasetClass(5, "pole", (0, 153, 153)),
    DatasetClass(6, "water", (0, 128, 255)),
    DatasetClass(7, "sky", (0, 0, 255)),
    DatasetClass(8, "vehicle", (255, 255, 0)),
    DatasetClass(9, "object", (255, 0, 127)),
    DatasetClass(10, "asphalt", (64, 64, 64)),
    DatasetClass(12, "building", (255, 0, 0)),
    DatasetClass(15, "log", (102, 0, 0)),
    DatasetClass(17, "person", (204, 153, 255)),
    DatasetClass(18, "fence", (102, 0, 204)),
    DatasetClass(19, "bush", (255, 153, 204)),
    DatasetClass(23, "concrete", (170, 170, 170)),
    DatasetClass(27, "barrier", (41, 121, 255)),
    DatasetClass(31, "puddle", (134, 255, 239)),
    DatasetClass(33, "mud", (99, 66, 34)),
    DatasetClass(34, "rubble", (110, 22, 138)),
)
RELLIS_6_GROUPS: dict[int, int] = {
    0: 0, 1: 2, 3: 2, 4: 5, 5: 5, 6: 4, 7: 0, 8: 5, 9: 5, 10: 1, 12: 5,
    15: 5, 17: 5, 18: 5, 19: 4, 23: 1, 27: 5, 31: 4, 33: 3, 34: 3,
}

RUGD_CLASS_ID: dict[str, int] = {c.name: c.id for c in RUGD_CLASSES}
