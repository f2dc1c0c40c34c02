"""Suite-wide fixtures: offscreen rendering, one thread for torch, a scratch data directory, a tiny segmenter,
and the database URLs that the store's tests run against (SQLite, and a PostgreSQL server the session starts)."""

from __future__ import annotations

import os
import uuid

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
os.environ.setdefault("ALAN_TORCH_THREADS", "1")
# MKL's products independent of memory alignment (read when torch loads, so before any import of it): the tests
# that compare a run made in a Ray worker with the same run made here need it on some CPUs (docs/scale.md).
os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")


@pytest.fixture(scope="session", autouse=True)
def isolated_data_dir(tmp_path_factory):
    """A command run in-process that names no data directory (the CLI reads ``ALAN_DATA`` through the
    settings) writes under a temporary one, never into ./data."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ALAN_DATA", str(tmp_path_factory.mktemp("alan-data")))
        patch.delenv("ALAN_DB_URL", raising=False)
        yield


# ALAN_TEST_POSTGRES=0 turns the PostgreSQL half of the store's tests off, with a reason shown as a skip. Without
# it, a machine with no PostgreSQL server programs fails those tests: CI installs them (.ci/run).
POSTGRES_OFF = os.environ.get("ALAN_TEST_POSTGRES", "1").strip().lower() in ("0", "false", "off", "no")
DATABASES = ("sqlite", "postgresql")


@pytest.fixture(scope="session")
def postgres_server(tmp_path_factory):
    """A throwaway PostgreSQL server for the whole session (benchmarks.postgres), stopped at the session's end.
    Its data lives in a private directory of its own (the server's user cannot reach pytest's temporary
    directories), removed after the stop; its log is kept in the session's temporary directory."""
    import shutil

    from benchmarks.postgres import PostgresMissing, PostgresServer, private_directory

    if POSTGRES_OFF:
        pytest.skip("ALAN_TEST_POSTGRES=0: the tests against PostgreSQL are turned off")
    directory = private_directory("alan-test-postgres-")
    server = PostgresServer(directory)
    try:
        server.start()
    except BaseException as error:
        shutil.rmtree(directory, ignore_errors=True)
        if isinstance(error, PostgresMissing):
            pytest.fail(f"{error}. The store's tests run against PostgreSQL too; set ALAN_TEST_POSTGRES=0 to "
                        "turn them off on purpose.", pytrace=False)
        raise
    try:
        yield server
    finally:
        try:
            server.stop()
        finally:
            (tmp_path_factory.mktemp("postgres") / "postgres.log").write_text(server.log())
            shutil.rmtree(directory, ignore_errors=True)


@pytest.fixture(params=DATABASES)
def db_url(request, tmp_path):
    """The URL of a fresh, empty database of this test's own: a SQLite file under ``tmp_path``, or a database
    created on the session's PostgreSQL server (dropped after the test). Tests that hold for one backend
    only narrow it: ``@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)``."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'alan.db'}"
        return
    assert request.param == "postgresql", request.param
    from benchmarks.postgres import create_database, drop_database

    server = request.getfixturevalue("postgres_server")
    url = create_database(server.url, f"test_{uuid.uuid4().hex[:16]}")
    yield url
    drop_database(url)


@pytest.fixture(scope="session")
def segmenter_checkpoint(tmp_path_factory):
    """A robot segmenter m_phi trained once per session, briefly, on kitchen1's ground-truth robot masks at
    the smoke preset's image size: enough for f_c to run as it does in the lab. Suites that check the loop,
    the server or the UI (not the segmenter's accuracy) copy it into their data directory with
    ``install_segmenter`` so nothing trains the full one."""
    import numpy as np
    import torch

    from core.change.segmenter import SegmenterConfig, save_segmenter
    from core.change.training import TrainConfig, train_segmenter
    from core.explore import resolve
    from core.kitchen import AlanKitchenEnv

    torch.set_num_threads(1)
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=resolve("smoke").env.image_size)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    frames, masks = [], []
    for index in range(12):
        env.randomize_arm(rng, near_objects=index % 2 == 0)
        frames.append(env.render_camera(env.policy_camera)["rgb"])
        masks.append(env.robot_mask())
    env.close()
    config = TrainConfig(epochs=4, batch_size=4, network=SegmenterConfig(resolution=32, channels=(8, 16, 16)))
    model, _ = train_segmenter(np.stack(frames), np.stack(masks), config)
    path = tmp_path_factory.mktemp("segmenter") / "segmenter.pt"
    save_segmenter(model, path, {"purpose": "tests (a tiny m_phi so runs start at once)"})
    return path


@pytest.fixture(scope="session")
def install_segmenter(segmenter_checkpoint):
    """``install_segmenter(data_dir)`` puts the session's tiny segmenter where the lab looks for one."""
    import shutil

    from core.change.checkpoints import model_path

    def install(data_dir):
        target = model_path(data_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(segmenter_checkpoint, target)
        return target

    return install


def _tiny_goal_segmenter(env, data_dir) -> None:
    """Train a tiny m_phi on a few rendered frames (ground-truth robot masks) and put it where the lab
    looks, so neither the loop nor reaching trains the full one."""
    import numpy as np

    from core.change.checkpoints import model_path
    from core.change.segmenter import SegmenterConfig, save_segmenter
    from core.change.training import TrainConfig, train_segmenter

    rng = np.random.default_rng(0)
    frames, masks = [], []
    env.reset(seed=0)
    for _ in range(12):
        env.randomize_arm(rng, near_objects=bool(rng.integers(2)))
        frames.append(env.render_camera(env.policy_camera, size=32)["rgb"])
        masks.append(env.robot_mask(size=32))
    config = TrainConfig(network=SegmenterConfig(resolution=32, channels=(8, 16, 16)), epochs=2,
                         batch_size=6)
    model, _ = train_segmenter(np.stack(frames), np.stack(masks), config)
    save_segmenter(model, model_path(data_dir), {"command": "tests/core/goals"})


@pytest.fixture(scope="session")
def explored_run(tmp_path_factory):
    """A finished smoke-preset ``alan`` run on the cabinet in a data directory of its own, explored once for
    the goal-reaching tests of core, the services and the CLI: (data directory, run id, the kitchen it ran in)."""
    from core.explore import explore_config, run_exploration
    from core.kitchen import AlanKitchenEnv
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    data_dir = tmp_path_factory.mktemp("explored")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("ALAN_TORCH_THREADS", "1")
        config = explore_config("smoke", "kitchen1", "cabinet", "alan", seed=0)
        env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=config.env.image_size,
                             episode_length=config.env.episode_length, reset_mode=config.env.reset_mode)
        _tiny_goal_segmenter(env, data_dir)
        engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
        upgrade(engine)
        with session_factory(engine)() as session:
            run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke",
                                     config=config.to_dict()).id
        run_exploration(config, TrajectoryStore(engine), run_id, data_dir=data_dir, env=env)
        engine.dispose()
    yield data_dir, run_id, env
    env.close()


@pytest.fixture(scope="module")
def explored(explored_run, tmp_path_factory):
    """The explored run, in a copy of its data directory for one test module (whose goals and trials
    stay its own): (engine, store, run id, env, data directory)."""
    import shutil

    from storage.db import make_engine
    from storage.store import TrajectoryStore

    source, run_id, env = explored_run
    data_dir = tmp_path_factory.mktemp("explored-copy")
    shutil.copytree(source, data_dir, dirs_exist_ok=True)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    yield engine, TrajectoryStore(engine), run_id, env, data_dir
    engine.dispose()
