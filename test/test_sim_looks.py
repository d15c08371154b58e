"""`ganav sim dataset --looks wide`: a training set whose looks vary more than the standard worlds' and
stay clear of the shifted held-out set's, on the same scenes (labels, poses) as the standard set."""
import json
import math

import numpy as np
import pytest

from ganav_core.errors import GanavError
from ganav_core.sim.appearance import random_look
from ganav_core.sim.dataset import MANIFEST, render_frames, write_dataset
from ganav_core.sim.looks import _STANDARD_ZENITH, WIDE_LOOKS_VERSION, wide_look_changes
from ganav_core.sim.shift import SHIFT_KINDS, shifted_look

FRAME_ARGS = dict(n=4, seed=3, scenarios=("walkway",), width=64, height=48, frames_per_world=4)
COUNT = 300


def _elevation_deg(look) -> float:
    return math.degrees(math.asin(look["sun_direction"][2] if isinstance(look, dict) else look.sun_direction[2]))


@pytest.fixture(scope="module")
def wide():
    return [wide_look_changes(np.random.default_rng([i, 5]), 0.3) for i in range(COUNT)]


@pytest.fixture(scope="module")
def standard():
    return [random_look(np.random.default_rng([i, 6])) for i in range(COUNT)]


@pytest.fixture(scope="module")
def shifted():
    base = random_look(np.random.default_rng(0))
    return {kind: [shifted_look(np.random.default_rng([i, 7]), (kind,), base) for i in range(COUNT)]
            for kind in SHIFT_KINDS}


def test_wide_frames_keep_the_labels_and_poses_and_change_the_colours():
    standard_frames = list(render_frames(**FRAME_ARGS))
    wide_frames = list(render_frames(**FRAME_ARGS, looks="wide"))
    for (s_scenario, s_index, s_rgb, s_classes), (w_scenario, w_index, w_rgb, w_classes) in zip(
            standard_frames, wide_frames, strict=True):
        assert (s_scenario, s_index) == (w_scenario, w_index)
        np.testing.assert_array_equal(w_classes, s_classes)
        assert np.abs(s_rgb.astype(int) - w_rgb.astype(int)).mean() > 2.0


def test_wide_looks_reach_past_the_standard_ranges(standard, wide):
    for field, low_past, high_past in (("haze_distance", 90.0, 300.0), ("exposure", 0.9, 1.1),
                                       ("ambient", 0.35, 0.5), ("cloud_cover", 0.1, 0.7)):
        values = np.array([w[field] for w in wide])
        ours = np.array([getattr(s, field) for s in standard])
        assert ours.min() >= low_past - 1e-9 and ours.max() <= high_past + 1e-9  # the standard ranges
        assert (values < low_past).sum() > 10 and (values > high_past).sum() > 10, field
    elevations = np.array([_elevation_deg(w) for w in wide])
    assert (elevations < 25).sum() > 10 and (elevations > 65).sum() > 10
    # Skies darker than any standard one (whose zenith is the standard blue x0.85-1.1): about a quarter,
    # down to the dark blue of a real photo's sky (scikit-image's rocket: zenith about 0.09, 0.14, 0.24).
    zenith_brightness = np.array([np.sum(w["sky_zenith"]) for w in wide]) / np.sum(_STANDARD_ZENITH)
    assert 0.15 < (zenith_brightness < 0.8).mean() < 0.35 and zenith_brightness.min() < 0.45
    tints = np.array([np.abs(w["class_tint"] - 1.0).max() for w in wide])
    assert (tints > 0.16).all()  # every wide world has some class tinted past the standard +-16 %


def test_wide_looks_stay_clear_of_every_shifted_range(wide, shifted):
    elevation = np.array([_elevation_deg(w) for w in wide])
    low_suns = [_elevation_deg(s) for s in shifted["lighting"] if _elevation_deg(s) < 25]
    assert low_suns and elevation.min() >= 20.0 >= max(low_suns)
    assert max(w["ambient"] for w in wide) < min(s.ambient for s in shifted["lighting"] if s.ambient > 0.6)
    assert max(w["sun_colour"][0] - 1.0 for w in wide) < min(
        s.sun_colour[0] - 1.0 for s in shifted["lighting"] if s.sun_colour[0] > 1.0)
    assert min(w["haze_distance"] for w in wide) > max(s.haze_distance for s in shifted["haze"])
    exposure = np.array([w["exposure"] for w in wide])
    shifted_exposure = np.array([s.exposure for s in shifted["exposure"]])
    assert exposure.min() > shifted_exposure[shifted_exposure < 1].max()
    assert exposure.max() < shifted_exposure[shifted_exposure > 1].min()
    cover = np.array([w["cloud_cover"] for w in wide])
    assert cover.min() > 0.0 and cover.max() < min(s.cloud_cover for s in shifted["sky"] if s.cloud_cover > 0)
    assert max(np.abs(w["class_tint"] - 1.0).max() for w in wide) < min(
        np.abs(s.class_tint - 1.0).min() for s in shifted["texture"])
    # No wide sky is one of the shifted skies (grey, white, sunset, deep blue): zenith colours apart.
    wide_zenith = np.array([w["sky_zenith"] for w in wide])
    shifted_zenith = np.array([s.sky_zenith for s in shifted["sky"]])
    gaps = np.linalg.norm(wide_zenith[:, None] - shifted_zenith[None], axis=2)
    assert gaps.min() > 0.05


def test_the_manifest_records_wide_looks_and_a_bad_value_names_the_choices(tmp_path):
    write_dataset(tmp_path / "wide", n=2, seed=3, scenarios=("walkway",), width=32, height=24, looks="wide")
    recipe = json.loads((tmp_path / "wide" / MANIFEST).read_text())["recipe"]
    assert recipe["looks"] == "wide" and recipe["looks_version"] == WIDE_LOOKS_VERSION == 2
    write_dataset(tmp_path / "standard", n=2, seed=3, scenarios=("walkway",), width=32, height=24)
    assert "looks" not in json.loads((tmp_path / "standard" / MANIFEST).read_text())["recipe"]
    with pytest.raises(GanavError, match="--looks 'bright': choose from standard, wide"):
        write_dataset(tmp_path / "bad", n=2, seed=3, looks="bright")
