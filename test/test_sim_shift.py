"""`ganav sim dataset --shift`: held-out looks and camera effects outside the training ranges, on the
same scenes (labels, poses) as the unshifted set of the same seed."""
import json
import math

import cv2
import numpy as np
import pytest

from ganav_core.cli import main
from ganav_core.errors import GanavError
from ganav_core.sim.appearance import cloud_tile, detail_tile, noise_seed, random_look
from ganav_core.sim.dataset import MANIFEST, render_frames, write_dataset
from ganav_core.sim.scenarios import make_world
from ganav_core.sim.shift import SHIFT_KINDS, Shift, motion_kernel, sensor_noise, shift_kinds, shifted_look

SKY = 6
SEED = 3  # walkway world 3000: sky in every one of its first four views
FRAME_ARGS = dict(n=4, seed=SEED, scenarios=("walkway",), width=64, height=48, frames_per_world=4)

# random_look's training ranges
TRAIN_ELEVATION_DEG = (25.0, 65.0)
TRAIN_WARMTH = (-0.06, 0.08)
TRAIN_AMBIENT = (0.35, 0.5)
TRAIN_ZENITH = np.array([0.25, 0.45, 0.80]), (0.85, 1.1)
TRAIN_CLOUD_COVER = (0.1, 0.7)
TRAIN_HAZE_M = (90.0, 300.0)
TRAIN_EXPOSURE = (0.9, 1.1)
TRAIN_TINT = 0.16  # +-8 % per channel plus +-8 % per class


_cache: dict = {}


def frames(kinds=()):
    """(rgb, classes) stacks of the four test frames with these shift kinds (rendered once)."""
    key = tuple(kinds)
    if key not in _cache:
        out = list(render_frames(**FRAME_ARGS, shift=key))
        _cache[key] = np.stack([f[2] for f in out]), np.stack([f[3] for f in out])
    return _cache[key]


def looks(kinds, count=200):
    base = random_look(np.random.default_rng(0))
    return base, [shifted_look(np.random.default_rng([i, 99]), kinds, base) for i in range(count)]


def distance_to_training_zenith(colour) -> float:
    """Distance of an RGB colour from the training zenith colours (a base colour times a scale)."""
    base, (low, high) = TRAIN_ZENITH
    scales = np.linspace(low, high, 101)
    return float(np.min(np.linalg.norm(np.asarray(colour)[None] - scales[:, None] * base[None], axis=1)))


# -- same scenes ----------------------------------------------------------------------------------

@pytest.mark.parametrize("kinds", [(k,) for k in SHIFT_KINDS] + [SHIFT_KINDS], ids=lambda k: "+".join(k))
def test_shift_keeps_the_labels_and_changes_every_image(kinds):
    rgb, classes = frames()
    shifted_rgb, shifted_classes = frames(kinds)
    assert (classes == SKY).any(axis=(1, 2)).all()  # the views the sky tests rely on
    np.testing.assert_array_equal(shifted_classes, classes)
    assert shifted_rgb.shape == rgb.shape and shifted_rgb.dtype == np.uint8
    for before, after in zip(rgb, shifted_rgb):
        assert np.abs(before.astype(int) - after.astype(int)).mean() > 1.0


def test_no_shift_is_byte_identical_to_calling_without_the_argument():
    rgb, classes = frames()
    plain = list(render_frames(**FRAME_ARGS))
    np.testing.assert_array_equal(np.stack([f[2] for f in plain]), rgb)
    np.testing.assert_array_equal(np.stack([f[3] for f in plain]), classes)
    assert [f[:2] for f in plain] == [f[:2] for f in render_frames(**FRAME_ARGS, shift=None)]


def test_default_texture_seeds_are_unchanged_and_a_salt_gives_new_noise():
    np.testing.assert_array_equal(detail_tile(5, 64), detail_tile(5, 64, salt=None))
    assert not np.allclose(detail_tile(5, 64), detail_tile(5, 64, salt=1))
    assert not np.allclose(cloud_tile(5, 64), cloud_tile(5, 64, salt=1))
    assert noise_seed(5, 7001) == [5, 7001] and noise_seed(5, 7001, 3) == [5, 7001, 3]
    with pytest.raises(ValueError, match="salt"):  # 0 would seed like no salt: numpy drops trailing zeros
        noise_seed(5, 7001, 0)


# -- each kind leaves the training ranges ---------------------------------------------------------

def test_unchosen_fields_are_the_base_look_or_random_looks_own():
    base, shifted = looks(("haze",), count=5)
    for look in shifted:
        assert look.haze_distance != base.haze_distance
        assert look.sun_direction == base.sun_direction and look.sky_zenith == base.sky_zenith
        assert look.exposure == base.exposure and np.array_equal(look.class_tint, base.class_tint)
    drawn = random_look(np.random.default_rng(7))
    look = shifted_look(np.random.default_rng(7), ("exposure",))
    assert look.sun_direction == drawn.sun_direction and look.cloud_cover == drawn.cloud_cover
    assert look.exposure != drawn.exposure


