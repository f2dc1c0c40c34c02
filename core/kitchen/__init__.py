"""The simulated play kitchens: scenes, the Gymnasium environment, oracles, experts and visual priors."""

from __future__ import annotations

import gymnasium as gym

from core.kitchen.env import AlanKitchenEnv
from core.kitchen.layout import KITCHENS

ENV_ID = "AlanKitchen-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="core.kitchen.env:AlanKitchenEnv")

__all__ = ["ENV_ID", "KITCHENS", "AlanKitchenEnv"]
