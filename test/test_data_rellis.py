"""RELLIS-3D dataset: the raw layout it ships, the flattened one, its .lst split files, id labels."""
import numpy as np
import pytest
from PIL import Image

from ganav_core.data import RellisDataset
from ganav_core.errors import GanavError
from ganav_core.groups import RELLIS_6_GROUPS

H, W = 8, 12
IDS = np.array(sorted(RELLIS_6_GROUPS) + [2, 11, 40])  # 2, 11, 40: ids RELLIS-3D does not use


def _frame_name(n):
    return f"frame{n:06d}-1581624652_{n:03d}"


def make_rellis(root, layout, sequences=("00000", "00001"), frames=2, seed=0):
    rng = np.random.default_rng(seed)
    truth = {}
    for seq in sequences:
        if layout == "raw":
            image_dir = root / "Rellis-3D" / seq / "pylon_camera_node"
            label_dir = root / "Rellis-3D" / seq / "pylon_camera_node_label_id"
        else:
            image_dir, label_dir = root / "image" / seq, root / "annotation" / seq
        image_dir.mkdir(parents=True)
        label_dir.mkdir(parents=True)
        for n in range(frames):
            stem = _frame_name(n)
            image = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
            ids = IDS[rng.integers(0, len(IDS), size=(H, W))].astype(np.uint8)
            Image.fromarray(image).save(image_dir / f"{stem}.jpg", quality=95)
            Image.fromarray(ids, mode="L").save(label_dir / f"{stem}.png")
            truth[f"{seq}/{stem}"] = (np.array(Image.open(image_dir / f"{stem}.jpg")), ids)
    return truth


def _expected(ids):
    return np.vectorize(lambda i: RELLIS_6_GROUPS.get(int(i), 0))(ids)  # unlisted ids are void


def _official_lst(path, names):
    lines = [f"{n.split('/')[0]}/pylon_camera_node/{n.split('/')[1]}.jpg "
             f"{n.split('/')[0]}/pylon_camera_node_label_id/{n.split('/')[1]}.png" for n in names]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("layout", ["raw", "flat"])
def test_both_layouts_read_the_official_lst(tmp_path, layout):
    truth = make_rellis(tmp_path, layout)
    names = sorted(truth)
    _official_lst(tmp_path / "train.lst", names[:3])
    ds = RellisDataset(tmp_path, "train", "rellis_6")
    assert ds.names == names[:3]
    for i, name in enumerate(ds.names):
        raw = ds.load_raw(i)
        image, ids = truth[name]
        assert np.array_equal(raw.label, _expected(ids))
        assert np.abs(raw.image.astype(int) - image).mean() < 1.0  # JPEG decoders may differ by a unit
    assert sorted(RellisDataset(tmp_path, "all").names) == names


def test_raw_layout_given_the_rellis_folder_and_txt_names(tmp_path):
    truth = make_rellis(tmp_path, "raw")
    data = tmp_path / "Rellis-3D"
    (data / "val.txt").write_text(f"00001/{_frame_name(1)}\n")
    ds = RellisDataset(data, "val")
    assert ds.names == [f"00001/{_frame_name(1)}"]
    assert np.array_equal(ds.load_raw(0).label, _expected(truth[ds.names[0]][1]))


def test_missing_folders_and_split_files(tmp_path):
    with pytest.raises(GanavError, match=r"RELLIS-3D root folder not found"):
        RellisDataset(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(GanavError, match=r"empty: not a RELLIS-3D folder"):
        RellisDataset(tmp_path / "empty")
    make_rellis(tmp_path / "r", "flat")
    with pytest.raises(GanavError, match=r"no split file test.lst or test.txt"):
        RellisDataset(tmp_path / "r", "test")
    (tmp_path / "r" / "test.txt").write_text(f"{_frame_name(0)}\n")
    with pytest.raises(GanavError, match=r"has no sequence folder"):
        RellisDataset(tmp_path / "r", "test")
    (tmp_path / "r" / "annotation" / "00000" / f"{_frame_name(1)}.png").unlink()
    with pytest.raises(GanavError, match=rf"annotation/00000/{_frame_name(1)}.png: label not found"):
        RellisDataset(tmp_path / "r", "all")


def test_bad_label_files(tmp_path):
    make_rellis(tmp_path, "flat", sequences=("00000",))
    ds = RellisDataset(tmp_path, "all")
    label = tmp_path / "annotation" / "00000" / f"{_frame_name(0)}.png"
    Image.fromarray(np.zeros((H, W, 3), np.uint8) + np.array([1, 2, 3], np.uint8)).save(label)
    with pytest.raises(GanavError, match=rf"{_frame_name(0)}.png: expected a single-channel label"):
        ds.load_raw(0)
    Image.fromarray(np.zeros((H, W - 1), np.uint8), mode="L").save(label)
    with pytest.raises(GanavError, match=r"label is 11 x 8 but image"):
        ds.load_raw(0)
    (tmp_path / "image" / "00000" / f"{_frame_name(1)}.jpg").write_bytes(b"\xff\xd8broken")
    with pytest.raises(GanavError, match=rf"{_frame_name(1)}.jpg: not a readable image"):
        ds.load_raw(1)
