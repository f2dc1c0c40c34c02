"""Self-check of a setting: Gymnasium's env checker, the scripted expert's success rate, the reset error."""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import cast

import numpy as np

from core.kitchen.env import AlanKitchenEnv
from core.kitchen.experts import expert_policy


@dataclass(frozen=True)
class SettingReport:
    """What ``alan kitchen check`` reports for one (kitchen, target)."""

    kitchen: str
    target: str
    check_env_passed: bool
    check_env_messages: list[str]
    expert_success_rate: float
    expert_mean_steps: float | None  # steps to the first success, over the successful seeds
    prior_error_m: float  # point-cloud centre of the detected mask vs the part's true centre
    reset_reach_error_m: float  # end effector after the reset IK vs the reset target, mean over seeds
    reset_target_distance_m: float  # reset target vs the part's true centre (the configured stand-off)

    def to_dict(self) -> dict:
        return asdict(self)


def run_env_checker(env: AlanKitchenEnv) -> tuple[bool, list[str]]:
    """gymnasium.utils.env_checker.check_env; passed means no error and no warning from the check.

    A ResourceWarning is not the check's: the garbage collector emits it when it finalises some unclosed object
    (a database connection another part of the process dropped, say) at whatever moment it runs, so it says
    nothing about the env under check. Garbage pending from before is collected first; a ResourceWarning that
    still lands during the check is left out of the report, never turned into a failure of the env.
    """
    import gc

    from gymnasium.utils.env_checker import check_env

    gc.collect()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            check_env(env)
        except Exception as error:  # noqa: BLE001 - the checker raises many kinds; the report keeps the message
            return False, [f"{type(error).__name__}: {error}"]
    messages = [str(warning.message) for warning in caught if not issubclass(warning.category, ResourceWarning)]
    return not messages, messages


def run_expert(env: AlanKitchenEnv, seed: int) -> int | None:
    """Run the scripted expert for one episode; the step of first success, or None."""
    observation, info = env.reset(seed=seed)
    policy = expert_policy(env)
    for _ in range(env.episode_length):
        observation, _, _, truncated, info = env.step(policy(observation, info))
        if info["events"]["success"]:
            return int(info["events"]["step"])
        if truncated:
            break
    return None


def check_setting(kitchen: str, target: str, seeds: int = 10, image_size: int = 64,
                  progress=None) -> SettingReport:
    """Check one setting; ``progress`` (optional) is called with a short string after each part."""
    import gymnasium as gym

    from core.kitchen import ENV_ID

    # Made through the registry so the env carries its spec: the checker re-makes it in each render mode.
    env = cast(AlanKitchenEnv, gym.make(ENV_ID, kitchen=kitchen, target=target, image_size=image_size).unwrapped)
    passed, messages = run_env_checker(env)
    if progress:
        progress(f"{kitchen}/{target}: check_env {'passed' if passed else 'FAILED'}")
    steps, reach_errors = [], []
    for seed in range(seeds):
        env.reset(seed=seed)
        reach_errors.append(float(np.linalg.norm(env.ee_position() - env.reset_target)))
        steps.append(run_expert(env, seed))
        if progress:
            progress(f"{kitchen}/{target}: expert seed {seed}: {'success' if steps[-1] else 'failure'}")
    successes = [step for step in steps if step is not None]
    env.reset(seed=0)  # a fresh kitchen: the part where the prior was measured
    prior = env.prior_target
    assert prior is not None, "reset computes the prior target"
    truth = env.part_position(target)
    env.close()
    return SettingReport(
        kitchen=kitchen,
        target=target,
        check_env_passed=passed,
        check_env_messages=messages,
        expert_success_rate=len(successes) / max(seeds, 1),
        expert_mean_steps=float(np.mean(successes)) if successes else None,
        prior_error_m=round(float(np.linalg.norm(prior.centre - truth)), 4),
        reset_reach_error_m=round(float(np.mean(reach_errors)), 4) if reach_errors else 0.0,
        reset_target_distance_m=round(float(np.linalg.norm(prior.centre + prior.standoff - truth)), 4),
    )
