"""A sampling fleet on Ray: each robot (``core.explore.fleet.Robot``) a Ray actor that stores what it collects in the
store at the run's URL, the weights broadcast through Ray's object store (``ray.put`` once per version, read by
each robot only when its version is behind).

The trainer stays in the calling process (``core.explore.fleet.run_fleet``); the robots need the data
directory (the segmenter) and the database, as the grid's tasks do (``server.services.ray_grid``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from server.services.cluster import RayCluster

if TYPE_CHECKING:
    from core.explore import ExploreConfig

# A robot keeps no replay: what it stores is read back by the trainer, not by it.
ROBOT_CACHE_BYTES = 0


@dataclass(frozen=True)
class Fleet:
    """``robots`` sampler actors on ``cluster``."""

    cluster: RayCluster
    robots: int

    def __post_init__(self) -> None:
        assert self.robots >= 1, f"a fleet has at least one robot, got {self.robots}"


class RobotActor:
    """The body of a robot's Ray actor: a ``Robot`` and a store connection of its own."""

    def __init__(self, database_url: str, data_dir: str, run_id: int, config: dict[str, Any], robot: int) -> None:
        import os

        from core.explore import ExploreConfig
        from core.explore.fleet import Robot
        from storage.db import make_engine
        from storage.store import TrajectoryStore

        self.pid = os.getpid()
        self.engine = make_engine(database_url)
        self.store = TrajectoryStore(self.engine, cache_bytes=ROBOT_CACHE_BYTES)
        self.run_id = run_id
        # One torch thread per actor: several share a node's cores (two threads each were measured ~25x slower).
        self.robot = Robot(ExploreConfig.from_dict(config), Path(data_dir), robot, threads=1)

    def collect(self, index: int, weights: list[Any], version: int) -> dict[str, Any]:
        """Collect and store trajectory ``index``; ``weights`` holds the object reference of ``version``'s
        weights, inside a list so that Ray hands it over unread and it is fetched only when needed."""
        import ray

        if self.robot.version != version:
            self.robot.load(ray.get(weights[0]), version)
        trajectory, metrics = self.robot.collect(index)
        self.store.append(self.run_id, index, trajectory)
        return {"index": index, "phase": trajectory.phase, "success": trajectory.success,
                "weights_version": version, "metrics": metrics, "pid": self.pid}

    def close(self) -> None:
        self.robot.close()
        self.engine.dispose()


class RayRobots:
    """``core.explore.fleet.RobotPool`` over Ray actors, one per robot (Ray initialised by the caller). Each asks
    for ``cluster.cpus`` CPUs and, only when ``cluster.gpus`` says so, GPUs: the robots plan with small networks,
    and the trainer (in the calling process) is the one that wants a GPU."""

    def __init__(self, fleet: Fleet, database_url: str, data_dir: Path, run_id: int, config: ExploreConfig) -> None:
        import ray

        actor = ray.remote(num_cpus=fleet.cluster.cpus, num_gpus=fleet.cluster.gpus or 0.0)(RobotActor)
        self.size = fleet.robots
        self.actors: list[Any] = [actor.options(name=f"robot {robot} of run {run_id}").remote(
            database_url, str(data_dir), run_id, config.to_dict(), robot) for robot in range(fleet.robots)]
        self.pending: dict[Any, int] = {}

    def share(self, weights: Any) -> Any:
        import ray

        return ray.put(weights)

    def submit(self, robot: int, index: int, weights: Any, version: int) -> None:
        self.pending[self.actors[robot].collect.remote(index, [weights], version)] = robot

    def finished(self, timeout: float) -> list[tuple[int, dict[str, Any]]]:
        import ray

        if not self.pending:
            return []
        ready, _ = ray.wait(list(self.pending), num_returns=len(self.pending), timeout=timeout)
        return [(self.pending.pop(reference), ray.get(reference)) for reference in ready]

    def cancel(self) -> None:
        import ray

        for reference in self.pending:
            ray.cancel(reference)
        self.pending.clear()

    def close(self) -> None:
        import ray

        for handle in self.actors:
            try:
                ray.get(handle.close.remote(), timeout=30)
            finally:
                ray.kill(handle)


def explore_fleet(fleet: Fleet, database_url: str, data_dir: Path, run_id: int, config: ExploreConfig, store: Any,
                  **loop: Any) -> dict[str, Any]:
    """``core.explore.fleet.run_fleet`` with ``fleet.robots`` Ray actors on ``fleet.cluster`` (joined, or started
    locally, for the call); ``loop`` is passed on (progress, should_stop, metrics)."""
    from core.explore.fleet import run_fleet
    from server.services.cluster import connected

    with connected(fleet.cluster):
        robots = RayRobots(fleet, database_url, data_dir, run_id, config)
        try:
            return run_fleet(config, store, run_id, robots, data_dir=data_dir, **loop)
        finally:
            robots.close()
