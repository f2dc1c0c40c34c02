"""``alan bench``: every named figure measured in one process, one after the other, with the machine recorded."""

from __future__ import annotations

import os
import platform
import resource
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import sqlalchemy as sa

from benchmarks.api import ApiBench
from benchmarks.exploration import PaperRunBench, TrajectoryBench
from core.models.config import EnsembleConfig, WorldModelConfig
from core.planning.cem import CEMConfig
from server.settings import Settings

Progress = Callable[[str], None]


@dataclass(frozen=True)
class BenchSizes:
    """How much of each measurement to run. The defaults are the full bench; ``QUICK`` cuts repeats and
    counts, never the sizes the figures are defined at (128² frames, the paper preset's world model and
    batch, CEM at 512 x 10 x 4 with 5 members, the small preset's trajectory, 50 API clients).

    ``world_model=None`` means the paper preset's model; ``wm_batch`` / ``wm_length`` likewise default
    to the paper preset's batch. Tests inject tiny values for every field to check the schema in seconds.
    """

    env_steps: int = 50
    image_size: int = 128
    change_steps: int = 20
    change_repeats: int = 5
    world_model: WorldModelConfig | None = None
    wm_batch: int | None = None
    wm_length: int | None = None
    wm_repeats: int = 5
    cem: CEMConfig = field(default_factory=lambda: CEMConfig(candidates=512, horizon=10, iterations=4))
    ensemble: EnsembleConfig = field(default_factory=lambda: EnsembleConfig(members=5))
    cem_repeats: int = 5
    trajectory: TrajectoryBench = field(default_factory=TrajectoryBench)
    paper_run: PaperRunBench = field(default_factory=PaperRunBench)
    store_appends: int = 10
    list_count: int = 10_000
    commit_labels: int = 3000
    export_trajectories: int = 150
    api: ApiBench = field(default_factory=ApiBench)


FULL = BenchSizes()
QUICK = replace(
    FULL,
    env_steps=3,
    change_repeats=1,
    wm_repeats=1,
    cem_repeats=1,
    trajectory=TrajectoryBench(random_trajectories=2, pretrain_updates=4, explore_trajectories=2),
    paper_run=PaperRunBench(random_trajectories=1, pretrain_updates=3, explore_trajectories=2),
    store_appends=3,
    commit_labels=1000,
    export_trajectories=20,
    api=ApiBench(requests_per_client=4, trajectories=50, open_seconds=5.0, repeats=1),
)


def machine(mujoco_gl: str) -> dict[str, Any]:
    """What the figures were measured on: cores, torch threads and device, versions, load, and the
    rendering backend ``mujoco_gl`` (the settings' ``MUJOCO_GL``)."""
    import mujoco
    import torch

    from core.runtime import select_device

    model = platform.processor()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines()
                 if line.startswith("model name")]
        model = names[0] if names else model
    return {
        "cores": os.cpu_count(),
        "cpu": model,
        "torch_threads": torch.get_num_threads(),
        "device": str(select_device()),
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "mujoco_gl": mujoco_gl,
        "load_average": [round(value, 2) for value in os.getloadavg()],
    }


def _paper_world_model(sizes: BenchSizes) -> tuple[WorldModelConfig, int, int]:
    from core.explore import resolve

    paper = resolve("paper")
    return (sizes.world_model or paper.world_model, sizes.wm_batch or paper.schedule.batch_size,
            sizes.wm_length or paper.schedule.batch_length)


