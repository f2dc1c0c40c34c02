"""Exploration run configuration: frozen dataclasses, layered defaults and the smoke/small/paper overlays."""

from __future__ import annotations

import dataclasses
import json
import typing
from dataclasses import dataclass, field
from typing import Any, cast

from core.change.metric import ChangeConfig
from core.explore.methods import get_method
from core.kitchen.controller import ControllerConfig
from core.models.config import AWRConfig, EnsembleConfig, WorldModelConfig
from core.planning.cem import CEMConfig
from core.planning.objectives import ObjectiveWeights


@dataclass(frozen=True)
class EnvConfig:
    """How the kitchen is set up for every trajectory."""

    image_size: int = 128
    episode_length: int = 20
    reset_mode: str = "prior"
    gripper_deadband: float = 0.0  # ControllerConfig.gripper_deadband: how the gripper command a_6 is read

    @property
    def controller(self) -> ControllerConfig:
        return ControllerConfig(gripper_deadband=self.gripper_deadband)


@dataclass(frozen=True)
class ScheduleConfig:
    """How many trajectories, how much training, how often to checkpoint (Algorithm 1's two loops).

    The trainer starts once ``random_trajectories`` are stored, runs ``pretrain_updates`` before the
    first explored trajectory, then keeps to ``updates_per_trajectory`` updates per stored trajectory.
    ``synchronous`` makes the sampler wait until the trainer has caught up with that ratio before each
    explored trajectory, so a seeded run is reproducible; otherwise the two threads run freely.
    ``recent_fraction`` of each batch's windows (rounded) are drawn from the run's ``recent_trajectories``
    newest trajectories, the rest uniformly over all of them (0, the default: uniform replay, where the paper
    is silent; docs/science.md §33 tests more on development seeds).
    """

    random_trajectories: int = 25
    explore_trajectories: int = 125
    pretrain_updates: int = 200
    updates_per_trajectory: int = 10
    batch_size: int = 16
    batch_length: int = 20
    awr_top_n: int = 10
    awr_every: int = 5
    publish_every: int = 5
    checkpoint_every: int = 5
    # Synchronous by default (docs/science.md, wave 3): every method then acts on exactly the updates the
    # schedule owes, whatever its sampling cost and the machine's load (asynchronous runs on a loaded
    # machine gave ALAN, LEXA and EC 920, 795 and 755 of 1 440 updates).
    synchronous: bool = True
    recent_fraction: float = 0.0
    recent_trajectories: int = 10

    def __post_init__(self) -> None:
        counts = (self.random_trajectories, self.explore_trajectories, self.pretrain_updates, self.updates_per_trajectory)
        assert min(counts) >= 0, counts
        if not 0.0 <= self.recent_fraction <= 1.0:
            raise ValueError(f"schedule.recent_fraction must lie in [0, 1], got {self.recent_fraction!r}")
        if self.recent_trajectories < 1:
            raise ValueError(f"schedule.recent_trajectories must be at least 1, got {self.recent_trajectories!r}")
        periods = (self.batch_size, self.batch_length, self.awr_top_n, self.awr_every, self.publish_every,
                   self.checkpoint_every)
        assert min(periods) >= 1, periods

    @property
    def total_trajectories(self) -> int:
        return self.random_trajectories + self.explore_trajectories

    @property
    def recent_windows(self) -> int:
        """How many of a batch's windows come from the newest trajectories."""
        return round(self.recent_fraction * self.batch_size)


