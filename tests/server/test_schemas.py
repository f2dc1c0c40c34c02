"""The API's vocabularies agree with core's: kitchens and their objects, methods, presets."""

from __future__ import annotations

import typing

from core.explore import METHODS, PRESETS
from core.kitchen import KITCHENS
from server.schemas import KITCHEN_TARGETS, Method, Preset, RunCreate


def test_kitchens_methods_and_presets_match_core():
    assert KITCHEN_TARGETS == KITCHENS
    assert set(typing.get_args(Method)) == set(METHODS)
    assert set(typing.get_args(Preset)) == set(PRESETS)


def test_run_create_pairs_methods_with_seeds_once_each():
    body = RunCreate(kitchen="kitchen2", target="fridge", method="alan", methods=["alan", "lexa"], seeds=[3, 3, 1])
    assert body.pairs() == [("alan", 3), ("alan", 1), ("lexa", 3), ("lexa", 1)]
    assert RunCreate(kitchen="kitchen1", target="pan", method="ec").pairs() == [("ec", 0)]
