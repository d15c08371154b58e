"""Robot-specific groupings: dataset classes -> terrain groups, applied through a 256-entry lookup table.

A grouping file (`params/groups/NAME.yaml`) is written for people:

    dataset: rugd
    groups:                      # group name -> dataset class names; ids follow this order
      background: [void, sky, sign]
      smooth: [asphalt, concrete]
      ...
    ignore: []                   # classes scored as IGNORE_INDEX (optional)
    palette: {smooth: [0, 128, 0]}   # optional; the six standard names default to GROUPS

Every class of the dataset must be in exactly one group or in `ignore`, every named class must
exist, and every group needs a class: anything else is a GanavError naming the culprit.
"""
from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import read_yaml
from ..errors import GanavError
from ..paths import params_dir
from .tables import GROUPS, IGNORE_INDEX, RELLIS_CLASSES, RUGD_CLASSES

RGB = tuple[int, int, int]
STANDARD_PALETTE: dict[str, RGB] = {g.name: g.rgb for g in GROUPS}

# RUGD's void colour has no class id; it lives at IGNORE_INDEX in the class-id space so a grouping
# can still send it to a group (the reference code scores void as background).
RUGD_VOID_ID = IGNORE_INDEX

# Class tables (label id, name) per dataset, and the class whose group unlisted ids take
# (RELLIS-3D ids are sparse and unlisted ids mean void; elsewhere unlisted ids are ignored).
DATASET_CLASSES: dict[str, tuple[tuple[int, str], ...]] = {
    "rugd": tuple((c.id, c.name) for c in RUGD_CLASSES) + ((RUGD_VOID_ID, "void"),),
    "rellis": tuple((c.id, c.name) for c in RELLIS_CLASSES),
}
UNLISTED_AS: dict[str, str] = {"rellis": "void"}


@dataclass(frozen=True, eq=False)
class Grouping:
    """Which terrain group each dataset class belongs to.

    `lut[class_id]` is the group id (IGNORE_INDEX for ignored classes and unknown ids). Two groupings
    are equal when they send the same classes of the same dataset to the same group names in the same
    order; the file name and the palette do not matter (they do not change what a network learns).
    """

    name: str
    dataset: str
    group_names: tuple[str, ...]
    palette: tuple[RGB, ...]
    classes: tuple[tuple[int, str], ...]  # (label id, class name) of the dataset
    class_groups: tuple[int, ...]  # group id per entry of `classes`, IGNORE_INDEX when ignored
    unlisted_as: str | None = None  # class whose group label ids missing from `classes` take
    lut: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lut = np.full(256, IGNORE_INDEX, dtype=np.uint8)
        if self.unlisted_as is not None:
            lut[:] = self.class_groups[self._class_index(self.unlisted_as)]
        ids = np.array([cid for cid, _ in self.classes], dtype=np.int64)
        lut[ids] = np.array(self.class_groups, dtype=np.uint8)
        lut.setflags(write=False)
        object.__setattr__(self, "lut", lut)

    @property
    def num_groups(self) -> int:
        return len(self.group_names)

    @property
    def palette_array(self) -> np.ndarray:
        """The palette as a (num_groups, 3) uint8 array."""
        return np.array(self.palette, dtype=np.uint8).reshape(-1, 3)

    def _class_index(self, class_name: str) -> int:
        for i, (_, name) in enumerate(self.classes):
            if name == class_name:
                return i
        raise GanavError(f"grouping {self.name}: no class {class_name!r} in dataset {self.dataset}")

    def group_of(self, class_name: str) -> int:
        """Group id of a class (IGNORE_INDEX when the grouping ignores it)."""
        return self.class_groups[self._class_index(class_name)]

    def apply(self, class_ids: np.ndarray) -> np.ndarray:
        """Class-id label (uint8) -> group-id label (uint8), one table lookup."""
        return self.lut[class_ids]

    # -- comparison and checkpoint metadata ---------------------------------------------------------
    def _key(self) -> tuple:
        return (self.dataset, self.group_names, self.classes, self.class_groups, self.unlisted_as)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Grouping) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def difference(self, other: Grouping) -> str | None:
        """A one-line description of the first way `other` differs from this grouping, or None."""
        if self.group_names != other.group_names:
            return (f"groups {', '.join(self.group_names)} of {self.name} vs "
                    f"{', '.join(other.group_names)} of {other.name}")
        if self.dataset != other.dataset:
            return f"dataset {self.dataset} of {self.name} vs {other.dataset} of {other.name}"
        theirs = dict(zip((n for _, n in other.classes), other.class_groups))
        for (_, cls), gid in zip(self.classes, self.class_groups):
            if theirs.get(cls, -1) != gid:
                return (f"class {cls!r} is {_group_label(self, gid)} in {self.name} but "
                        f"{_group_label(other, theirs.get(cls, -1))} in {other.name}")
        if self != other:
            return f"class tables of {self.name} and {other.name} differ"
        return None

    def check_same(self, other: Grouping, what: str = "checkpoint") -> None:
        """Raise a GanavError saying how `other` differs, e.g. a checkpoint trained on another grouping."""
        diff = self.difference(other)
        if diff is not None:
            raise GanavError(f"{what} grouping {self.name} does not match {other.name}: {diff}")

    def to_metadata(self) -> dict[str, Any]:
        """Plain types only (str, int, list, dict), so `torch.load(weights_only=True)` reads it back."""
        return {
            "name": self.name,
            "dataset": self.dataset,
            "group_names": list(self.group_names),
            "palette": [list(c) for c in self.palette],
            "classes": [[cid, name] for cid, name in self.classes],
            "class_groups": list(self.class_groups),
            "unlisted_as": self.unlisted_as,
        }

    @classmethod
    def from_metadata(cls, data: Mapping[str, Any]) -> Grouping:
        try:
            classes = tuple((int(cid), str(name)) for cid, name in data["classes"])
            grouping = cls(
                name=str(data["name"]),
                dataset=str(data["dataset"]),
                group_names=tuple(str(n) for n in data["group_names"]),
                palette=tuple(_rgb(c, "palette") for c in data["palette"]),
                classes=classes,
                class_groups=tuple(int(g) for g in data["class_groups"]),
                unlisted_as=data.get("unlisted_as"),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise GanavError(f"grouping metadata is incomplete or malformed ({exc})") from exc
        if len(grouping.palette) != grouping.num_groups or len(grouping.class_groups) != len(classes):
            raise GanavError(f"grouping metadata {grouping.name}: list lengths do not match")
        return grouping


def _group_label(grouping: Grouping, gid: int) -> str:
    if gid == IGNORE_INDEX:
        return "ignored"
    if 0 <= gid < grouping.num_groups:
        return grouping.group_names[gid]
    return "absent"


def _rgb(value: Any, where: str) -> RGB:
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in value)):
        raise GanavError(f"{where}: expected three integers 0..255 (R, G, B), got {value!r}")
    return (int(value[0]), int(value[1]), int(value[2]))


