"""Frozen size and loss configurations of the world model, the ensembles and the AWR policy."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WorldModelConfig:
    """Sizes and loss weights of the RSSM world model.

    The stochastic state is discrete (``stoch_groups`` categoricals of ``stoch_classes`` classes,
    DreamerV2-style, as in the LEXA code ALAN builds on): KL balancing was designed for it and the
    categorical KL stays bounded, so free nats act as a clean floor. The encoder sees frames resized
    to ``obs_size``; the image decoder reconstructs at ``decode_size`` (cheaper than the input size);
    the change head predicts the ``change_size`` x ``change_size`` binary change image.
    """

    action_dim: int = 7
    obs_size: int = 64
    stem: str = "conv"  # the encoder's first layer: "conv" (4x4 / 2) or "patch" (8x8 / 4, see ImageEncoder)
    decode_size: int = 32
    change_size: int = 32
    conv_depth: int = 12
    embed_dim: int = 256
    deter_dim: int = 128
    stoch_groups: int = 16
    stoch_classes: int = 8
    hidden_dim: int = 128
    change_hidden: int = 64
    change_prior_logit: float = -4.0
    # The change head reads the trajectory's first state s_0 beside s_t: c_t = f_c(x_t, x_0) is a function
    # of both frames, and in continual play x_0 differs between trajectories (a door left open stays open).
    change_from_start: bool = False
    unimix: float = 0.01
    kl_balance: float = 0.8
    free_nats: float = 1.0
    kl_scale: float = 1.0
    image_scale: float = 1.0
    embed_scale: float = 1.0
    change_scale: float = 1.0
    learning_rate: float = 6e-4
    grad_clip: float = 100.0

    def __post_init__(self) -> None:
        assert self.obs_size in (32, 64, 128), self.obs_size
        assert self.stem in ("conv", "patch") and (self.stem == "conv" or self.obs_size >= 64), (self.stem, self.obs_size)
        assert self.decode_size in (32, 64) and self.decode_size <= self.obs_size, (self.decode_size, self.obs_size)
        assert 0.0 <= self.kl_balance <= 1.0, self.kl_balance

    @property
    def stoch_dim(self) -> int:
        return self.stoch_groups * self.stoch_classes

    @property
    def feature_dim(self) -> int:
        return self.deter_dim + self.stoch_dim

    @classmethod
    def tiny(cls, **overrides) -> WorldModelConfig:
        """CI-sized: learns something in seconds; for tests and the smoke preset. The raised learning rate
        makes imagined change depend on actions after ~150 updates on a toy world (~250 at 6e-4)."""
        values = dict(obs_size=32, decode_size=32, conv_depth=8, embed_dim=64, deter_dim=64, stoch_groups=8,
                      stoch_classes=8, hidden_dim=64, change_hidden=64, learning_rate=2e-3)
        return cls(**{**values, **overrides})

    @classmethod
    def small(cls, **overrides) -> WorldModelConfig:
        """The defaults, sized for two CPU cores: 64x64 in, 32x32 out, narrow convolutions, a 128-wide
        GRU; the sizes (and what each choice cost) are measured in benchmarks/models.py. The ``paper``
        preset uses the same widths on 128x128 frames."""
        return cls(**overrides)


@dataclass(frozen=True)
class EnsembleConfig:
    """Sizes of the disagreement ensembles (change space for ALAN, latent space for LEXA).

    The change ensemble works on the predicted change image average-pooled to ``pooled_size``
    squared cells: the disagreement is about where objects move, and a 1024-wide input and output
    per member would cost more than the whole dynamics rollout inside CEM.
    """

    members: int = 5
    hidden_dim: int = 64
    layers: int = 2
    pooled_size: int = 8
    learning_rate: float = 3e-4
    grad_clip: float = 100.0

    def __post_init__(self) -> None:
        assert self.members >= 2, self.members
        assert self.layers >= 1, self.layers


@dataclass(frozen=True)
class AWRConfig:
    """Advantage-weighted regression of a Gaussian policy on world-model features."""

    hidden_dim: int = 128
    beta: float = 1.0
    max_weight: float = 20.0
    min_std: float = 0.05
    max_std: float = 1.0
    learning_rate: float = 3e-4
    value_learning_rate: float = 3e-4
    discount: float = 0.95
    grad_clip: float = 100.0
