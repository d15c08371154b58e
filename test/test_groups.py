"""Groupings: shipped YAML files against the class tables, validation messages, metadata, drawing."""
import numpy as np
import pytest

from ganav_core.errors import GanavError
from ganav_core.groups import (
    GROUP_NAMES,
    GROUPS,
    IGNORE_INDEX,
    RELLIS_6_GROUPS,
    RELLIS_CLASSES,
    RUGD_4_GROUP_NAMES,
    RUGD_4_GROUPS,
    RUGD_6_GROUPS,
    RUGD_CLASS_ID,
    RUGD_CLASSES,
    Grouping,
    colorize,
    grouping_names,
    load_grouping,
    overlay,
)
from ganav_core.groups.grouping import RUGD_VOID_ID


def test_shipped_groupings_all_load():
    names = grouping_names()
    for required in ("rugd_6", "rugd_4", "rellis_6", "rugd_6_husky", "rugd_6_small_robot", "rugd_6_paper"):
        assert required in names
    for name in names:
        grouping = load_grouping(name)
        assert grouping.name == name
        assert len(grouping.palette) == grouping.num_groups


def test_rugd_6_matches_reference_table_and_void_is_background():
    g = load_grouping("rugd_6")
    assert g.group_names == GROUP_NAMES
    assert g.palette == tuple(grp.rgb for grp in GROUPS)
    assert g.lut[: len(RUGD_CLASSES)].tolist() == list(RUGD_6_GROUPS)
    assert g.lut[RUGD_VOID_ID] == 0  # the reference code scores void as background
    # ids no RUGD class uses are ignored
    assert (g.lut[len(RUGD_CLASSES):RUGD_VOID_ID] == IGNORE_INDEX).all()


def test_rugd_4_matches_reference_table():
    g = load_grouping("rugd_4")
    assert g.group_names == RUGD_4_GROUP_NAMES
    assert g.lut[: len(RUGD_CLASSES)].tolist() == list(RUGD_4_GROUPS)


def test_rellis_6_matches_reference_table_and_unlisted_ids_are_void():
    g = load_grouping("rellis_6")
    assert g.group_names == GROUP_NAMES
    for cid, gid in RELLIS_6_GROUPS.items():
        assert g.lut[cid] == gid
    listed = {c.id for c in RELLIS_CLASSES}
    unlisted = [i for i in range(256) if i not in listed]
    assert (g.lut[unlisted] == RELLIS_6_GROUPS[0]).all()


def _moved(base: Grouping, variant: Grouping, moves: dict[str, str]):
    """Every RUGD class keeps its group name in `variant` except those in `moves`."""
    for cls in list(RUGD_CLASS_ID) + ["void"]:
        expected = moves.get(cls, base.group_names[base.group_of(cls)])
        assert variant.group_names[variant.group_of(cls)] == expected, cls


def test_robot_variants_move_exactly_the_named_classes():
    base = load_grouping("rugd_6")
    _moved(base, load_grouping("rugd_6_husky"), {"rock": "rough", "rock-bed": "rough"})
    _moved(base, load_grouping("rugd_6_small_robot"),
           {"rock": "forbidden", "rock-bed": "forbidden", "bush": "forbidden"})
    paper = load_grouping("rugd_6_paper")
    _moved(base, paper, {"bush": "forbidden"})
    assert paper.group_names == GROUP_NAMES
    assert "bumpy" not in load_grouping("rugd_6_husky").group_names


def test_the_shipped_checkpoints_grouping_moves_only_dirt_to_smooth():
    sim, trail = load_grouping("rugd_6_sim"), load_grouping("rugd_6_sim_dirt_smooth")
    assert trail.group_names == sim.group_names == GROUP_NAMES  # same ids, so the same costs apply
    for cls in RUGD_CLASS_ID:
        expected = "smooth" if cls == "dirt" else sim.group_names[sim.group_of(cls)]
        assert trail.group_names[trail.group_of(cls)] == expected, cls
    assert trail.group_of("void") == sim.group_of("void") == IGNORE_INDEX


def _write(tmp_path, text):
    path = tmp_path / "custom.yaml"
    path.write_text(text)
    return path


RUGD_REST = ("tree, pole, vehicle, container/generic-object, building, log, bicycle, person, fence, "
             "bush, bridge, picnic-table, water, sky, sign, asphalt, concrete, rock, rock-bed")


def test_unassigned_class_is_named(tmp_path):
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  a: [dirt, sand, grass, gravel]\n  b: [{RUGD_REST}, void]\n")
    with pytest.raises(GanavError, match=r"custom.yaml.*'mulch' is not assigned"):
        load_grouping(path)


