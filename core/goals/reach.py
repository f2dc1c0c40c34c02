"""Zero-shot goal reaching: kNN retrieval, then CEM refinement in the world model, 10 trials per goal."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from core.goals.extractor import ExtractorContext, embed_goal, embed_trajectory
from core.goals.features import make_extractor
from core.goals.goal import GoalSpec
from core.goals.knn import Match, rank_trajectories
from core.types import Cancelled, ProgressCallback, Trajectory

GRIPPER = -1
"""Index of the gripper command in an action (the last of the 7)."""


@dataclass(frozen=True)
class ReachConfig:
    """The paper's protocol (top 2 retrieved trajectories x 5 executions) and the refinement budget.

    ``cem``: None plans with the run's own CEM budget (``config.planner.cem`` of the run);
    ``candidates`` / ``iterations``: when set, override that budget's sizes (elites scale along);
    ``init_std``: the spread of CEM's first sampling distribution around the retrieved actions. Kept
    tight: with a world model trained on a few dozen trajectories, wide refinement drifts away from
    sequences that worked (knife positive control, 5 executions of a retrieved expert lift from new
    resets: 1/5 at 0.3, 3/5 at 0.1, 2/5 at 0.05).
    """

    top_trajectories: int = 2
    executions: int = 5
    features: str = "change"
    cem: Any = None
    candidates: int | None = None
    iterations: int | None = None
    init_std: float = 0.1
    seed: int = 0

    def planner(self, run_cem: Any) -> Any:
        """The CEM config the refinement plans with, given the run's own."""
        cem = self.cem or run_cem
        if self.candidates is not None:
            elites = max(2, round(cem.elites * self.candidates / cem.candidates))
            cem = dataclasses.replace(cem, candidates=self.candidates, elites=min(elites, self.candidates))
        if self.iterations is not None:
            cem = dataclasses.replace(cem, iterations=self.iterations)
        return cem

    @property
    def trials(self) -> int:
        return self.top_trajectories * self.executions


@dataclass(frozen=True)
class RunContext:
    """What reaching needs from one exploration run (``load_run_context`` builds it from the store).

    ``trajectories``: (stored index, trajectory) of the run's exploration data that kNN searches;
    ``labeller``: frames -> change images, the run's f_c, so trials are stored like any trajectory;
    ``make_env``: builds the kitchen exactly as the run had it (same kitchen, target, visual prior).
    """

    run_id: int
    kitchen: str
    target: str
    method: str
    seed: int
    world_model: Any
    cem: Any
    labeller: Callable[[np.ndarray], np.ndarray]
    make_env: Callable[[], Any]
    trajectories: Sequence[tuple[int, Trajectory]]
    data_dir: Path


@dataclass
class TrialResult:
    """One executed trial: which retrieved trajectory it refined (``rank`` 0 or 1, its stored
    ``source_index``, the kNN ``match``), the stored ``trajectory`` (phase "goal"), and its verdict.

    ``oracle_success`` is the oracle's judgement for captured goals and None for uploaded ones (an
    operator labels those); ``oracle_event`` is the oracle's event for the target either way (the hint).
    ``goal_distance`` is the world model's embedding distance of the last frame to the goal.
    """

    trial: int
    rank: int
    source_index: int
    match: Match
    trajectory: Trajectory
    oracle_success: bool | None
    oracle_event: str | None
    goal_distance: float


class TrialSink(Protocol):
    """Where trials go: stores the trajectory and its GoalTrial row; returns the trajectory's id."""

    def record(self, goal: GoalSpec, run: RunContext, result: TrialResult) -> int: ...


