"""Training/evaluation transforms: geometry against coordinate-coded images, photometric oracles."""
import numpy as np
import pytest
import torch

from ganav_core.config import ConfigError, load_config
from ganav_core.data.transforms import (
    MEAN_RGB,
    STD_RGB,
    EvalTransform,
    TrainTransform,
    TransformConfig,
    adjust_brightness,
    adjust_contrast,
    adjust_saturation_hue,
    rescale_size,
)
from ganav_core.groups import IGNORE_INDEX

STILL = dict(photometric=False, flip_prob=0.0, cat_max_ratio=1.0)


def coded(h, w):
    """Image whose R, G channels are the row and column (so a crop reveals its offset); label likewise."""
    rows, cols = np.mgrid[0:h, 0:w]
    image = np.stack([rows, cols, (rows + cols) % 256], -1).astype(np.uint8)
    label = ((rows // 7 + cols // 5) % 6).astype(np.uint8)
    return image, label


def denormalise(x):
    mean, std = np.array(MEAN_RGB, np.float32), np.array(STD_RGB, np.float32)
    return np.rint(x.numpy().transpose(1, 2, 0) * std + mean).astype(int)


def test_rescale_size_follows_mmcv_keep_ratio():
    assert rescale_size(688, 550, (375, 300)) == (375, 300)
    assert rescale_size(1920, 1200, (600, 375)) == (600, 375)
    assert rescale_size(550, 688, (375, 300)) == (300, 375)  # portrait: the bounds follow the long edge
    r = 1.37
    assert rescale_size(688, 550, (688 * r, 550 * r)) == (int(688 * r + 0.5), int(550 * r + 0.5))


def test_random_rescale_draws_the_ratio_from_the_generator():
    cfg = TransformConfig(image_scale_wh=(80, 60), crop_size_hw=(500, 500), **STILL)
    image, label = coded(60, 80)
    for seed in range(5):
        out_image, out_label = TrainTransform(cfg).augment(image, label, np.random.default_rng(seed))
        ratio = np.random.default_rng(seed).uniform(0.5, 2.0)
        assert out_label.shape[::-1] == rescale_size(80, 60, (80 * ratio, 60 * ratio))
        assert out_image.shape[:2] == out_label.shape


@pytest.mark.parametrize("flip", [0.0, 1.0])
def test_crop_and_flip_keep_image_and_label_aligned(flip):
    cfg = TransformConfig(image_scale_wh=(90, 70), ratio_range=(1.0, 1.0), crop_size_hw=(30, 40),
                          photometric=False, flip_prob=flip, cat_max_ratio=1.0)
    image, label = coded(70, 90)
    for seed in range(6):
        x, y = TrainTransform(cfg)(image, label, np.random.default_rng(seed))
        assert x.shape == (3, 30, 40) and y.shape == (30, 40) and y.dtype == torch.int64
        pixels = denormalise(x)
        top, left = pixels[0, 0, 0], pixels[0, :, 1].min()
        window = label[top:top + 30, left:left + 40]
        window_image = image[top:top + 30, left:left + 40]
        if flip:
            window, window_image = window[:, ::-1], window_image[:, ::-1]
        assert np.array_equal(y.numpy(), window)
        assert np.array_equal(pixels, window_image)


def test_padding_image_zero_label_ignore():
    cfg = TransformConfig(image_scale_wh=(10, 8), ratio_range=(1.0, 1.0), crop_size_hw=(12, 16), **STILL)
    image, label = coded(8, 10)
    x, y = TrainTransform(cfg)(image, label, np.random.default_rng(0))
    assert x.shape == (3, 12, 16)
    assert (x[:, 8:, :] == 0).all() and (x[:, :, 10:] == 0).all()
    assert (y[8:, :] == IGNORE_INDEX).all() and (y[:, 10:] == IGNORE_INDEX).all()
    assert np.array_equal(y[:8, :10].numpy(), label)
    assert np.array_equal(denormalise(x)[:8, :10], image)


def _largest_share(label):
    counts = np.bincount(label.ravel(), minlength=256)[:IGNORE_INDEX]
    return counts.max() / counts.sum()


def test_category_cap_redraws_crops_dominated_by_one_group():
    label = np.ones((100, 100), np.uint8)
    label[:, 50:] = 2  # a crop of 40 columns is mixed enough only when its left edge is in ~21..39
    image = np.zeros((100, 100, 3), np.uint8)

    def share_ok(cap, seed):
        cfg = TransformConfig(image_scale_wh=(100, 100), ratio_range=(1.0, 1.0), crop_size_hw=(40, 40),
                              photometric=False, flip_prob=0.0, cat_max_ratio=cap)
        _, y = TrainTransform(cfg).augment(image, label, np.random.default_rng(seed))
        return _largest_share(y) < 0.75

    capped = np.mean([share_ok(0.75, s) for s in range(40)])
    free = np.mean([share_ok(1.0, s) for s in range(40)])
    assert capped >= 0.9 and free <= 0.5


def test_same_seed_same_sample_other_seed_differs():
    image, label = coded(60, 80)
    t = TrainTransform(TransformConfig(image_scale_wh=(80, 60), crop_size_hw=(32, 32), cat_max_ratio=1.0))
    a = t(image, label, np.random.default_rng(7))
    b = t(image, label, np.random.default_rng(7))
    c = t(image, label, np.random.default_rng(8))
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    assert not torch.equal(a[0], c[0])


def test_photometric_steps_against_hand_values():
    img = np.array([[[250, 10, 100], [0, 128, 255]]], np.uint8)
    assert adjust_brightness(img, 10).tolist() == [[[255, 20, 110], [10, 138, 255]]]
    assert adjust_contrast(img, 1.5).tolist() == [[[255, 15, 150], [0, 192, 255]]]
    grey = adjust_saturation_hue(img, 0.0, None)
    assert (grey == img.max(-1, keepdims=True)).all()  # no saturation: every channel equals V = max
    primaries = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255]]], np.uint8)
    shifted = adjust_saturation_hue(primaries, None, 60)  # 60 OpenCV units = 120 degrees
    assert shifted.tolist() == [[[0, 255, 0], [0, 0, 255], [255, 0, 0]]]


