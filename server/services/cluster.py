"""Ray: joining a cluster (or starting a local one), each task's resource request and the worker environment.

Ray is imported where it is used: the lab runs without it (the worker threads are the default), and
importing it costs a second and a few hundred megabytes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# What a Ray worker needs beyond the driver's code: offscreen MuJoCo, and one torch thread per task or
# actor (two intra-op threads per process on shared cores were measured about 25x slower; core.runtime).
WORKER_ENVIRONMENT = {"MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl", "ALAN_TORCH_THREADS": "1"}
# Passed on from the driver where it is set: MKL_CBWR=AUTO,STRICT makes MKL's products independent of memory
# alignment, which bitwise-equal runs across processes need on some CPUs (docs/scale.md). MKL reads it when
# torch loads, so it has to be in the environment that starts each process.
FORWARDED = ("MKL_CBWR",)


def worker_environment() -> dict[str, str]:
    """``WORKER_ENVIRONMENT`` and whichever of ``FORWARDED`` this process has."""
    from server.settings import inherited

    return {**WORKER_ENVIRONMENT, **inherited(FORWARDED)}


@dataclass(frozen=True)
class RayCluster:
    """Where Ray work goes and how much each piece asks for.

    ``address`` names an existing cluster (``ray://…`` or ``HOST:PORT`` of ``ray start --head``, or
    ``auto``); without one a local cluster of ``local_cpus`` CPUs (all of them when None) is started and
    stopped with the work. ``cpus`` and ``gpus`` are each task's or actor's request: ``gpus`` None asks
    for one GPU where the cluster has any and none otherwise. ``max_in_flight`` bounds the tasks
    submitted and not yet finished (None: as many as the cluster can run at once). ``max_retries`` is how
    often Ray reruns a task whose worker died. ``temp_dir`` is the local cluster's session directory
    (Ray's default is under /tmp; tests keep it under their tmp_path).
    """

    address: str | None = None
    local_cpus: int | None = None
    cpus: float = 1.0
    gpus: float | None = None
    max_in_flight: int | None = None
    max_retries: int = 3
    temp_dir: Path | None = None
    object_store_bytes: int | None = None
    environment: dict[str, str] = field(default_factory=worker_environment)

    def __post_init__(self) -> None:
        assert self.cpus > 0, f"cpus per task must be positive, got {self.cpus}"
        assert self.gpus is None or self.gpus >= 0, f"gpus per task must not be negative, got {self.gpus}"
        assert self.max_in_flight is None or self.max_in_flight >= 1, (
            f"max_in_flight must be at least 1, got {self.max_in_flight}")
        assert self.max_retries >= 0, f"max_retries must not be negative, got {self.max_retries}"


@contextmanager
def connected(cluster: RayCluster) -> Iterator[None]:
    """Ray initialised for ``cluster`` for the block: joins ``cluster.address`` or starts a local cluster, and
    shuts down what it started. A process already connected (a test's cluster, a notebook) is used as is."""
    import ray

    if ray.is_initialized():
        yield
        return
    options: dict[str, Any] = {"runtime_env": {"env_vars": dict(cluster.environment)}, "log_to_driver": False}
    if cluster.address is not None:
        ray.init(address=cluster.address, **options)
    else:
        ray.init(num_cpus=cluster.local_cpus, include_dashboard=False, object_store_memory=cluster.object_store_bytes,
                 _temp_dir=None if cluster.temp_dir is None else str(cluster.temp_dir), **options)
    try:
        yield
    finally:
        ray.shutdown()


def request(cluster: RayCluster) -> dict[str, float]:
    """One task's or actor's resources (``.options(**request(cluster))``): its CPUs, and a GPU where the
    cluster has GPUs unless ``cluster.gpus`` says otherwise. Needs Ray initialised."""
    import ray

    gpus = cluster.gpus
    if gpus is None:
        gpus = 1.0 if ray.cluster_resources().get("GPU", 0.0) > 0 else 0.0
    return {"num_cpus": cluster.cpus, "num_gpus": gpus}


def capacity(cluster: RayCluster) -> int:
    """How many tasks of ``request(cluster)`` the cluster runs at once (at least one): the in-flight bound
    when ``cluster.max_in_flight`` gives none."""
    import ray

    if cluster.max_in_flight is not None:
        return cluster.max_in_flight
    resources, asked = ray.cluster_resources(), request(cluster)
    fits = int(resources.get("CPU", 0.0) // asked["num_cpus"])
    if asked["num_gpus"] > 0:
        fits = min(fits, int(resources.get("GPU", 0.0) // asked["num_gpus"]))
    return max(1, fits)
