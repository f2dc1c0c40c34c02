"""The planning tests share the model tests' fixtures (one thread, private data dir, a trained tiny model)."""

from tests.core.models.conftest import _data_dir, _one_thread, trained_world_model

__all__ = ["_data_dir", "_one_thread", "trained_world_model"]
