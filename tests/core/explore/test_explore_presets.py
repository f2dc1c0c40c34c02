"""Presets and the method registry: layered, frozen, JSON round trip."""

from __future__ import annotations

import dataclasses
import json

import pytest

from core.explore.methods import METHODS, get_method
from core.explore.presets import PRESETS, ExploreConfig, explore_config, resolve


def test_paper_preset_is_the_papers_schedule():
    config = resolve("paper")
    assert config.schedule.random_trajectories == 25
    assert config.schedule.explore_trajectories == 125
    assert config.env.episode_length == 20
    assert config.env.image_size == 128
    assert config.change.change_size == 32 and config.world_model.change_size == 32


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_every_preset_round_trips_through_json(preset):
    config = resolve(preset, method="lexa", target="knife", seed=3)
    assert config.preset == preset
    again = ExploreConfig.from_dict(json.loads(config.to_json()))
    assert again == config


def test_overlays_layer_on_the_defaults_and_overrides_win():
    smoke = resolve("smoke", schedule={"explore_trajectories": 7})
    assert smoke.schedule.explore_trajectories == 7
    assert smoke.schedule.random_trajectories == PRESETS["smoke"]["schedule"]["random_trajectories"]
    # untouched fields keep the defaults
    assert smoke.schedule.awr_top_n == PRESETS["smoke"]["schedule"]["awr_top_n"]
    assert smoke.planner.weights == ExploreConfig().planner.weights


def test_configs_are_frozen_and_unknown_keys_fail():
    config = resolve("smoke")
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.seed = 4  # type: ignore[misc]
    with pytest.raises(KeyError):
        resolve("smoke", schedule={"no_such_field": 1})
    with pytest.raises(KeyError):
        resolve("huge")
    with pytest.raises(KeyError):
        resolve("smoke", method="curiosity")


def test_method_registry_says_what_each_method_plans_on():
    assert set(METHODS) == {"alan", "ec", "awr", "lexa", "random"}
    assert get_method("alan").objective == "change+disagreement" and get_method("alan").awr_init
    assert get_method("ec").objective == "change" and get_method("ec").trains_policy
    assert get_method("awr").actor == "policy" and not get_method("awr").trains_change_ensemble
    assert get_method("lexa").trains_latent_ensemble and not get_method("lexa").trains_policy
    assert get_method("random").actor == "random"


def test_planner_precision_defaults_and_the_compile_switch():
    config = explore_config("small", "kitchen1", "knife", "alan", seed=3)
    # bfloat16=None: the rollouts use bfloat16 wherever its GEMMs are fast; compiling is opt-in.
    assert config.planner.cem.bfloat16 is None and config.planner.cem.compile is False
    compiled = explore_config("small", "kitchen1", "knife", "alan", seed=3, compile_planner=True)
    assert compiled.planner.cem.compile is True
    assert compiled.planner.cem.candidates == config.planner.cem.candidates == 256  # the rest of the preset stays
    assert ExploreConfig.from_dict(json.loads(compiled.to_json())) == compiled