def test_one_kinds_values_do_not_depend_on_the_other_kinds_chosen():
    base = random_look(np.random.default_rng(0))
    alone = shifted_look(np.random.default_rng(5), ("sky",), base)
    together = shifted_look(np.random.default_rng(5), SHIFT_KINDS, base)
    assert (alone.sky_zenith, alone.sky_horizon, alone.cloud_cover) == (
        together.sky_zenith, together.sky_horizon, together.cloud_cover)


def test_lighting_is_a_low_sun_or_overcast_in_a_colour_training_never_has():
    base, shifted = looks(("lighting",))
    low = overcast = 0
    for look in shifted:
        elevation = math.degrees(math.asin(look.sun_direction[2]))
        warmth = look.sun_colour[0] - 1.0
        assert not TRAIN_WARMTH[0] - 0.03 <= warmth <= TRAIN_WARMTH[1] + 0.03
        if look.ambient == base.ambient:
            assert 5.0 - 1e-9 <= elevation <= 20.0 + 1e-9 < TRAIN_ELEVATION_DEG[0]
            low += 1
        else:
            assert 0.7 <= look.ambient <= 0.9 and look.ambient > TRAIN_AMBIENT[1] + 0.15
            overcast += 1
    assert low > 50 and overcast > 50


def test_sky_colours_and_cloud_cover_are_outside_the_training_ones():
    _, shifted = looks(("sky",))
    for look in shifted:
        assert distance_to_training_zenith(look.sky_zenith) > 0.12
        assert look.cloud_cover == 0.0 or 0.8 <= look.cloud_cover <= 1.0
        assert not TRAIN_CLOUD_COVER[0] <= look.cloud_cover <= TRAIN_CLOUD_COVER[1]


def test_sky_pixels_change_colour_by_more_than_40_of_255():
    rgb, classes = frames()
    shifted_rgb, _ = frames(("sky",))
    sky = classes == SKY
    before = rgb[sky].astype(float).mean(0)
    after = shifted_rgb[sky].astype(float).mean(0)
    assert np.linalg.norm(after - before) > 40.0


def test_haze_and_exposure_and_texture_lie_outside_the_training_ranges():
    _, hazy = looks(("haze",))
    assert all(15.0 <= look.haze_distance <= 60.0 < TRAIN_HAZE_M[0] for look in hazy)
    _, exposed = looks(("exposure",))
    values = np.array([look.exposure for look in exposed])
    assert np.all(((values >= 0.55) & (values <= 0.8)) | ((values >= 1.25) & (values <= 1.6)))
    assert (values < TRAIN_EXPOSURE[0]).sum() > 50 and (values > TRAIN_EXPOSURE[1]).sum() > 50
    _, textured = looks(("texture",), count=20)
    for look in textured:
        off = np.abs(look.class_tint - 1.0)
        assert off.min() >= 0.2 > TRAIN_TINT and off.max() <= 0.3


def test_exposure_scales_lit_surfaces_by_the_shifted_factor_over_the_trained_one():
    rgb, classes = frames()
    shifted_rgb, _ = frames(("exposure",))
    brightness, shifted_brightness = rgb.astype(float).mean(-1), shifted_rgb.astype(float).mean(-1)
    # near-mid-tone surfaces: clear of the black floor and of clipping at 255
    lit = (classes != SKY) & (brightness > 20) & (brightness < 150)
    ratio = float(np.median(shifted_brightness[lit] / brightness[lit]))
    darker = (0.55 / TRAIN_EXPOSURE[1] * 0.95, 0.8 / TRAIN_EXPOSURE[0] * 1.05)
    brighter = (1.25 / TRAIN_EXPOSURE[1] * 0.95, 1.6 / TRAIN_EXPOSURE[0] * 1.05)
    assert darker[0] <= ratio <= darker[1] or brighter[0] <= ratio <= brighter[1], ratio


def test_texture_gives_the_world_new_noise_seeds_and_tints_its_obstacles():
    world = make_world("walkway", 4)
    shifted = Shift(("texture",), np.random.default_rng(1)).world(world)
    assert world.texture_salt is None and shifted.texture_salt >= 1
    assert shifted.class_map is world.class_map and shifted.height_map is world.height_map
    for name in ("x", "y", "z", "radius", "height", "class_id"):
        np.testing.assert_array_equal(getattr(shifted.obstacles, name), getattr(world.obstacles, name))
    assert not np.allclose(shifted.obstacles.tint, world.obstacles.tint)
    assert np.abs(shifted.ground_texture.astype(int) - world.ground_texture.astype(int)).mean() > 5


