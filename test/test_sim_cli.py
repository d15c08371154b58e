"""`ganav sim dataset` (RUGD layout, exact colour labels) and `ganav sim preview`."""
import json

import cv2
import numpy as np
import pytest

from ganav_core.cli import main
from ganav_core.data import RugdDataset
from ganav_core.groups import RUGD_CLASSES
from ganav_core.sim.dataset import FRAMES_DIR, LABELS_DIR, MANIFEST, write_dataset

COLOUR_TO_ID = {c.rgb: c.id for c in RUGD_CLASSES}
COLOUR_TO_ID[(0, 0, 0)] = 255


def decode(label_bgr: np.ndarray) -> np.ndarray:
    rgb = cv2.cvtColor(label_bgr, cv2.COLOR_BGR2RGB).reshape(-1, 3)
    colours, inverse = np.unique(rgb, axis=0, return_inverse=True)
    ids = np.array([COLOUR_TO_ID[tuple(int(v) for v in c)] for c in colours], np.uint8)  # KeyError: not a RUGD colour
    return ids[inverse.ravel()].reshape(label_bgr.shape[:2])


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "synthetic"
    args = ["sim", "dataset", "--out", str(out), "--n", "4", "--seed", "2", "--scenario", "walkway",
            "--scenario", "off_road", "--width", "96", "--height", "72", "--frames-per-world", "2"]
    assert main(args) == 0
    return out


def test_dataset_has_the_rugd_layout_with_one_folder_per_scenario(dataset):
    for top in (FRAMES_DIR, LABELS_DIR):
        assert sorted(p.name for p in (dataset / top).iterdir()) == ["off_road", "walkway"]
        for scenario in ("walkway", "off_road"):
            names = sorted(p.name for p in (dataset / top / scenario).iterdir())
            assert names == [f"{scenario}_00000.png", f"{scenario}_00001.png"]
    image = cv2.imread(str(dataset / FRAMES_DIR / "walkway" / "walkway_00000.png"))
    assert image.shape == (72, 96, 3)


def test_labels_are_rugd_colours_and_their_counts_match_the_manifest(dataset):
    manifest = json.loads((dataset / MANIFEST).read_text())
    counts = np.zeros(256, np.int64)
    for path in sorted((dataset / LABELS_DIR).rglob("*.png")):
        ids = decode(cv2.imread(str(path)))
        counts += np.bincount(ids.ravel(), minlength=256)
    assert {str(i): int(c) for i, c in enumerate(counts) if c} == manifest["class_pixels"]
    assert counts[6] > 0 and counts[3] + counts[18] > 0  # sky, and trees or bushes in view
    assert manifest["recipe"]["n"] == 4 and manifest["frames"] == {"walkway": 2, "off_road": 2}


def test_the_rugd_loader_reads_the_synthetic_dataset(dataset):
    ds = RugdDataset(dataset, split="all", grouping="rugd_6")
    assert len(ds) == 4
    sample = ds.load_raw(0)
    assert sample.image.shape[:2] == sample.label.shape == (72, 96)
    assert set(np.unique(sample.label)) <= {0, 1, 2, 3, 4, 5, 255}


def test_same_recipe_is_nothing_to_do_and_another_is_refused(dataset, tmp_path):
    before = sorted(p.stat().st_mtime_ns for p in dataset.rglob("*.png"))
    report = write_dataset(dataset, 4, 2, scenarios=("walkway", "off_road"), width=96, height=72, frames_per_world=2)
    assert report.skipped and sorted(p.stat().st_mtime_ns for p in dataset.rglob("*.png")) == before
    from ganav_core.errors import GanavError

    with pytest.raises(GanavError, match="already holds a different dataset"):
        write_dataset(dataset, 5, 2, scenarios=("walkway", "off_road"), width=96, height=72, frames_per_world=2)
    with pytest.raises(GanavError, match="--n must be a positive integer"):
        write_dataset(tmp_path / "new", 0, 1)
    assert not (tmp_path / "new").exists()


def test_bad_sim_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["sim", "dataset", "--out", str(tmp_path / "d"), "--n", "-3", "--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--n must be a positive integer" in err
    assert main(["sim", "preview", "--out", str(tmp_path / "p"), "--robot", "tank"]) == 2
    assert "unknown robot 'tank'" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()


def test_preview_writes_frame_overlay_and_map(tmp_path, capsys):
    assert main(["sim", "preview", "--out", str(tmp_path), "--scenario", "dirt_road", "--seed", "1"]) == 0
    files = json.loads(capsys.readouterr().out)
    frame = cv2.imread(files["frame"])
    overlay = cv2.imread(files["gt_overlay"])
    top = cv2.imread(files["map"])
    assert frame.shape == overlay.shape == (480, 640, 3) and not np.array_equal(frame, overlay)
    assert top.shape == (600, 600, 3)
