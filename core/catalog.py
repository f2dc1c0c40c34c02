"""The lab's catalogue: kitchens and their targets, methods and presets, with the one-line descriptions the UIs show.

The closed sets are declared in ``core.kitchen`` (kitchens, targets) and ``core.explore`` (methods,
presets); this module only reads them, so the API's schemas, the CLI's choices, the Viser panels and
the dashboard (``GET /api/catalog``) all list the same entries in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from core.explore import METHODS, PRESETS, ExploreConfig, resolve
from core.kitchen import KITCHENS


@dataclass(frozen=True)
class KitchenEntry:
    """A kitchen and the objects (visual priors) it offers, in object-state order."""

    name: str
    targets: tuple[str, ...]


@dataclass(frozen=True)
class Entry:
    """A method or a preset: its name and one line saying what it is."""

    name: str
    description: str


@dataclass(frozen=True)
class Catalog:
    """Every kitchen with its targets, every method, every preset (the cheapest first)."""

    kitchens: tuple[KitchenEntry, ...]
    methods: tuple[Entry, ...]
    presets: tuple[Entry, ...]

    @property
    def kitchen_names(self) -> tuple[str, ...]:
        return tuple(kitchen.name for kitchen in self.kitchens)

    @property
    def targets(self) -> dict[str, tuple[str, ...]]:
        """Kitchen name -> its targets."""
        return {kitchen.name: kitchen.targets for kitchen in self.kitchens}

    @property
    def method_names(self) -> tuple[str, ...]:
        return tuple(method.name for method in self.methods)

    @property
    def preset_names(self) -> tuple[str, ...]:
        return tuple(preset.name for preset in self.presets)


def _preset_entry(name: str, config: ExploreConfig) -> Entry:
    schedule, env = config.schedule, config.env
    return Entry(name, f"{schedule.random_trajectories} random + {schedule.explore_trajectories} explored trajectories "
                       f"of {env.episode_length} steps, {env.image_size}² images")


@cache
def catalog() -> Catalog:
    """The catalogue, read from ``core.kitchen.KITCHENS``, ``core.explore.METHODS`` and ``core.explore.PRESETS``."""
    # Presets are listed by how many trajectories a run of them plans, so forms list the quickest first.
    configs = {name: resolve(name) for name in PRESETS}
    presets = sorted(configs, key=lambda name: configs[name].schedule.total_trajectories)
    return Catalog(
        kitchens=tuple(KitchenEntry(name, tuple(targets)) for name, targets in KITCHENS.items()),
        methods=tuple(Entry(method.name, method.description) for method in METHODS.values()),
        presets=tuple(_preset_entry(name, configs[name]) for name in presets),
    )
