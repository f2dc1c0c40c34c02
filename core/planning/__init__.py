"""CEM planning in the world model and the exploration objectives it maximises."""

from core.planning.cem import CEMConfig, CEMResult, plan, random_shooting, shift
from core.planning.imagination import Imagination, can_compile, fast_bfloat16
from core.planning.objectives import (
    ObjectiveWeights,
    Precision,
    alan,
    change_disagreement,
    environment_change,
    latent_disagreement,
)

__all__ = ["CEMConfig", "CEMResult", "Imagination", "ObjectiveWeights", "Precision", "alan", "can_compile",
           "change_disagreement", "environment_change", "fast_bfloat16", "latent_disagreement", "plan", "random_shooting", "shift"]
