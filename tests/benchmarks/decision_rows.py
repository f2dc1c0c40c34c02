"""Per-run rows of a development decision (``benchmarks.warm_start_decision``, ``benchmarks.replay_decision``),
as their ``store_rows`` give them, for the rule tests."""

from __future__ import annotations

from typing import Any

FIGURES = {"touched": 50, "pinched": 10, "moved": 40, "translation_mean": "0.5", "saturated": "0.3", "lag1": "0.2",
           "ratio": "1.5", "pearson": "0.3", "run": 1, "name": ""}


def run_row(target: str, arm: str, seed: int, **values: Any) -> dict[str, Any]:
    """One finished alan run's row with no success and fixed grasp and command figures, ``values`` overriding any
    of them (``status``, ``explored`` and ``successes`` among them)."""
    return {"target": target, "arm": arm, "seed": seed, "method": "alan", "status": "finished", "successes": 0,
            **FIGURES, **values}


def grid(arm: str, targets: tuple[str, ...], seeds: tuple[int, ...], explored: int,
         **changes: dict[str, Any]) -> list[dict[str, Any]]:
    """``current`` and ``arm`` on every target and seed, finished, ``arm`` succeeding twice a seed and ``current``
    once unless ``changes`` say otherwise (``changes["fridge_recent_10"] = {"successes": 0}``)."""
    return [run_row(target, name, seed, **{"explored": explored, "successes": 2 if name == arm else 1,
                                            **changes.get(f"{target}_{name}_{seed}", {})})
            for target in targets for name in ("current", arm) for seed in seeds]