def test_photometric_changes_colours_only():
    image, label = coded(40, 50)
    cfg = TransformConfig(image_scale_wh=(50, 40), ratio_range=(1.0, 1.0), crop_size_hw=(40, 50),
                          flip_prob=0.0, cat_max_ratio=1.0)
    changed = 0
    for seed in range(8):
        out_image, out_label = TrainTransform(cfg).augment(image, label, np.random.default_rng(seed))
        assert np.array_equal(out_label, label) and out_image.dtype == np.uint8
        changed += not np.array_equal(out_image, image)
    assert changed >= 5  # each step fires with probability 1/2; all four idle in 1/16 of draws


def test_eval_transform_resizes_image_keeps_label():
    image = np.full((550, 688, 3), 100, np.uint8)
    label = np.zeros((550, 688), np.uint8)
    x, y = EvalTransform(TransformConfig())(image, label)
    assert x.shape == (3, 300, 375) and y.shape == (550, 688)
    assert torch.allclose(x[0], torch.full((300, 375), (100 - MEAN_RGB[0]) / STD_RGB[0]), atol=1e-5)


def test_config_is_validated():
    cfg = load_config(TransformConfig, {"crop_size_hw": [375, 600], "image_scale_wh": [1920, 1200]})
    assert cfg.crop_size_hw == (375, 600)
    with pytest.raises(ConfigError, match=r"ratio_range: lower bound 2\.0 is above upper bound 0\.5"):
        load_config(TransformConfig, {"ratio_range": [2.0, 0.5]})
    with pytest.raises(ConfigError, match=r"crop_size_hw: 0 is below the minimum 1"):
        load_config(TransformConfig, {"crop_size_hw": [0, 10]})
