"""CEM planning in the world model and the exploration objectives it maximises."""

from core.planning.cem import CEMConfig, CEMResult, plan, random_shooting, shift
from core.planning.objectives import (
    ObjectiveWeights,
    alan,
    change_disagreement,
    environment_change,
    latent_disagreement,
)

__all__ = ["CEMConfig", "CEMResult", "ObjectiveWeights", "alan", "change_disagreement", "environment_change",
           "latent_disagreement", "plan", "random_shooting", "shift"]