def run_bench(settings: Settings, sizes: BenchSizes = FULL, work_dir: Path | None = None,
              progress: Progress | None = None, db_url: str | None = None) -> dict[str, Any]:
    """Every figure of ``alan bench`` as one flat dict (plus ``machine``, ``sizes``, ``seconds``, ``errors``).

    Peers are measured back to back in the same process: the lab's kitchen next to FrankaKitchen-v1's
    MJCF, the world-model update next to CEM. ``settings`` name the lab whose segmenter f_c and the
    trajectory use (its data directory) and the rendering backend. ``work_dir`` holds the scratch databases (a temporary
    directory by default, removed afterwards). ``db_url`` names a PostgreSQL server for the store's and the API's
    figures (scratch databases are made and dropped there; ``database`` records which backend gave them); the
    other steps keep their SQLite files. A measurement that raises is recorded in ``errors`` (step
    name -> the exception) and the bench goes on with the next one.
    """
    import torch

    from benchmarks.api import measure_api_labels
    from benchmarks.change import measure_change
    from benchmarks.exploration import measure_paper_run, measure_trajectory
    from benchmarks.export import measure_export
    from benchmarks.kitchen import measure_env_rates
    from benchmarks.models import measure_cem, measure_world_model
    from benchmarks.storage import kitchen_frames, measure_commit_stalls, measure_storage
    from core.planning import can_compile
    from core.runtime import configure_threads, select_device

    say = progress or (lambda message: None)
    configure_threads()
    started = time.perf_counter()
    figures: dict[str, Any] = {"machine": machine(settings.mujoco_gl),
                               "database": "sqlite" if db_url is None else sa.make_url(db_url).get_backend_name()}
    errors: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="alan-bench-", dir=work_dir) as scratch:
        scratch_dir = Path(scratch)

        def step(name: str, measure: Callable[[], dict[str, Any]]) -> None:
            say(f"{name} ...")
            began = time.perf_counter()
            try:
                figures.update(measure())
            except Exception as error:  # one failed measurement must not cost the others' figures
                errors[name] = f"{type(error).__name__}: {error}"
                say(f"{name}: FAILED after {time.perf_counter() - began:.1f} s: {errors[name]}")
                return
            say(f"{name}: {time.perf_counter() - began:.1f} s")

        cached: dict[str, Any] = {}

        def frames() -> Any:
            # Real kitchen frames for f_c and the store, rendered once.
            if "frames" not in cached:
                cached["frames"] = kitchen_frames(steps=sizes.change_steps, image_size=sizes.image_size)
            return cached["frames"]

        def kitchen() -> dict[str, Any]:
            rates = measure_env_rates(steps=sizes.env_steps)
            env_hz = rates["kitchen/alan_kitchen1/steps_per_s"]
            stock_hz = rates["kitchen/stock_frankakitchen/steps_per_s"]
            return {"env_hz": env_hz, "env_hz_kitchen2": rates["kitchen/alan_kitchen2/steps_per_s"],
                    "franka_kitchen_v1_hz": stock_hz, "env_hz_ratio": env_hz / stock_hz, **rates}

        step("kitchen rates (AlanKitchenEnv vs FrankaKitchen-v1 MJCF)", kitchen)
        step("change metric f_c", lambda: measure_change(frames(), settings.data_dir, sizes.change_repeats))
        config, batch, length = _paper_world_model(sizes)
        device = str(select_device())

        def world_model() -> dict[str, Any]:
            update = measure_world_model(config, batch=batch, length=length, repeats=sizes.wm_repeats, device=device,
                                         image_size=sizes.image_size)
            planning = measure_cem(config, cem=sizes.cem, ensemble=sizes.ensemble, repeats=sizes.cem_repeats,
                                   device=device)
            # The planner's target is stated for the whole machine (two cores here): also measure CEM with
            # one torch thread per core, then go back to the configured count.
            threads, cores = torch.get_num_threads(), os.cpu_count() or 1
            # CEMConfig.compile's figure too (torch.compile fuses the rollout's elementwise work; the first plan
            # compiles, and is reported apart).
            if device == "cpu" and cores > threads:
                torch.set_num_threads(cores)
                try:
                    all_cores = measure_cem(config, cem=sizes.cem, ensemble=sizes.ensemble, repeats=sizes.cem_repeats)
                    compiled = (measure_cem(config, cem=replace(sizes.cem, compile=True), ensemble=sizes.ensemble,
                                            repeats=sizes.cem_repeats) if can_compile() else None)
                finally:
                    torch.set_num_threads(threads)
                planning["cem_ms_per_action_all_cores"] = all_cores["cem_ms_per_action"]
                if compiled is not None:  # else no C++ compiler here: the figures are absent
                    planning["cem_compiled_ms_per_action_all_cores"] = compiled["cem_ms_per_action"]
                    planning["cem_compile_s"] = compiled["cem_first_plan_s"]
            planning["cem_threads"] = float(threads)
            return {**update, "wm_batch": float(batch), "wm_length": float(length), "wm_config": asdict(config),
                    **planning}

        step("world-model update and CEM", world_model)
        step("one explored trajectory with concurrent training",
             lambda: measure_trajectory(sizes.trajectory, scratch_dir / "explore", settings.data_dir))
        step("a paper run, shortened and extrapolated",
             lambda: measure_paper_run(sizes.paper_run, scratch_dir / "paper-run", settings.data_dir))
        step("store", lambda: measure_storage(scratch_dir / "store", frames=frames(), list_count=sizes.list_count,
                                              appends=sizes.store_appends, db_url=db_url))
        if db_url is None:
            step("label commits beside trajectory appends (WAL checkpoints)",
                 lambda: measure_commit_stalls(scratch_dir / "commits", frames(), sizes.commit_labels))
        step("LeRobot export (images, video)",
             lambda: measure_export(scratch_dir / "export", frames(), sizes.export_trajectories))
        step("API label latency against alan serve",
             lambda: measure_api_labels(sizes.api, scratch_dir / "api", db_url=db_url))
    figures["errors"] = errors
    figures["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    figures["machine"]["load_average_end"] = [round(value, 2) for value in os.getloadavg()]
    figures["sizes"] = asdict(sizes)
    figures["seconds"] = time.perf_counter() - started
    return figures
