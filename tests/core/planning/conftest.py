"""The planning tests share the model tests' fixtures (one thread, a trained tiny model)."""

from tests.core.models.conftest import _one_thread, trained_world_model

__all__ = ["_one_thread", "trained_world_model"]
