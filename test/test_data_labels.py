"""Colour-table lookup and label-file reading."""
import numpy as np
import pytest
from PIL import Image

from ganav_core.data.labels import ColourTable, read_id_label
from ganav_core.errors import GanavError


@pytest.mark.parametrize("count", [1, 25, 200])
def test_colour_table_against_a_dict(count):
    rng = np.random.default_rng(count)
    colours = np.unique(rng.integers(0, 256, size=(count * 2, 3)), axis=0)[:count]
    values = rng.integers(0, 256, size=len(colours))
    table = ColourTable(colours.tolist(), values.tolist())
    oracle = {tuple(c): v for c, v in zip(colours.tolist(), values.tolist())}
    pick = rng.integers(0, len(colours), size=(9, 11))
    image = colours[pick].astype(np.uint8)
    got = table.lookup(image, "img")
    want = np.array([[oracle[tuple(image[y, x].tolist())] for x in range(11)] for y in range(9)])
    assert np.array_equal(got, want)
    # every colour not in the table is caught, including ones that share a hash slot with a known one
    probe = (colours[0] + np.array([0, 0, 1])) % 256
    if tuple(probe.tolist()) not in oracle:
        image[4, 5] = probe
        with pytest.raises(GanavError, match=rf"img: unknown label colour \({probe[0]}, {probe[1]}, {probe[2]}\)"):
            table.lookup(image, "img")
    same_slot = int(colours[0, 2]) + table.modulus
    if same_slot < 256 and (int(colours[0, 0]), int(colours[0, 1]), same_slot) not in oracle:
        image[0, 0] = (colours[0, 0], colours[0, 1], same_slot)
        with pytest.raises(GanavError, match="unknown label colour"):
            table.lookup(image, "img")


def test_duplicate_colour_and_mapped_values():
    with pytest.raises(GanavError, match=r"colour \(1, 2, 3\) is given to two classes"):
        ColourTable([(1, 2, 3), (4, 5, 6), (1, 2, 3)], [0, 1, 2])
    table = ColourTable([(1, 2, 3), (4, 5, 6)], [7, 9])
    lut = np.arange(256, dtype=np.uint8)[::-1].copy()
    mapped = table.with_values(lut)
    assert mapped.lookup(np.array([[[4, 5, 6], [1, 2, 3]]], np.uint8), "x").tolist() == [[246, 248]]


def test_id_labels_in_16_bit_and_out_of_range(tmp_path):
    path = tmp_path / "l.png"
    Image.fromarray(np.array([[3, 200]], np.uint16)).save(path)
    label = read_id_label(path)
    assert label.dtype == np.uint8 and label.tolist() == [[3, 200]]
    Image.fromarray(np.array([[3, 300]], np.uint16)).save(path)
    with pytest.raises(GanavError, match=r"l.png: class ids must be 0..255, found 300"):
        read_id_label(path)
    with pytest.raises(GanavError, match=r"missing.png: file not found"):
        read_id_label(tmp_path / "missing.png")