def test_unknown_class_is_named_with_a_suggestion(tmp_path):
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  a: [dirt, sand, grass, gravel, mulch, rockbed]\n"
                            f"  b: [{RUGD_REST}, void]\n")
    with pytest.raises(GanavError, match=r"unknown class 'rockbed'.*did you mean 'rock-bed'"):
        load_grouping(path)


def test_group_without_classes_is_named(tmp_path):
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  a: [dirt, sand, grass, gravel, mulch]\n"
                            f"  empty: []\n  b: [{RUGD_REST}, void]\n")
    with pytest.raises(GanavError, match=r"group 'empty' has no classes"):
        load_grouping(path)


def test_class_in_two_groups_and_nonstandard_group_without_colour(tmp_path):
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  a: [dirt, sand, grass, gravel, mulch, water]\n"
                            f"  b: [{RUGD_REST}, void]\n")
    with pytest.raises(GanavError, match=r"'water' is in both group 'a' and group 'b'"):
        load_grouping(path)
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  rough: [dirt, sand, grass, gravel, mulch]\n"
                            f"  stuff: [{RUGD_REST}]\nignore: [void]\n")
    with pytest.raises(GanavError, match=r"group 'stuff' needs a colour"):
        load_grouping(path)


def test_ignore_list_and_palette_override(tmp_path):
    path = _write(tmp_path, f"dataset: rugd\ngroups:\n  rough: [dirt, sand, grass, gravel, mulch]\n"
                            f"  obstacle: [{RUGD_REST}]\nignore: [void]\npalette:\n  rough: [1, 2, 3]\n")
    g = load_grouping(path)
    assert g.lut[RUGD_VOID_ID] == IGNORE_INDEX
    assert g.palette == ((1, 2, 3), GROUPS[5].rgb)
    assert g.lut[RUGD_CLASS_ID["mulch"]] == 0 and g.lut[RUGD_CLASS_ID["rock"]] == 1


def test_bad_names_and_datasets_are_errors(tmp_path):
    with pytest.raises(GanavError, match=r"grouping 'nope' not found.*rugd_6"):
        load_grouping("nope")
    with pytest.raises(GanavError, match=r"dataset must be one of"):
        load_grouping(_write(tmp_path, "dataset: kitti\ngroups: {a: [x]}\n"))


def test_metadata_round_trip_and_equality():
    g = load_grouping("rugd_6")
    meta = g.to_metadata()
    back = Grouping.from_metadata(meta)
    assert back == g and hash(back) == hash(g)
    assert np.array_equal(back.lut, g.lut) and back.palette == g.palette
    # plain types only: survives torch's weights_only loader
    import io

    import torch

    buffer = io.BytesIO()
    torch.save({"grouping": meta}, buffer)
    buffer.seek(0)
    assert Grouping.from_metadata(torch.load(buffer, weights_only=True)["grouping"]) == g
    with pytest.raises(GanavError, match="metadata"):
        Grouping.from_metadata({"name": "x"})


def test_other_grouping_is_rejected_with_the_difference():
    g6, paper, g4 = load_grouping("rugd_6"), load_grouping("rugd_6_paper"), load_grouping("rugd_6_husky")
    assert g6 != paper
    with pytest.raises(GanavError, match=r"'bush' is obstacle in rugd_6 but forbidden in rugd_6_paper"):
        g6.check_same(paper)
    with pytest.raises(GanavError, match=r"checkpoint grouping rugd_6 does not match rugd_6_husky: groups"):
        g6.check_same(g4)
    g6.check_same(load_grouping("rugd_6"))  # same grouping: no error


def test_colorize_and_overlay_against_per_pixel_reference():
    g = load_grouping("rugd_6")
    rng = np.random.default_rng(3)
    mask = rng.integers(0, 6, size=(7, 9)).astype(np.uint8)
    mask[0, 0] = IGNORE_INDEX
    rgb = rng.integers(0, 256, size=(7, 9, 3)).astype(np.uint8)
    colours = colorize(mask, g)
    blended = overlay(rgb, mask, g.palette, alpha=0.25)
    for y in range(7):
        for x in range(9):
            m = mask[y, x]
            if m == IGNORE_INDEX:
                assert colours[y, x].tolist() == [0, 0, 0]
                assert blended[y, x].tolist() == rgb[y, x].tolist()
                continue
            assert colours[y, x].tolist() == list(GROUPS[m].rgb)
            want = [int(0.75 * c + 0.25 * p + 0.5) for c, p in zip(rgb[y, x].tolist(), GROUPS[m].rgb)]
            assert np.abs(blended[y, x].astype(int) - want).max() <= 1
