"""Goal capture from the simulator: the scripted expert puts the object in its goal state, the policy
camera renders it, and the object state is recorded for the oracle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.goals.goal import GoalSpec


@dataclass(frozen=True)
class Capture:
    """A captured goal plus how it was made: the simulator snapshot at capture, the expert's step
    count and the oracle's event for the target."""

    goal: GoalSpec
    sim_state: np.ndarray
    steps: int
    event: str | None


def capture_goal(kitchen: str, target: str, image_size: int = 128, seed: int = 0, max_steps: int = 80,
                 settle_steps: int = 5, reset_mode: str = "prior", name: str = "") -> Capture:
    """Run ``core.kitchen.experts.expert_policy`` from a reset until the oracle reports success for
    ``target``, keep going ``settle_steps`` more (a door opens further, a knife rises higher) while the
    success holds, and return the policy camera's frame and the object state at the last step where it held.

    "Holds" is the oracle's verdict on the state of that step against the reset's (``core.kitchen.oracle.judge``),
    not the episode's event, which stays set once reached: the fridge's expert swings the door past 0.35 rad and
    back to 0.21 within a few steps, and a goal captured after the swing back showed a door the oracle calls
    closed (docs/science.md §34). The returned goal always shows the event against the reset's state.

    Raises RuntimeError when the expert does not reach the goal within ``max_steps``.
    """
    from core.kitchen import AlanKitchenEnv
    from core.kitchen.experts import expert_policy
    from core.kitchen.oracle import judge

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=image_size, episode_length=max_steps,
                         reset_mode=reset_mode)
    try:
        observation, info = env.reset(seed=seed)
        start = np.asarray(info["object_state"]).copy()
        policy = expert_policy(env)
        best: tuple[np.ndarray, dict, np.ndarray, int] | None = None
        settled = 0
        for step in range(1, max_steps + 1):
            observation, _, _, truncated, info = env.step(policy(observation, info))
            if judge(target, start, info["object_state"])["success"]:
                best = (observation.copy(), info, env.get_state(), step)
                settled += 1
                if settled > settle_steps:
                    break
            elif best is not None:
                break
            if truncated:
                break
        if best is None:
            raise RuntimeError(f"the {target} expert did not reach the goal in {max_steps} steps (seed {seed})")
        image, info, sim_state, steps = best
        object_state = np.asarray(info["object_state"], dtype=np.float32).copy()
        verdict = judge(target, start, object_state)  # as stored: reaching judges trials against this
        assert verdict["success"], (target, seed, steps, verdict)
        goal = GoalSpec(image=image, kitchen=kitchen, target=target, source="captured", object_state=object_state,
                        name=name or f"{target} (captured)")
        return Capture(goal=goal, sim_state=np.asarray(sim_state).copy(), steps=steps, event=str(verdict["event"]))
    finally:
        env.close()
