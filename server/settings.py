"""The lab's typed settings: the one module that reads the environment; everything else gets them as arguments.

Two documented exceptions read the environment elsewhere: ``core.runtime`` reads ``ALAN_DEVICE`` and
``ALAN_TORCH_THREADS`` (the torch device and thread count, which core's own entry points honour too), and
the ``alan`` entry point (``server.cli.main``) sets defaults for ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM``
before anything imports MuJoCo.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path


def _int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return int(raw)
    except ValueError as error:
        raise ValueError(f"{name} must be an integer, got {raw!r}") from error


def _float(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return float(raw)
    except ValueError as error:
        raise ValueError(f"{name} must be a number, got {raw!r}") from error


@dataclass(frozen=True)
class Settings:
    """Everything the app, the job manager and the CLI need to know about where and how to run.

    ``from_env`` reads ``ALAN_DATA`` (default ``./data``), ``ALAN_DB_URL`` (default SQLite in the data
    directory; ``postgresql+psycopg://user:password@host/alan`` for a PostgreSQL server, docs/scale.md),
    ``ALAN_HOST``, ``ALAN_PORT``, ``ALAN_VISER_PORT``, ``ALAN_WORKERS``,
    ``ALAN_CORS_ORIGINS`` (comma separated; empty means CORS off), ``ALAN_VISER`` (``0`` disables
    the Viser view, e.g. in tests), ``ALAN_SESSION_KEY`` (the session cookies' signing key; generated
    per data directory otherwise) and ``ALAN_AUTH_CACHE_SECONDS`` (how long an authenticated operator
    is trusted without asking the database: a revoked token works at most that much longer). ``mujoco_gl`` records ``MUJOCO_GL`` (the rendering backend) for
    ``alan bench``'s machine description. ``ALAN_RAY_ADDRESS`` names the Ray cluster (``HOST:PORT`` of
    ``ray start --head``, or ``auto``) that a reproduction or fleet job may ask for; without it jobs run on
    the lab's own worker threads only. ``ALAN_JOB_PROCESSES`` (``0`` turns it off) runs each exploration job's
    loop in a process of its own, supervised from its worker thread (``server.services.explore_process``): a
    crash in the simulator ends the job, not the lab, and the server does not load torch and MuJoCo.
    """

    data_dir: Path
    db_url: str | None = None
    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int = 8080
    viser_enabled: bool = True
    workers: int = 2
    cors_origins: tuple[str, ...] = ()
    max_upload_bytes: int = 8 * 1024 * 1024
    max_upload_pixels: int = 4096 * 4096
    policy_image_size: int = 128
    heartbeat_seconds: float = 5.0
    keepalive_seconds: float = 15.0
    shutdown_timeout_seconds: float = 60.0
    mujoco_gl: str = ""
    auth_cache_seconds: float = 5.0
    session_key: str | None = field(default=None, repr=False)
    session_lifetime_seconds: int = 12 * 3600
    auth_failure_limit: int = 10
    auth_failure_window_seconds: float = 60.0
    ray_address: str | None = None
    wal_checkpoint_seconds: float = 1.0
    job_processes: bool = True
    telemetry: bool = False

    def __post_init__(self) -> None:
        assert self.workers >= 1, f"workers must be >= 1, got {self.workers}"
        assert 0 < self.session_lifetime_seconds <= 12 * 3600, self.session_lifetime_seconds
        assert self.wal_checkpoint_seconds >= 0, self.wal_checkpoint_seconds
        assert self.auth_cache_seconds >= 0 and self.auth_failure_limit >= 1, (self.auth_cache_seconds,
                                                                               self.auth_failure_limit)
        assert self.max_upload_bytes > 0 and self.max_upload_pixels > 0, (self.max_upload_bytes, self.max_upload_pixels)

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        origins = tuple(o.strip() for o in os.environ.get("ALAN_CORS_ORIGINS", "").split(",") if o.strip())
        settings = cls(
            data_dir=Path(os.environ.get("ALAN_DATA", "data")).resolve(),
            db_url=os.environ.get("ALAN_DB_URL") or None,
            host=os.environ.get("ALAN_HOST", "127.0.0.1"),
            port=_int("ALAN_PORT", 8000),
            viser_port=_int("ALAN_VISER_PORT", 8080),
            viser_enabled=os.environ.get("ALAN_VISER", "1") not in ("0", "false", "off"),
            workers=_int("ALAN_WORKERS", 2),
            cors_origins=origins,
            mujoco_gl=os.environ.get("MUJOCO_GL", ""),
            session_key=os.environ.get("ALAN_SESSION_KEY") or None,
            auth_cache_seconds=_float("ALAN_AUTH_CACHE_SECONDS", 5.0),
            ray_address=os.environ.get("ALAN_RAY_ADDRESS") or None,
            wal_checkpoint_seconds=_float("ALAN_WAL_CHECKPOINT_SECONDS", 1.0),
            job_processes=os.environ.get("ALAN_JOB_PROCESSES", "1") not in ("0", "false", "off"),
            telemetry=os.environ.get("ALAN_TELEMETRY", "0") not in ("0", "false", "off", ""),
        )
        return replace(settings, **overrides) if overrides else settings

    @property
    def database_url(self) -> str:
        """``db_url`` when given (``ALAN_DB_URL``), else the SQLite file ``alan.db`` in the data directory."""
        return self.db_url or f"sqlite:///{self.data_dir / 'alan.db'}"

    @property
    def token_path(self) -> Path:
        """Where the first operator's token is written on first start."""
        return self.data_dir / "operator-token"

    @property
    def session_key_path(self) -> Path:
        """Where the session cookies' signing key is kept when ``ALAN_SESSION_KEY`` does not give one."""
        return self.data_dir / "session-key"


def child_environment(data_dir: Path, **variables: str) -> dict[str, str]:
    """The environment for a child ``alan`` process (a live server in the tests and the bench): this
    process's own, with the child's data directory, its database under it (``ALAN_DB_URL`` dropped) and
    ``variables`` on top."""
    environment = {name: value for name, value in os.environ.items() if name != "ALAN_DB_URL"}
    return {**environment, "ALAN_DATA": str(data_dir), **variables}


def inherited(names: tuple[str, ...]) -> dict[str, str]:
    """Those of ``names`` that this process's environment sets, as it sets them: what a child process (a Ray
    worker) must start with to behave as this one does (``MKL_CBWR``: ``server.services.cluster``)."""
    return {name: os.environ[name] for name in names if name in os.environ}