@dataclass(frozen=True)
class PlannerConfig:
    """CEM's budget, how the objective's terms add up (Eq. max_ec, Eq. disag_rew, latent disagreement), and
    where a method with ``awr_init`` (alan, ec) starts CEM on each step (``initial_mean``):

    - "policy": every step from the AWR policy's imagined actions (Algorithm 1 read step by step), with the
      previous plan, shifted by one, scored as a proposal;
    - "previous": a trajectory's first step from the AWR policy's imagined actions, every later step from the
      previous plan shifted by one (as lexa, and as TD-MPC2 warm-starts), with the AWR policy's imagined
      actions scored as a proposal. Tested on development seeds and not adopted (docs/science.md §31).

    lexa has no policy and always starts from its previous plan."""

    cem: CEMConfig = field(default_factory=CEMConfig)
    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    initial_mean: str = "policy"

    def __post_init__(self) -> None:
        if self.initial_mean not in ("policy", "previous"):
            raise ValueError(f"planner.initial_mean must be 'policy' or 'previous', got {self.initial_mean!r}")


@dataclass(frozen=True)
class ExploreConfig:
    """Everything that defines one exploration run; saved as JSON beside the run so it can be resumed."""

    preset: str = "paper"
    kitchen: str = "kitchen1"
    target: str = "cabinet"
    method: str = "alan"
    seed: int = 0
    device: str | None = None
    env: EnvConfig = field(default_factory=EnvConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    # The paper observes 128x128 RGB: the world model's encoder sees the frames at full size (paper preset).
    # The change head reads s_0 beside s_t (chosen on development seeds: docs/science.md, wave 3, §12-13).
    world_model: WorldModelConfig = field(default_factory=lambda: WorldModelConfig(obs_size=128, change_from_start=True))
    ensemble: EnsembleConfig = field(default_factory=EnsembleConfig)
    awr: AWRConfig = field(default_factory=AWRConfig)
    change: ChangeConfig = field(default_factory=ChangeConfig)

    def __post_init__(self) -> None:
        get_method(self.method)
        assert self.change.change_size == self.world_model.change_size, (
            "the change head predicts the labeller's change image",
            self.change.change_size,
            self.world_model.change_size,
        )
        assert not self.world_model.change_from_start or self.schedule.batch_length == self.env.episode_length, (
            "a change head that reads s_0 trains on whole trajectories: batch_length must be the episode length",
            self.schedule.batch_length,
            self.env.episode_length,
        )
        assert self.env.episode_length >= self.schedule.batch_length, (
            "batch_length must fit in one trajectory",
            self.env.episode_length,
            self.schedule.batch_length,
        )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExploreConfig:
        return _build(cls, data)


# Overlays are nested dicts applied on top of the defaults (which are the paper's settings).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "small": {
        "schedule": {
            "random_trajectories": 10,
            "explore_trajectories": 30,
            "pretrain_updates": 60,
            "updates_per_trajectory": 4,
            "batch_size": 8,
            "awr_top_n": 5,
        },
        "planner": {"cem": {"candidates": 256, "horizon": 8, "iterations": 3, "elites": 24}},
        "world_model": dataclasses.asdict(WorldModelConfig.small(change_from_start=True)),
    },
    "smoke": {
        "env": {"image_size": 64, "episode_length": 5},
        "schedule": {
            "random_trajectories": 2,
            "explore_trajectories": 2,
            "pretrain_updates": 2,
            "updates_per_trajectory": 1,
            "batch_size": 2,
            "batch_length": 4,
            "awr_top_n": 2,
            "awr_every": 1,
            "publish_every": 1,
            "checkpoint_every": 1,
            "synchronous": True,
        },
        "planner": {"cem": {"candidates": 16, "horizon": 3, "iterations": 2, "elites": 4}},
        "world_model": dataclasses.asdict(WorldModelConfig.tiny()),
        "ensemble": {"members": 2, "hidden_dim": 32, "layers": 1},
        "awr": {"hidden_dim": 32},
    },
}


def resolve(preset: str = "paper", **overrides: Any) -> ExploreConfig:
    """The defaults, then the named preset's overlay, then ``overrides`` (nested dicts or values)."""
    if preset not in PRESETS:
        raise KeyError(f"unknown preset {preset!r}; known: {', '.join(PRESETS)}")
    data = ExploreConfig().to_dict()
    _merge(data, PRESETS[preset])
    _merge(data, {"preset": preset, **overrides})
    return ExploreConfig.from_dict(data)


