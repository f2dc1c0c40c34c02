"""The API's vocabularies are core's catalogue: kitchens and their objects, methods, presets."""

from __future__ import annotations

import typing

import pytest
from pydantic import TypeAdapter, ValidationError

from core.catalog import catalog
from core.explore import METHODS, PRESETS
from core.kitchen import KITCHENS
from server.schemas import GoalCapture, Kitchen, Method, Preset, RunCreate, RunCreateBody


def test_kitchens_methods_and_presets_match_core():
    assert catalog().targets == KITCHENS
    assert set(typing.get_args(Method)) == set(METHODS)
    assert set(typing.get_args(Preset)) == set(PRESETS)


def test_the_schemas_list_the_catalogue_in_its_order():
    assert typing.get_args(Kitchen) == catalog().kitchen_names
    assert typing.get_args(Method) == catalog().method_names
    assert typing.get_args(Preset) == catalog().preset_names


def test_the_schemas_accept_exactly_the_catalogue():
    offered = catalog()
    for kitchen, targets in offered.targets.items():
        for target in targets:
            for method in offered.method_names:
                for preset in offered.preset_names:
                    RunCreate(kitchen=kitchen, target=target, method=method, preset=preset)
            GoalCapture(kitchen=kitchen, target=target)
        others = [target for other, more in offered.targets.items() if other != kitchen for target in more]
        for target in others:
            with pytest.raises(ValidationError, match="is not in"):
                RunCreate(kitchen=kitchen, target=target, method="alan")
            with pytest.raises(ValidationError, match="is not in"):
                GoalCapture(kitchen=kitchen, target=target)
            # The request bodies are unions by kitchen: the other kitchens' targets are not even in the schema.
            with pytest.raises(ValidationError, match="Input should be"):
                TypeAdapter(RunCreateBody).validate_python({"kitchen": kitchen, "target": target, "method": "alan"})
        with pytest.raises(ValidationError, match="Input should be"):
            RunCreate(kitchen=kitchen, target="table", method="alan")
        with pytest.raises(ValidationError, match="Input should be"):
            GoalCapture(kitchen=kitchen, target="table")
    for field, value in (("kitchen", "kitchen3"), ("method", "plan2explore"), ("preset", "huge")):
        body = {"kitchen": "kitchen1", "target": "cabinet", "method": "alan", "preset": "smoke", field: value}
        with pytest.raises(ValidationError, match=field):
            RunCreate(**body)


def test_run_create_pairs_methods_with_seeds_once_each():
    body = RunCreate(kitchen="kitchen2", target="fridge", method="alan", methods=["alan", "lexa"], seeds=[3, 3, 1])
    assert body.pairs() == [("alan", 3), ("alan", 1), ("lexa", 3), ("lexa", 1)]
    assert RunCreate(kitchen="kitchen1", target="pan", method="ec").pairs() == [("ec", 0)]
