"""Exploration: the five methods, the presets and the asynchronous sampler/trainer loop (Algorithm 1)."""

from core.explore.loop import run_exploration
from core.explore.methods import METHODS, Method, get_method
from core.explore.presets import PRESETS, ExploreConfig, explore_config, resolve

__all__ = ["METHODS", "PRESETS", "ExploreConfig", "Method", "explore_config", "get_method", "resolve", "run_exploration"]
