"""Folder dataset: a user's images, label PNGs (ids or colours) and dataset.yaml."""
import numpy as np
import pytest
from PIL import Image

from ganav_core.data import FolderDataset
from ganav_core.errors import GanavError
from ganav_core.groups import GROUPS, IGNORE_INDEX

H, W = 6, 9
ID_YAML = """\
name: farm
classes:
  - {name: unlabelled, id: 0}
  - {name: path, id: 3}
  - {name: grass, id: 7}
  - {name: pond, id: 9}
groups:
  smooth: [path]
  rough: [grass]
  forbidden: [pond]
ignore: [unlabelled]
"""
COLOUR_YAML = """\
labels: colours
classes:
  - {name: path, colour: [200, 200, 200]}
  - {name: grass, colour: [0, 102, 0]}
  - {name: hedge, colour: [10, 20, 30]}
groups:
  rough: [path, grass]
  wall: [hedge]
palette:
  wall: [9, 9, 9]
"""


def make_folder(root, yaml_text, labels):
    """labels: {name: HxW ids or HxWx3 colours}; images are random."""
    rng = np.random.default_rng(1)
    (root / "images").mkdir(parents=True)
    (root / "labels").mkdir()
    (root / "dataset.yaml").write_text(yaml_text)
    images = {}
    for name, label in labels.items():
        (root / "images" / name).parent.mkdir(parents=True, exist_ok=True)
        (root / "labels" / name).parent.mkdir(parents=True, exist_ok=True)
        images[name] = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
        Image.fromarray(images[name]).save(root / "images" / f"{name}.png")
        Image.fromarray(label).save(root / "labels" / f"{name}.png")
    return images


def test_id_labels_grouped_by_the_yaml(tmp_path):
    rng = np.random.default_rng(0)
    ids = {n: rng.choice([0, 3, 7, 9], size=(H, W)).astype(np.uint8) for n in ("a", "b", "sub/c")}
    images = make_folder(tmp_path, ID_YAML, ids)
    ds = FolderDataset(tmp_path, "all")
    assert ds.names == ["a", "b", "sub/c"]
    g = ds.grouping
    assert g.group_names == ("smooth", "rough", "forbidden") and g.dataset == "farm"
    assert g.palette == (GROUPS[1].rgb, GROUPS[2].rgb, GROUPS[4].rgb)
    want = {0: IGNORE_INDEX, 3: 0, 7: 1, 9: 2}
    for i, name in enumerate(ds.names):
        raw = ds.load_raw(i)
        assert np.array_equal(raw.image, images[name])
        assert np.array_equal(raw.label, np.vectorize(want.get)(ids[name]))
    (tmp_path / "train.txt").write_text("sub/c\nb\n")
    assert FolderDataset(tmp_path, "train").names == ["sub/c", "b"]


def test_colour_labels(tmp_path):
    palette = np.array([[200, 200, 200], [0, 102, 0], [10, 20, 30]], np.uint8)
    classes = np.random.default_rng(2).integers(0, 3, size=(H, W))
    make_folder(tmp_path, COLOUR_YAML, {"f": palette[classes]})
    ds = FolderDataset(tmp_path)
    assert ds.grouping.palette[1] == (9, 9, 9)
    assert np.array_equal(ds.load_raw(0).label, np.array([0, 0, 1])[classes])
    bad = palette[classes].copy()
    bad[0, 0] = (7, 7, 7)
    Image.fromarray(bad).save(tmp_path / "labels" / "f.png")
    with pytest.raises(GanavError, match=r"labels/f.png: unknown label colour \(7, 7, 7\)"):
        ds.load_raw(0)


def test_unknown_id_and_bad_yaml(tmp_path):
    make_folder(tmp_path, ID_YAML, {"a": np.full((H, W), 5, np.uint8)})
    with pytest.raises(GanavError, match=r"labels/a.png: label ids 5 are not classes"):
        FolderDataset(tmp_path).load_raw(0)
    (tmp_path / "dataset.yaml").write_text(ID_YAML.replace("  forbidden: [pond]\n", ""))
    with pytest.raises(GanavError, match=r"dataset.yaml: class 'pond' is not assigned"):
        FolderDataset(tmp_path)
    (tmp_path / "dataset.yaml").write_text(ID_YAML.replace("{name: pond, id: 9}", "{name: pond}"))
    with pytest.raises(GanavError, match=r"class 'pond' has no id"):
        FolderDataset(tmp_path)
    (tmp_path / "dataset.yaml").write_text(ID_YAML.replace("id: 9", "id: 7"))
    with pytest.raises(GanavError, match=r"classes 'grass' and 'pond' share id 7"):
        FolderDataset(tmp_path)
    (tmp_path / "dataset.yaml").unlink()
    with pytest.raises(GanavError, match=r"dataset.yaml: not found"):
        FolderDataset(tmp_path)


def test_missing_folders_labels_and_splits(tmp_path):
    with pytest.raises(GanavError, match=r"dataset folder not found"):
        FolderDataset(tmp_path / "none")
    (tmp_path / "images").mkdir()
    with pytest.raises(GanavError, match=r"labels: label folder not found"):
        FolderDataset(tmp_path)
    (tmp_path / "images").rmdir()
    make_folder(tmp_path, ID_YAML, {"a": np.zeros((H, W), np.uint8), "b": np.zeros((H, W), np.uint8)})
    with pytest.raises(GanavError, match=r"no split file val.txt"):
        FolderDataset(tmp_path, "val")
    (tmp_path / "labels" / "b.png").unlink()
    with pytest.raises(GanavError, match=r"labels/b.png: label not found"):
        FolderDataset(tmp_path, "all")


def test_open_dataset_picks_the_class(tmp_path):
    from ganav_core.data import open_dataset

    make_folder(tmp_path, ID_YAML, {"a": np.zeros((H, W), np.uint8)})
    assert isinstance(open_dataset("folder", tmp_path, "all"), FolderDataset)
    with pytest.raises(GanavError, match="defines its grouping"):
        open_dataset("folder", tmp_path, "all", grouping="rugd_6")
    with pytest.raises(GanavError, match="dataset must be one of rugd, rellis, folder"):
        open_dataset("kitti", tmp_path, "all")
