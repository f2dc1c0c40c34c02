"""The model-based actors: CEM on a method's objective (alan, ec, lexa) and the AWR policy alone (awr)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from core.explore.agent import ExplorationAgent
from core.models.rssm import RSSMState
from core.planning import objectives
from core.planning.cem import plan, shift


class _FilteredActor:
    """Keeps the posterior state s_t of the trajectory so far, one ``obs_step`` per executed action."""

    def __init__(self, agent: ExplorationAgent, generator: torch.Generator, check_stop: Callable[[], None]) -> None:
        self.agent = agent
        self.world_model = agent.world_model
        self.generator = generator
        self.check_stop = check_stop
        self.state: RSSMState | None = None
        self.origin: RSSMState | None = None  # s_0, the trajectory's first posterior (the change head's reference)
        self.last_action: torch.Tensor | None = None
        self.seconds: list[float] = []
        # Thread CPU time as well as wall time: on a shared machine it is the figure that holds up
        # (with one torch thread it equals the wall time of an idle machine).
        self.cpu_seconds: list[float] = []
        self.predicted_change = 0.0  # cells the world model expects changed, summed over the trajectory

    def _frame(self, observation: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(observation)).to(self.agent.device)[None]

    @torch.no_grad()
    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        # x_0 follows a zero action from the initial state, as in the world model's training filter.
        self.world_model.eval()
        zero = torch.zeros(1, self.world_model.config.action_dim, device=self.agent.device)
        self.state = self.world_model.obs_step(self.world_model.initial(1), zero, self._frame(observation))
        self.origin = self.state
        self.last_action = None
        self.predicted_change = 0.0

    @torch.no_grad()
    def _advance(self, observation: np.ndarray) -> RSSMState:
        assert self.state is not None, "begin() must be called after reset"
        if self.last_action is not None:
            self.state = self.world_model.obs_step(self.state, self.last_action[None], self._frame(observation))
        return self.state

    def _executed(self, action: torch.Tensor, started: tuple[float, float]) -> np.ndarray:
        self.last_action = action
        self.seconds.append(time.perf_counter() - started[0])
        self.cpu_seconds.append(time.thread_time() - started[1])
        # What the model expects c_{t+1} to hold after this action (instrumentation: predicted against
        # realised change per trajectory), from the prior one step ahead of the filtered state.
        assert self.state is not None
        expected = self.world_model.change(self.world_model.imagine_step(self.state, action[None]), self.origin)
        self.predicted_change += float(expected.sum())
        return action.cpu().numpy().astype(np.float32)

    def _prediction_metrics(self) -> dict[str, float]:
        return {"explore/predicted_change_sum": self.predicted_change}


class PolicyActor(_FilteredActor):
    """``awr``: the AWR policy's mean action on the filtered features, no planning."""

    @torch.no_grad()
    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        self.check_stop()
        started = time.perf_counter(), time.thread_time()
        state = self._advance(observation)
        action = self.agent.networks["policy"].act(self.world_model.features(state))[0]
        return self._executed(action, started), None

    def metrics(self) -> dict[str, float]:
        if not self.seconds:
            return {}
        return {
            "time/policy_ms_per_action": 1000.0 * float(np.mean(self.seconds)),
            "time/policy_cpu_ms_per_action": 1000.0 * float(np.mean(self.cpu_seconds)),
            **self._prediction_metrics(),
        }


class PlanningActor(_FilteredActor):
    """``alan``, ``ec``, ``lexa``: model-predictive CEM from s_t on the method's objective.

    The initial mean is the AWR policy rolled through the model in imagination (Algorithm 1) for
    methods with ``awr_init``, otherwise the previous step's solution shifted by one; the other of the
    two, where there is one, is scored as a proposal. ``PlannerConfig.initial_mean = "previous"`` gives
    ``awr_init`` methods the previous solution as the mean after a trajectory's first step.
    """

    def __init__(self, agent: ExplorationAgent, generator: torch.Generator, check_stop: Callable[[], None]) -> None:
        super().__init__(agent, generator, check_stop)
        self.cem = agent.config.planner.cem
        self.previous_mean: torch.Tensor | None = None
        self.scores: list[float] = []
        self.spreads: dict[str, list[float]] = {}

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        super().begin(observation, info)
        self.previous_mean = None

    @torch.no_grad()
    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        self.check_stop()
        started = time.perf_counter(), time.thread_time()
        state = self._advance(observation)
        # The trajectory ends after episode_length actions: imagined steps past it count for nothing.
        steps_left = self.agent.config.env.episode_length - int(info.get("t", 0))
        objective = self._objective(state, max(1, steps_left))
        mean, proposals = self._initial_mean(state)
        result = plan(objective, self.cem, mean, generator=self.generator, proposals=proposals)
        for name, spread in objective.spreads().items():
            self.spreads.setdefault(name, []).append(spread)
        self.previous_mean = result.mean
        self.scores.append(result.score)
        return self._executed(result.actions[0], started), result.score

    def _initial_mean(self, state: RSSMState) -> tuple[torch.Tensor, torch.Tensor | None]:
        """CEM's initial mean (H, A) and the further proposals (H, P, A) it scores, if any."""
        previous = None if self.previous_mean is None else shift(self.previous_mean)
        if not self.agent.method.awr_init:
            if previous is not None:
                return previous, None
            return torch.zeros((self.cem.horizon, self.world_model.config.action_dim), device=self.agent.device), None
        policy = self.agent.networks["policy"].imagine_actions(self.world_model, state, self.cem.horizon)[:, 0]
        if previous is None:
            return policy, None
        if self.agent.config.planner.initial_mean == "previous":
            return previous, policy[:, None]  # the policy's plan stays a candidate
        return policy, previous[:, None]  # the last plan stays a candidate

    def _objective(self, state: RSSMState, steps: int) -> objectives.Objective:
        method, networks = self.agent.method, self.agent.networks
        weights = self.agent.config.planner.weights
        precision = objectives.Precision.of(self.cem)
        if method.objective == "change":
            return objectives.environment_change(self.world_model, state, precision, steps, self.origin)
        if method.objective == "change+disagreement":
            return objectives.alan(self.world_model, networks["change_ensemble"], state, weights, precision, steps,
                                   self.origin)
        assert method.objective == "latent_disagreement", method.objective
        return objectives.latent_disagreement(self.world_model, networks["latent_ensemble"], state, weights,
                                              precision, steps)

    def metrics(self) -> dict[str, float]:
        if not self.seconds:
            return {}
        return {
            "plan/score_mean": float(np.mean(self.scores)),
            "plan/score_first": self.scores[0],
            "time/plan_ms_per_action": 1000.0 * float(np.mean(self.seconds)),
            "time/plan_cpu_ms_per_action": 1000.0 * float(np.mean(self.cpu_seconds)),
            # How far apart the candidates' terms were, per plan (the last CEM iteration), averaged.
            **{f"plan/spread_{name}": float(np.mean(values)) for name, values in self.spreads.items()},
            **self._prediction_metrics(),
        }


def method_actor(agent: ExplorationAgent, generator: torch.Generator,
                 check_stop: Callable[[], None]) -> PlanningActor | PolicyActor:
    """The actor of ``agent``'s method (``random`` has none: the loop's ``RandomActor`` acts for it)."""
    if agent.method.actor == "policy":
        return PolicyActor(agent, generator, check_stop)
    return PlanningActor(agent, generator, check_stop)
