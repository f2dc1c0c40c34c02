"""core.catalog reads the closed sets where they are declared: core.kitchen (kitchens, targets), core.explore
(methods, presets)."""

from __future__ import annotations

from core.catalog import catalog
from core.explore import METHODS, PRESETS, resolve
from core.kitchen import KITCHENS


def test_the_catalogue_lists_cores_kitchens_targets_and_methods_in_their_order():
    offered = catalog()
    assert offered.targets == KITCHENS
    assert offered.kitchen_names == tuple(KITCHENS) == ("kitchen1", "kitchen2")
    assert offered.method_names == tuple(METHODS)
    assert {method.name: method.description for method in offered.methods} == {
        name: method.description for name, method in METHODS.items()
    }


def test_presets_come_quickest_first_with_what_a_run_of_them_plans():
    offered = catalog()
    assert set(offered.preset_names) == set(PRESETS)
    assert offered.preset_names[:3] == ("smoke", "small", "paper")
    totals = [resolve(name).schedule.total_trajectories for name in offered.preset_names]
    assert totals == sorted(totals)
    paper = next(preset for preset in offered.presets if preset.name == "paper")
    assert paper.description == "25 random + 125 explored trajectories of 20 steps, 128² images"