class GoalActor:
    """Model-predictive refinement of a retrieved action sequence toward the goal.

    Distance to the goal is measured in the world model's embedding space: the embed decoder's
    prediction of h at the last imagined state of the plan against the encoder's h of the goal
    image. The first plan's mean is the retrieved trajectory's actions a_0 .. a_{k-1} (k the matched
    step); after each executed action the remaining plan is kept (shifted by one) as the next warm
    start, so the horizon shrinks until step k; past it the actor keeps the goal with one-step plans
    from a hold action (no motion, same gripper command).
    """

    def __init__(self, world_model: Any, goal_image: np.ndarray, actions: np.ndarray, cem_config: Any,
                 init_std: float, generator: torch.Generator, check_stop: Callable[[], None]) -> None:
        assert actions.ndim == 2 and len(actions) >= 1, actions.shape
        self.world_model = world_model
        self.device = world_model.device
        self.retrieved = torch.tensor(np.asarray(actions), dtype=torch.float32, device=self.device)
        self.cem_config = cem_config
        self.init_std = init_std
        self.generator = generator
        self.check_stop = check_stop
        with torch.no_grad():
            self.goal_embed = world_model.encode(torch.tensor(goal_image[None], device=self.device))[0]
        self.distances: list[float] = []

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        action_dim = self.retrieved.shape[1]
        self.action = torch.zeros(1, action_dim, device=self.device)
        self.state = self._filter(self.world_model.initial(1), observation)
        self.mean = self.retrieved.clone()
        self.std = torch.full_like(self.mean, self.init_std)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float]:
        from core.planning.cem import plan

        self.check_stop()
        if len(self.distances) > 0:
            self.state = self._filter(self.state, observation, self.action)
        self.distances.append(self.distance(self.state))
        config = dataclasses.replace(self.cem_config, horizon=len(self.mean))
        with torch.no_grad():
            result = plan(self.score, config, self.mean, self.std, self.generator)
        action = result.actions[0].clamp(-1.0, 1.0)
        self.action = action[None]
        # Warm start from the rest of this plan; hold still (same gripper) once the matched step is reached
        if len(result.mean) > 1:
            self.mean, self.std = result.mean[1:].clone(), result.std[1:].clone()
        else:
            hold = torch.zeros_like(result.mean)
            hold[:, GRIPPER] = action[GRIPPER]
            self.mean, self.std = hold, torch.full_like(hold, self.init_std)
        return action.cpu().numpy().astype(np.float32), float(result.score)

    def score(self, actions: torch.Tensor) -> torch.Tensor:
        """CEM's objective: minus the embedding distance to the goal at the plan's end; (H, N, A) -> (N,)."""
        horizon, count, _ = actions.shape
        states = self.world_model.imagine(self.state.expand(count), actions)
        predicted = self.world_model.embed_decoder(self.world_model.features(states[horizon - 1]))
        assert predicted.shape == (count, self.goal_embed.shape[0]), (predicted.shape, self.goal_embed.shape)
        return -(predicted - self.goal_embed).norm(dim=-1)

    def final_distance(self, last_frame: np.ndarray) -> float:
        """Embedding distance to the goal after the last executed action led to ``last_frame``."""
        return self.distance(self._filter(self.state, last_frame, self.action))

    def distance(self, state: Any) -> float:
        """Embedding distance of a filtered (B=1) state to the goal."""
        with torch.no_grad():
            predicted = self.world_model.embed_decoder(self.world_model.features(state))
            return float((predicted[0] - self.goal_embed).norm())

    def _filter(self, state: Any, observation: np.ndarray, action: torch.Tensor | None = None) -> Any:
        frame = torch.tensor(observation[None], device=self.device)
        if action is None:
            action = torch.zeros(1, self.retrieved.shape[1], device=self.device)
        with torch.no_grad():
            return self.world_model.obs_step(state, action, frame)


def retrieve_for_goal(goal: GoalSpec, run: RunContext, config: ReachConfig,
                      progress: ProgressCallback | None = None,
                      should_stop: Callable[[], bool] | None = None) -> tuple[list[Match], str]:
    """Build the configured phi (``fit`` is shown the run's frames: ``tcn`` loads or trains its kitchen's
    method-neutral encoder and does not use them), embed the run's trajectories (``change`` reads their stored
    c_t) and rank them for the goal by Eq. (gc-policy); returns all matches (``trajectory`` = position in ``run.trajectories``)
    and the extractor's name."""
    assert run.trajectories, f"run {run.run_id} has no exploration trajectories to search"
    context = ExtractorContext(kitchen=run.kitchen, data_dir=run.data_dir, device=run.world_model.device,
                               world_model=run.world_model, progress=progress, should_stop=should_stop,
                               labeller=run.labeller)
    extractor = make_extractor(config.features, context)
    extractor.fit([trajectory.frames for _, trajectory in run.trajectories])
    goal_embedding = embed_goal(extractor, goal.image, lambda: start_frame(goal, run, config))
    embeddings = [embed_trajectory(extractor, trajectory) for _, trajectory in run.trajectories]
    return rank_trajectories(goal_embedding, embeddings), extractor.name


def start_frame(goal: GoalSpec, run: RunContext, config: ReachConfig) -> np.ndarray:
    """The frame the first trial starts from (its seeded reset of the run's kitchen): what a relative phi
    measures the goal against. Every trial's reset puts the objects at rest; only the arm's pose differs."""
    env = run.make_env()
    try:
        observation, _ = env.reset(seed=trial_seed(config.seed, goal.goal_id, 0))
    finally:
        env.close()
    return np.asarray(observation).copy()


def trial_seed(seed: int, goal_id: int | None, trial: int) -> int:
    """The reset seed of one trial (fixed by the reach seed, the goal and the trial number)."""
    return int(np.random.SeedSequence([seed, goal_id or 0, trial, 11]).generate_state(1)[0])


def judge_trial(goal: GoalSpec, trajectory: Trajectory) -> tuple[bool | None, str | None]:
    """(oracle success, or None for uploaded goals; the oracle's event for the goal's target, the hint).

    The oracle (``core.kitchen.oracle.judge``, all thresholds there) judges every step against the
    trial's start. A captured goal names an event relative to that start too (its recorded object
    state judged against the trial's start: "opened" beyond the door threshold, "lifted" for the
    knife); the trial succeeds when some step shows that same event. Should the trial start already
    at the goal (no event between them), it succeeds when it ends there still (no event between the
    goal state and the last state).
    """
    from core.kitchen.oracle import judge

    start = trajectory.object_state[0]
    events = [judge(goal.target, start, state)["event"] for state in trajectory.object_state[1:]]
    hint = next((event for event in events if event is not None), None)
    if goal.source == "uploaded":
        return None, hint
    wanted = judge(goal.target, start, goal.object_state)["event"]
    if wanted is None:
        return not judge(goal.target, goal.object_state, trajectory.object_state[-1])["success"], hint
    return wanted in events, hint if wanted not in events else wanted


