"""One trajectory in the kitchen: reset at the visual prior, act, label with f_c, score with the oracle."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from core.kitchen import layout
from core.types import Phase, Trajectory


class Actor(Protocol):
    """Picks the actions of one trajectory; ``begin`` is called after each reset."""

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None: ...

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        """The next action (A,) in [-1, 1] and the planner's predicted reward for it (None if unplanned)."""
        ...

    def metrics(self) -> dict[str, float]:
        """Summary figures of the trajectory just acted (``plan/...``, ``time/...``)."""
        ...


PINCH_WIDTH = 0.005
"""Metres between the finger pads above which fingers commanded shut for a step are held apart by something (shut
on nothing they close to about 0; open, 0.08)."""


def pinched(proprio: np.ndarray) -> bool:
    """Whether the gripper width in ``proprio`` (``core.kitchen.env.PROPRIO_NAMES``) says the fingers stopped on
    something (call it only for fingers that were commanded shut on this step and the one before)."""
    from core.kitchen.env import PROPRIO_NAMES

    return bool(proprio[PROPRIO_NAMES.index("gripper_width")] > PINCH_WIDTH)


Labeller = Callable[[np.ndarray], np.ndarray]
"""frames (T+1, H, W, 3) uint8 -> change (T+1, C, C) bool with c_t = f_c(x_t, x_0)."""


@dataclass(frozen=True)
class RolloutTimings:
    """Seconds spent in each part of one trajectory."""

    act: float
    env: float
    label: float

    def as_metrics(self, steps: int) -> dict[str, float]:
        return {
            "time/act_ms_per_step": 1000.0 * self.act / steps,
            "time/env_ms_per_step": 1000.0 * self.env / steps,
            "time/label_s": self.label,
        }


def collect_trajectory(
    env: Any,
    actor: Actor,
    labeller: Labeller,
    phase: Phase,
    seed: int | None = None,
    interventions_before: int = 0,
) -> tuple[Trajectory, RolloutTimings]:
    """Run one episode of ``env.episode_length`` steps and return it labelled and judged.

    ``seed`` starts a fresh kitchen (the first trajectory of a session); without it the objects stay
    as the last trajectory left them, as in the paper's continual play. The oracle's verdict is the
    first step at which the target counts as a success (judged against the trajectory's start).
    ``info["interventions"]`` counts the environment's interventions since the previous trajectory
    ended (its cumulative count was ``interventions_before``; a fresh kitchen starts from 0), so the
    resets that had to restore an object count too.
    """
    observation, info = env.reset(seed=seed)
    if seed is not None:
        interventions_before = 0
    frames, proprio, object_state = [observation], [info["proprio"]], [info["object_state"]]
    actions, predicted = [], []
    events: dict[str, Any] = {"success": False, "event": None, "step": None}
    act_seconds = env_seconds = 0.0
    contact_steps = hold = longest_hold = pinch = longest_pinch = 0
    was_closed = False
    actor.begin(observation, info)
    truncated = False
    while not truncated:
        started = time.perf_counter()
        action, reward = actor.act(observation, info)
        act_seconds += time.perf_counter() - started
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        assert action.shape == env.action_space.shape, (action.shape, env.action_space.shape)
        started = time.perf_counter()
        observation, _, terminated, truncated, info = env.step(action)
        env_seconds += time.perf_counter() - started
        assert not terminated, "the kitchen never terminates an episode"
        frames.append(observation)
        proprio.append(info["proprio"])
        object_state.append(info["object_state"])
        actions.append(action)
        predicted.append(np.nan if reward is None else reward)
        contact_steps += int(info["contact"])
        hold = hold + 1 if info["contact"] and info["gripper_closed"] else 0
        longest_hold = max(longest_hold, hold)
        pinching = info["contact"] and info["gripper_closed"] and was_closed and pinched(info["proprio"])
        pinch = pinch + 1 if pinching else 0
        longest_pinch = max(longest_pinch, pinch)
        was_closed = bool(info["gripper_closed"])
        verdict = info["events"]
        if verdict["success"] and not events["success"]:
            events = {"success": True, "event": verdict["event"], "step": len(actions)}
    started = time.perf_counter()
    frame_array = np.stack(frames)
    change = labeller(frame_array)
    label_seconds = time.perf_counter() - started
    steps = len(actions)
    assert change.shape[0] == steps + 1 and change.dtype == bool, (change.shape, change.dtype)
    predicted_array = np.asarray(predicted, dtype=np.float32)
    motions = layout.object_motions(env.kitchen, np.stack(object_state))
    trajectory = Trajectory(
        frames=frame_array,
        actions=np.stack(actions).astype(np.float32),
        proprio=np.stack(proprio).astype(np.float32),
        change=change,
        change_sum=change.reshape(steps + 1, -1).sum(axis=1).astype(np.float32),
        object_state=np.stack(object_state).astype(np.float32),
        events=events,
        predicted_reward=None if np.isnan(predicted_array).all() else np.nan_to_num(predicted_array),
        phase=phase,
        info={
            "interventions": int(info["interventions"]) - interventions_before,
            "interventions_total": int(info["interventions"]),
            "reset_target": np.asarray(info["reset_target"]).tolist(),
            "reset_seed": seed,
            # How far the reset left the end effector from the start it aimed at: more than a few centimetres
            # means the arm could not get to the prior's part (docs/science.md §21).
            "reset_miss": float(np.linalg.norm(proprio[0][:3] - np.asarray(info["reset_target"]))),
            # What the simulator says happened to the target (instrumentation, never seen by a method).
            "contact_steps": contact_steps,
            "grasp_hold": longest_hold,  # steps commanded shut in contact: fingers pressed onto the part count too
            "grasp_pinch": longest_pinch,  # the same with the fingers stopped apart by something: a grasp
            "target_motion": motions[env.target],
            # Every object's, and which of the others moved: an explorer drawn to another object's change
            # (the pan beside the knife, docs/science.md §22-23) shows here, not in the target's figures.
            "object_motion": motions,
            "others_moved": sorted(label for label, motion in motions.items()
                                   if label != env.target and layout.moved(label, motion)),
        },
    )
    return trajectory, RolloutTimings(act=act_seconds, env=env_seconds, label=label_seconds)


class RandomActor:
    """Uniform random actions from a per-trajectory generator, so a seed fixes every action."""

    def __init__(self, action_dim: int, rng: np.random.Generator, check_stop: Callable[[], None]) -> None:
        self.action_dim = action_dim
        self.rng = rng
        self.check_stop = check_stop

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        return None

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        self.check_stop()
        return self.rng.uniform(-1.0, 1.0, size=self.action_dim).astype(np.float32), None

    def metrics(self) -> dict[str, float]:
        return {}