def _unknown_class(name: Any, known: Sequence[str], where: str, dataset: str) -> GanavError:
    close = difflib.get_close_matches(str(name), known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return GanavError(f"{where}: unknown class {name!r} for dataset {dataset}{hint}")


def build_grouping(
    document: Any,
    classes: Sequence[tuple[int, str]],
    *,
    name: str,
    dataset: str,
    where: str,
    unlisted_as: str | None = None,
) -> Grouping:
    """Validate a grouping mapping (`groups`, optional `ignore` and `palette`) against a class table."""
    if not isinstance(document, Mapping):
        raise GanavError(f"{where}: expected a mapping with a 'groups' key")
    groups = document.get("groups")
    if not isinstance(groups, Mapping) or not groups:
        raise GanavError(f"{where}: 'groups' must map group names to lists of class names")
    if len(groups) >= IGNORE_INDEX:
        raise GanavError(f"{where}: at most {IGNORE_INDEX - 1} groups")
    known = [n for _, n in classes]
    assigned: dict[str, int] = {}

    def assign(cls_name: Any, gid: int, label: str) -> None:
        if cls_name not in known:
            raise _unknown_class(cls_name, known, f"{where}: {label}", dataset)
        if cls_name in assigned:
            first = "ignore" if assigned[cls_name] == IGNORE_INDEX else f"group {group_names[assigned[cls_name]]!r}"
            raise GanavError(f"{where}: class {cls_name!r} is in both {first} and {label}")
        assigned[cls_name] = gid

    group_names: list[str] = []
    for gid, (gname, members) in enumerate(groups.items()):
        group_names.append(str(gname))
        if members is None or (isinstance(members, (list, tuple)) and not members):
            raise GanavError(f"{where}: group {gname!r} has no classes")
        if isinstance(members, str):
            members = [members]
        if not isinstance(members, (list, tuple)):
            raise GanavError(f"{where}: group {gname!r} must list class names, got {members!r}")
        for member in members:
            assign(member, gid, f"group {gname!r}")
    ignored = document.get("ignore") or []
    if isinstance(ignored, str):
        ignored = [ignored]
    for member in ignored:
        assign(member, IGNORE_INDEX, "ignore")
    missing = [n for n in known if n not in assigned]
    if missing:
        raise GanavError(
            f"{where}: class {missing[0]!r} is not assigned to any group"
            + (f" (nor are {', '.join(map(repr, missing[1:]))})" if len(missing) > 1 else "")
            + "; add it to a group or to 'ignore'"
        )
    if unlisted_as is not None and assigned[unlisted_as] == IGNORE_INDEX:
        unlisted_as = None  # ignoring the void class ignores unlisted ids too
    return Grouping(
        name=name,
        dataset=dataset,
        group_names=tuple(group_names),
        palette=_palette(document.get("palette"), group_names, where),
        classes=tuple((int(cid), n) for cid, n in classes),
        class_groups=tuple(assigned[n] for n in known),
        unlisted_as=unlisted_as,
    )


def _palette(given: Any, group_names: Sequence[str], where: str) -> tuple[RGB, ...]:
    given = given or {}
    if not isinstance(given, Mapping):
        raise GanavError(f"{where}: 'palette' must map group names to [R, G, B]")
    extra = [k for k in given if k not in group_names]
    if extra:
        raise GanavError(f"{where}: palette names {extra[0]!r}, which is not a group")
    colours = []
    for gname in group_names:
        if gname in given:
            colours.append(_rgb(given[gname], f"{where}: palette.{gname}"))
        elif gname in STANDARD_PALETTE:
            colours.append(STANDARD_PALETTE[gname])
        else:
            raise GanavError(f"{where}: group {gname!r} needs a colour under 'palette' (not a standard group name)")
    return tuple(colours)


def grouping_names() -> list[str]:
    """The groupings shipped under params/groups (file stems)."""
    return sorted(p.stem for p in (params_dir() / "groups").glob("*.yaml"))


def load_grouping(name_or_path: str | Path) -> Grouping:
    """Load `params/groups/NAME.yaml` by name, or a grouping YAML file by path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml") and not path.exists():
        path = params_dir() / "groups" / f"{name_or_path}.yaml"
        if not path.is_file():
            raise GanavError(
                f"grouping {name_or_path!r} not found in {path.parent}; "
                f"available: {', '.join(grouping_names()) or 'none'}"
            )
    document = read_yaml(path)
    where = str(path)
    if not isinstance(document, Mapping):
        raise GanavError(f"{where}: expected a mapping with 'dataset' and 'groups'")
    unknown = sorted(set(document) - {"dataset", "groups", "ignore", "palette", "description"})
    if unknown:
        raise GanavError(f"{where}: unknown key {unknown[0]!r}; allowed: dataset, groups, ignore, palette, description")
    dataset = document.get("dataset")
    if dataset not in DATASET_CLASSES:
        raise GanavError(f"{where}: dataset must be one of {', '.join(DATASET_CLASSES)}, got {dataset!r}")
    return build_grouping(
        document, DATASET_CLASSES[dataset], name=path.stem, dataset=dataset, where=where,
        unlisted_as=UNLISTED_AS.get(dataset),
    )


# -- drawing ----------------------------------------------------------------------------------------
def _palette_table(palette: Grouping | Iterable[Sequence[int]] | np.ndarray) -> np.ndarray:
    """A 256 x 3 colour table; ids beyond the palette (IGNORE_INDEX included) stay black."""
    colours = palette.palette_array if isinstance(palette, Grouping) else np.asarray(palette, dtype=np.uint8)
    table = np.zeros((256, 3), dtype=np.uint8)
    table[: len(colours)] = colours.reshape(-1, 3)
    return table


def colorize(group_mask: np.ndarray, palette: Grouping | Iterable[Sequence[int]] | np.ndarray) -> np.ndarray:
    """Group-id mask (H x W, integer) -> RGB image (H x W x 3 uint8) in the palette's colours."""
    mask = np.asarray(group_mask)
    if mask.dtype != np.uint8:
        mask = np.clip(mask, 0, 255).astype(np.uint8)
    return _palette_table(palette)[mask]


def overlay(
    rgb: np.ndarray,
    group_mask: np.ndarray,
    palette: Grouping | Iterable[Sequence[int]] | np.ndarray,
    alpha: float = 0.5,
) -> np.ndarray:
    """Blend the palette colours over `rgb` (uint8 H x W x 3) with weight `alpha`.

    Pixels whose id has no palette colour (IGNORE_INDEX) keep the camera colour.
    """
    if rgb.shape[:2] != np.shape(group_mask):
        raise GanavError(f"overlay: image {rgb.shape[:2]} and mask {np.shape(group_mask)} sizes differ")
    table = _palette_table(palette)
    n_colours = len(palette.palette) if isinstance(palette, Grouping) else len(np.asarray(palette).reshape(-1, 3))
    mask = np.asarray(group_mask)
    colours = colorize(mask, table)
    blended = rgb.astype(np.float32) * (1.0 - alpha) + colours.astype(np.float32) * alpha
    blended = np.clip(blended + 0.5, 0, 255).astype(np.uint8)
    keep = (mask >= n_colours) | (mask < 0)
    return np.where(keep[..., None], rgb, blended)
