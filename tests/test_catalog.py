"""The object catalog's class ids are LanguagePolicies' own (``utils/voice.py`` map_bowls / map_cups)."""

from __future__ import annotations

import pytest

from lerobot_lang.language.catalog import (
    CATALOG_VERSION,
    ObjectSpec,
    all_bowls,
    all_cups,
    catalog_problem,
    object_from_class_id,
)

# LP's map, written out id by id (seed-systems-facts §1.1): (kind, colour, size, shape).
LP_IDS = {
    1: ("bowl", "yellow", "small", "round"), 2: ("bowl", "red", "small", "round"),
    3: ("bowl", "green", "small", "round"), 4: ("bowl", "blue", "small", "round"),
    5: ("bowl", "pink", "small", "round"), 6: ("bowl", "yellow", "large", "round"),
    7: ("bowl", "red", "large", "round"), 8: ("bowl", "green", "large", "round"),
    9: ("bowl", "blue", "large", "round"), 10: ("bowl", "pink", "large", "round"),
    11: ("bowl", "yellow", "small", "square"), 12: ("bowl", "red", "small", "square"),
    13: ("bowl", "green", "small", "square"), 14: ("bowl", "blue", "small", "square"),
    15: ("bowl", "pink", "small", "square"), 16: ("bowl", "yellow", "large", "square"),
    17: ("bowl", "red", "large", "square"), 18: ("bowl", "green", "large", "square"),
    19: ("bowl", "blue", "large", "square"), 20: ("bowl", "pink", "large", "square"),
    21: ("cup", "red", None, None), 22: ("cup", "green", None, None), 23: ("cup", "blue", None, None),
}


@pytest.mark.parametrize("class_id", sorted(LP_IDS))
def test_every_id_is_lps(class_id):
    kind, colour, size, shape = LP_IDS[class_id]
    assert ObjectSpec(kind, colour, size, shape).class_id == class_id
    assert object_from_class_id(class_id) == ObjectSpec(kind, colour, size, shape)


def test_catalog_lists_every_object_once_in_id_order():
    assert [o.class_id for o in all_bowls() + all_cups()] == list(range(1, 24))


def test_lps_recorded_validation_examples():
    """Three ids the facts spell out: 9 large round blue, 19 large square blue, 13 small square green."""
    assert object_from_class_id(9).name == "large_blue_round_bowl"
    assert object_from_class_id(19).name == "large_blue_square_bowl"
    assert object_from_class_id(13).name == "small_green_square_bowl"


def test_old_id_map_is_named():
    assert catalog_problem({"builder": "sim", "catalog_version": CATALOG_VERSION}) is None
    assert catalog_problem({"builder": "asor"}) is None and catalog_problem({}) is None
    problem = catalog_problem({"builder": "languagepolicies"})
    assert "version 1" in problem and "map_bowls" in problem and "rebuild" in problem