def run_reach(
    goal: GoalSpec,
    run: RunContext,
    sink: TrialSink,
    config: ReachConfig = ReachConfig(),
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Reach ``goal`` zero-shot with ``run``'s data and world model: the top ``config.top_trajectories``
    kNN matches, each executed ``config.executions`` times, every trial stored through ``sink``.

    Progress events: {"kind": "features", ...} while phi trains, {"kind": "retrieved", "matches": [...]},
    then {"kind": "trial", "done": n, "total": 10, ...} per trial. Raises ``Cancelled`` between steps
    once ``should_stop()`` is true (finished trials stay stored). Returns the summary.
    """
    emit = progress or (lambda event: None)

    def check_stop() -> None:
        if should_stop is not None and should_stop():
            raise Cancelled(f"reaching goal {goal.goal_id} with run {run.run_id} stopped")

    # Retrieve
    emit({"kind": "status", "message": f"ranking {len(run.trajectories)} trajectories by Eq. (gc-policy)"})
    ranked, features = retrieve_for_goal(goal, run, config, emit, should_stop)
    top = ranked[: config.top_trajectories]
    emit({"kind": "retrieved", "features": features, "matches": _match_rows(run, top)})

    # Execute each retrieved trajectory `executions` times, refining with CEM
    env = run.make_env()
    cem_config = config.planner(run.cem)
    total = len(top) * config.executions
    results: list[TrialResult] = []
    try:
        for trial in range(total):
            check_stop()
            rank = trial // config.executions
            result = execute_trial(goal, run, env, config, cem_config, trial, rank, top[rank], features, check_stop)
            trajectory_id = sink.record(goal, run, result)
            results.append(result)
            emit({"kind": "trial", "done": trial + 1, "total": total, "trial": trial,
                  "trajectory_id": trajectory_id, "success": result.oracle_success, "event": result.oracle_event,
                  "metrics": {"goal/distance": result.goal_distance, "goal/knn_distance": result.match.distance}})
    finally:
        env.close()
    summary = _summary(goal, run, features, top, results)
    emit({"kind": "finished", "done": len(results), "total": len(results), "summary": summary})
    return summary


def execute_trial(goal: GoalSpec, run: RunContext, env: Any, config: ReachConfig, cem_config: Any, trial: int,
                  rank: int, match: Match, features: str, check_stop: Callable[[], None]) -> TrialResult:
    """One trial: refine the matched trajectory's actions up to its matched step with a ``GoalActor``
    from a fresh kitchen at the run's visual prior (a seeded reset), then judge it."""
    from core.explore.rollout import collect_trajectory

    source_index, source = run.trajectories[match.trajectory]
    steps = max(match.step, 1)
    seed = trial_seed(config.seed, goal.goal_id, trial)
    generator = torch.Generator(device=run.world_model.device).manual_seed(seed)
    actor = GoalActor(run.world_model, goal.image, source.actions[:steps], cem_config, config.init_std,
                      generator, check_stop)
    trajectory, _ = collect_trajectory(env, actor, run.labeller, phase="goal", seed=seed)
    oracle_success, oracle_event = judge_trial(goal, trajectory)
    goal_distance = actor.final_distance(trajectory.frames[-1])
    trajectory.info.update(method=run.method, goal={
        "goal_id": goal.goal_id, "trial": trial, "rank": rank, "source_index": source_index,
        "source_phase": source.phase, "matched_step": match.step, "knn_distance": match.distance, "features": features,
        "oracle_success": oracle_success, "oracle_event": oracle_event, "goal_distance": goal_distance,
        "planned_distances": actor.distances})
    return TrialResult(trial, rank, source_index, match, trajectory, oracle_success, oracle_event, goal_distance)


def _match_rows(run: RunContext, matches: Sequence[Match]) -> list[dict[str, Any]]:
    """The retrieved matches as reported: the stored index of each trajectory, the step and the distance."""
    return [{"index": run.trajectories[m.trajectory][0], "step": m.step, "distance": m.distance} for m in matches]


def _summary(goal: GoalSpec, run: RunContext, features: str, top: Sequence[Match],
             results: Sequence[TrialResult]) -> dict[str, Any]:
    judged = [r.oracle_success for r in results if r.oracle_success is not None]
    return {
        "goal_id": goal.goal_id, "run_id": run.run_id, "method": run.method, "target": goal.target,
        "features": features, "trials": len(results),
        "matches": _match_rows(run, top),
        "oracle_successes": sum(judged) if judged else None,
        "success_rate": float(np.mean(judged)) if judged else None,
        "events": [r.oracle_event for r in results],
    }
