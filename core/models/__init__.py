"""World model (RSSM with change head), disagreement ensembles and the AWR biasing policy."""

from core.models.awr import AWRPolicy, change_rewards
from core.models.config import AWRConfig, EnsembleConfig, WorldModelConfig
from core.models.ensembles import ChangeEnsemble, LatentEnsemble
from core.models.rssm import RSSMState
from core.models.world_model import WorldModel, batch_to_tensors

__all__ = ["AWRConfig", "AWRPolicy", "ChangeEnsemble", "EnsembleConfig", "LatentEnsemble", "RSSMState",
           "WorldModel", "WorldModelConfig", "batch_to_tensors", "change_rewards"]
