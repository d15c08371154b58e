"""RUGD dataset on a tiny fixture tree in the dataset's exact layout (files written with Pillow)."""
import numpy as np
import pytest
import torch
from PIL import Image

from ganav_core.data import RUGD_OFFICIAL_SPLITS, NormalizeOnly, RugdDataset, rugd_class_ids
from ganav_core.data.transforms import MEAN_RGB, STD_RGB
from ganav_core.errors import GanavError
from ganav_core.groups import RUGD_4_GROUPS, RUGD_6_GROUPS, RUGD_CLASSES, load_grouping

H, W = 10, 14
COLOURS = np.array([c.rgb for c in RUGD_CLASSES] + [(0, 0, 0)], dtype=np.uint8)  # index 24 = void


def _expected_groups(class_index, table):
    """Independent oracle: reference group list per class, void (index 24) -> background 0."""
    lut = np.array(list(table) + [0])
    return lut[class_index]


def make_rugd(root, sequences, frames=2, seed=0):
    """Write RUGD_frames-with-annotations/<seq>/<seq>_<n>.png and the colour labels; return the truth."""
    rng = np.random.default_rng(seed)
    truth = {}
    for seq in sequences:
        (root / "RUGD_frames-with-annotations" / seq).mkdir(parents=True, exist_ok=True)
        (root / "RUGD_annotations" / seq).mkdir(parents=True, exist_ok=True)
        for n in range(frames):
            stem = f"{seq}_{n * 5:05d}"
            image = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
            classes = rng.integers(0, len(COLOURS), size=(H, W))
            Image.fromarray(image).save(root / "RUGD_frames-with-annotations" / seq / f"{stem}.png")
            Image.fromarray(COLOURS[classes]).save(root / "RUGD_annotations" / seq / f"{stem}.png")
            truth[f"{seq}/{stem}"] = (image, classes)
    return truth


@pytest.fixture()
def rugd(tmp_path):
    sequences = RUGD_OFFICIAL_SPLITS["test"] + RUGD_OFFICIAL_SPLITS["val"]
    return tmp_path, make_rugd(tmp_path, sequences)


def test_colour_lookup_is_the_class_table():
    classes = np.arange(len(COLOURS)).reshape(1, -1)
    ids = rugd_class_ids(COLOURS[classes])
    assert ids[0, :24].tolist() == list(range(24)) and ids[0, 24] == 255


def test_official_test_split_reads_images_and_grouped_labels(rugd):
    root, truth = rugd
    ds = RugdDataset(root, "test", "rugd_6")
    expected_names = sorted(k for k in truth if k.split("/")[0] in RUGD_OFFICIAL_SPLITS["test"])
    assert sorted(ds.names) == expected_names and len(ds) == 8
    for i, name in enumerate(ds.names):
        raw = ds.load_raw(i)
        image, classes = truth[name]
        assert raw.name == name and raw.image.dtype == np.uint8
        assert np.array_equal(raw.image, image)
        assert np.array_equal(raw.label, _expected_groups(classes, RUGD_6_GROUPS))
    x, y = ds[0]
    assert x.dtype == torch.float32 and x.shape == (3, H, W)
    assert y.dtype == torch.int64 and y.shape == (H, W)
    raw = ds.load_raw(0)
    want = (raw.image[..., 1].astype(np.float32) - MEAN_RGB[1]) / STD_RGB[1]
    assert torch.allclose(x[1], torch.from_numpy(want), atol=1e-5)


def test_another_grouping_and_val_split(rugd):
    root, truth = rugd
    ds = RugdDataset(root, "val", load_grouping("rugd_4"), NormalizeOnly())
    assert {n.split("/")[0] for n in ds.names} == set(RUGD_OFFICIAL_SPLITS["val"])
    raw = ds.load_raw(1)
    assert np.array_equal(raw.label, _expected_groups(truth[raw.name][1], RUGD_4_GROUPS))


def test_reference_list_file_and_bare_frame_names(rugd):
    root, truth = rugd
    (root / "train_ours.txt").write_text("creek/creek_00005\n\n# comment\ntrail-5/trail-5_00000\n")
    ds = RugdDataset(root, "train_ours", "rugd_6")
    assert ds.names == ["creek/creek_00005", "trail-5/trail-5_00000"]
    listing = root / "mine.txt"
    listing.write_text("park-1_00000.png\ntrail-13_00005\n")
    ds = RugdDataset(root, str(listing), "rugd_6")
    assert ds.names == ["park-1/park-1_00000", "trail-13/trail-13_00005"]
    assert np.array_equal(ds.load_raw(1).image, truth["trail-13/trail-13_00005"][0])


def test_all_split_lists_every_sequence(rugd):
    root, truth = rugd
    assert sorted(RugdDataset(root, "all").names) == sorted(truth)


def test_missing_folders_and_sequences(tmp_path, rugd):
    with pytest.raises(GanavError, match=r"RUGD root folder not found"):
        RugdDataset(tmp_path / "nowhere", "test")
    (tmp_path / "empty").mkdir()
    with pytest.raises(GanavError, match=r"empty/RUGD_frames-with-annotations: RUGD image folder not found"):
        RugdDataset(tmp_path / "empty", "test")
    root, _ = rugd
    with pytest.raises(GanavError, match=r"RUGD_frames-with-annotations/park-2: RUGD sequence 'park-2'"):
        RugdDataset(root, "train")
    with pytest.raises(GanavError, match=r"no split 'bogus'"):
        RugdDataset(root, "bogus")
    (root / "RUGD_annotations" / "creek" / "creek_00000.png").unlink()
    with pytest.raises(GanavError, match=r"RUGD_annotations/creek/creek_00000.png: label not found"):
        RugdDataset(root, "test")
    (root / "bad.txt").write_text("creek/creek_99999\n")
    with pytest.raises(GanavError, match=r"creek_99999.png: image not found \(listed in .*bad.txt\)"):
        RugdDataset(root, "bad")


def test_wrong_dataset_grouping_is_rejected(rugd):
    root, _ = rugd
    with pytest.raises(GanavError, match=r"grouping rellis_6 is for dataset rellis, not rugd"):
        RugdDataset(root, "test", "rellis_6")


def test_bad_files_name_the_file(rugd):
    root, _ = rugd
    ds = RugdDataset(root, "test")
    index = {n: i for i, n in enumerate(ds.names)}
    # unknown colour: the message names the file and the colour
    label_path = root / "RUGD_annotations" / "creek" / "creek_00000.png"
    label = np.array(Image.open(label_path))
    label[3, 4] = (1, 2, 3)
    Image.fromarray(label).save(label_path)
    with pytest.raises(GanavError, match=r"creek_00000.png: unknown label colour \(1, 2, 3\) in 1 pixels"):
        ds.load_raw(index["creek/creek_00000"])
    # size mismatch
    other = root / "RUGD_annotations" / "creek" / "creek_00005.png"
    Image.fromarray(np.zeros((H + 1, W, 3), np.uint8)).save(other)
    with pytest.raises(GanavError, match=r"creek_00005.png: label is 14 x 11 but image .*creek_00005.png is 14 x 10"):
        ds.load_raw(index["creek/creek_00005"])
    # corrupt image
    (root / "RUGD_frames-with-annotations" / "park-1" / "park-1_00000.png").write_bytes(b"not a png at all")
    with pytest.raises(GanavError, match=r"park-1_00000.png: not a readable image"):
        ds[index["park-1/park-1_00000"]]