def _merge(base: dict[str, Any], overlay: dict[str, Any]) -> None:
    for key, value in overlay.items():
        if key not in base:
            raise KeyError(f"unknown config key {key!r}; known: {', '.join(base)}")
        if isinstance(value, dict) and isinstance(base[key], dict):
            _merge(base[key], value)
        else:
            base[key] = value


def _build(cls: type, data: dict[str, Any]) -> Any:
    """Rebuild a (nested) frozen dataclass from plain JSON data, turning lists back into tuples."""
    hints = typing.get_type_hints(cls)
    values = {}
    for item in dataclasses.fields(cls):
        if item.name not in data:
            continue
        value, kind = data[item.name], hints[item.name]
        if dataclasses.is_dataclass(kind) and isinstance(value, dict):
            value = _build(cast(type, kind), value)
        elif isinstance(value, list):
            value = tuple(value)
        values[item.name] = value
    unknown = set(data) - {item.name for item in dataclasses.fields(cls)}
    assert not unknown, f"unknown keys for {cls.__name__}: {sorted(unknown)}"
    return cls(**values)


def explore_config(
    preset: str,
    kitchen: str,
    target: str,
    method: str,
    seed: int = 0,
    trajectories: int | None = None,
    device: str | None = None,
    compile_planner: bool = False,
    settings: dict[str, Any] | None = None,
) -> ExploreConfig:
    """The resolved config of one run, as ``alan explore`` builds it: ``trajectories`` is the total,
    the preset's random phase included (a total below it shortens the random phase); ``compile_planner``
    compiles the planner's imagined rollouts (``CEMConfig.compile``); ``settings`` is a nested overlay
    applied last (``parse_settings`` builds one from ``--set`` arguments)."""
    overrides: dict[str, Any] = {"kitchen": kitchen, "target": target, "method": method, "seed": seed, "device": device}
    if compile_planner:
        overrides["planner"] = {"cem": {"compile": True}}
    if trajectories is not None:
        base = resolve(preset)
        random_count = min(base.schedule.random_trajectories, trajectories)
        overrides["schedule"] = {"random_trajectories": random_count, "explore_trajectories": trajectories - random_count}
    config = resolve(preset, **overrides)
    if not settings:
        return config
    data = config.to_dict()
    _merge(data, settings)
    return ExploreConfig.from_dict(data)


def parse_settings(assignments: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``["planner.weights.normalize=true", "schedule.synchronous=true"]`` -> the nested overlay. Values are
    JSON (``true``, ``0.5``, ``"conv"``); a bare word that is not JSON is taken as a string. Raises
    ``ValueError`` naming the assignment and the keys a level offers when a path is not a config field."""
    overlay: dict[str, Any] = {}
    known: dict[str, Any] = ExploreConfig().to_dict()
    for assignment in assignments:
        path, equals, text = assignment.partition("=")
        if not equals or not path.strip():
            raise ValueError(f"--set {assignment!r}: expected KEY=VALUE, e.g. planner.weights.normalize=true")
        keys = path.strip().split(".")
        level, target = known, overlay
        for depth, key in enumerate(keys):
            if not isinstance(level, dict) or key not in level:
                offered = ", ".join(sorted(level)) if isinstance(level, dict) else "none (not a section)"
                raise ValueError(f"--set {assignment!r}: {'.'.join(keys[:depth + 1])!r} is not a config field; "
                                 f"known here: {offered}")
            if depth == len(keys) - 1:
                if isinstance(level[key], dict):
                    raise ValueError(f"--set {assignment!r}: {path!r} is a section; set one of its fields: "
                                     f"{', '.join(sorted(level[key]))}")
                try:
                    target[key] = json.loads(text)
                except json.JSONDecodeError:
                    target[key] = text
            else:
                level, target = level[key], target.setdefault(key, {})
    return overlay

