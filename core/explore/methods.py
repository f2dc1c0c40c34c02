"""The five exploration methods (paper §Baselines and Ablations): what each acts with and plans on."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Objective = Literal["none", "change", "change+disagreement", "latent_disagreement"]
Actor = Literal["random", "planner", "policy"]


@dataclass(frozen=True)
class Method:
    """One exploration method. Every method trains the same world model on the data it collects;
    the fields say what picks the actions and which extra networks the trainer keeps up to date.

    actor: "random" (uniform actions), "planner" (CEM in the world model on ``objective``) or
    "policy" (the AWR policy acting alone on the filtered world-model features).
    objective: what CEM maximises (Eq. max_ec, Eq. max_ec + Eq. disag_rew, or LEXA's latent
    disagreement); "none" for methods that do not plan.
    awr_init: the AWR policy rolled through the model in imagination gives CEM's initial mean.
    """

    name: str
    actor: Actor
    objective: Objective
    awr_init: bool
    description: str

    @property
    def trains_policy(self) -> bool:
        return self.awr_init or self.actor == "policy"

    @property
    def trains_change_ensemble(self) -> bool:
        return self.objective == "change+disagreement"

    @property
    def trains_latent_ensemble(self) -> bool:
        return self.objective == "latent_disagreement"


METHODS: dict[str, Method] = {
    method.name: method
    for method in (
        Method(
            "alan",
            actor="planner",
            objective="change+disagreement",
            awr_init=True,
            description="CEM on environment change plus change-space ensemble disagreement, AWR-initialised",
        ),
        Method(
            "ec",
            actor="planner",
            objective="change",
            awr_init=True,
            description="CEM on environment change only (ablation without the agent-centric term), AWR-initialised",
        ),
        Method(
            "awr",
            actor="policy",
            objective="none",
            awr_init=False,
            description="the AWR policy trained on the top trajectories by change, acting without planning",
        ),
        Method(
            "lexa",
            actor="planner",
            objective="latent_disagreement",
            awr_init=False,
            description="LEXA's explorer: latent (Plan2Explore) disagreement through the same world model and CEM",
        ),
        Method(
            "random",
            actor="random",
            objective="none",
            awr_init=False,
            description="uniform random actions in [-1, 1]",
        ),
    )
}


def get_method(name: str) -> Method:
    """The method called ``name``; a clear error listing the known ones otherwise."""
    if name not in METHODS:
        raise KeyError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    return METHODS[name]