def laplacian_variance(rgb: np.ndarray) -> float:
    return float(cv2.Laplacian(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), cv2.CV_64F).var())


def test_blur_lowers_the_laplacian_variance_of_every_frame():
    rgb, _ = frames()
    blurred, _ = frames(("blur",))
    for before, after in zip(rgb, blurred):
        assert laplacian_variance(after) < 0.5 * laplacian_variance(before)


def test_motion_kernel_is_a_normalised_centred_line_of_the_given_length():
    flat = motion_kernel(9, 0.0)
    assert flat.shape == (9, 9) and flat.dtype == np.float32
    np.testing.assert_allclose(flat[4], np.full(9, 1 / 9), rtol=1e-6)
    assert flat.sum() == pytest.approx(1.0) and flat[4].sum() == pytest.approx(1.0)
    upright = motion_kernel(12, 90.0)  # even: one more pixel, the two ends half covered
    assert upright.shape == (13, 13) and upright[:, 6].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(upright[[0, 12], 6], 1 / 24, rtol=1e-6)
    slanted = motion_kernel(15, 33.0)
    assert slanted.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(slanted, slanted[::-1, ::-1], atol=0.01)  # centred
    assert np.count_nonzero(slanted) >= 15


def test_sensor_noise_has_the_asked_sigma_and_gain():
    grey = np.full((200, 200, 3), 120, np.uint8)
    noisy = sensor_noise(grey, 6.0, (0.95, 1.0, 1.05), np.random.default_rng(0)).astype(float)
    assert noisy.reshape(-1, 3).mean(0) == pytest.approx([114.0, 120.0, 126.0], abs=0.2)
    assert noisy.reshape(-1, 3).std(0) == pytest.approx([6.0] * 3, rel=0.04)


def test_noise_adds_sigma_4_to_10_on_top_of_a_small_channel_gain():
    rgb, _ = frames()
    noisy, _ = frames(("noise",))
    clean, noisy = rgb.astype(float), noisy.astype(float)
    for c in range(3):
        usable = (clean[..., c] > 30) & (clean[..., c] < 200)  # no clipping either way
        x, y = clean[..., c][usable], noisy[..., c][usable]
        gain = float((x * y).sum() / (x * x).sum())
        assert 0.94 <= gain <= 1.06
        assert 3.6 <= float((y - gain * x).std()) <= 10.5


# -- the command and its manifest -----------------------------------------------------------------

def test_unknown_kind_is_one_error_naming_it_and_the_kinds(tmp_path, capsys):
    with pytest.raises(GanavError, match=r"'fog'.*lighting, sky, haze, exposure, noise, blur, texture"):
        write_dataset(tmp_path / "d", 2, 1, shift=("sky", "fog"))
    with pytest.raises(GanavError, match="'fog'"):
        next(render_frames(**FRAME_ARGS, shift=("fog",)))
    assert main(["sim", "dataset", "--out", str(tmp_path / "d"), "--n", "2", "--seed", "1", "--shift", "fog"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown shift kind 'fog'" in err
    assert not (tmp_path / "d").exists()
    assert shift_kinds(["texture", "sky", "sky"]) == ("sky", "texture") and shift_kinds("haze") == ("haze",)


def test_the_manifest_recipe_carries_the_shift_and_refuses_another(tmp_path, capsys):
    out = tmp_path / "shifted"
    args = ["sim", "dataset", "--out", str(out), "--n", "2", "--seed", "1", "--scenario", "trail",
            "--width", "32", "--height", "24", "--frames-per-world", "2"]
    assert main([*args, "--shift"]) == 0  # no kind named: all of them
    recipe = json.loads((out / MANIFEST).read_text())["recipe"]
    assert recipe["shift"] == list(SHIFT_KINDS)
    same = dict(n=2, seed=1, scenarios=("trail",), width=32, height=24, frames_per_world=2)
    assert write_dataset(out, **same, shift=tuple(reversed(SHIFT_KINDS))).skipped
    for other in [(), ("sky",)]:
        with pytest.raises(GanavError, match="already holds a different dataset"):
            write_dataset(out, **same, shift=other)
    capsys.readouterr()
    plain = tmp_path / "plain"
    assert main(["sim", "dataset", "--out", str(plain), "--n", "2", "--seed", "1", "--scenario", "trail",
                 "--width", "32", "--height", "24", "--frames-per-world", "2", "--shift", "blur", "sky"]) == 0
    assert json.loads((plain / MANIFEST).read_text())["recipe"]["shift"] == ["sky", "blur"]


def test_an_unshifted_recipe_has_no_shift_entry(tmp_path):
    out = tmp_path / "unshifted"
    write_dataset(out, 1, 1, scenarios=("trail",), width=32, height=24, frames_per_world=1)
    assert "shift" not in json.loads((out / MANIFEST).read_text())["recipe"]
