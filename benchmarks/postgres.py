"""A throwaway PostgreSQL server in a directory of its own, and scratch databases on a server (tests and benchmarks).

``PostgresServer(directory).start()`` runs ``initdb`` and ``pg_ctl start`` on ``directory``: trust
authentication for the superuser ``postgres``, loopback TCP on a free port, its unix socket in
``directory`` too, and ``fsync=off`` (a test server may lose everything at a power cut; it is thrown away
anyway). ``pg_ctl`` refuses to run as root, so as root both run as the system user ``postgres`` (through
``runuser``) on a directory that user owns. That user must be able to reach the directory for as long as
the server runs, and pytest's own temporary directories are private to their user (0700, and each new
pytest session makes them so again): ``private_directory`` makes one under the system's temporary
directory instead. ``stop`` shuts the server down (``-m fast``).

``scratch_database(url)`` creates a database of its own on the server that ``url`` names (its user needs
CREATEDB) and drops it afterwards: what each test and each benchmark on PostgreSQL writes into.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import sqlalchemy as sa

from benchmarks.live import free_port

SYSTEM_USER = "postgres"
SUPERUSER = "postgres"
# Where Debian's postgresql package puts the server's programs (only psql & co. go on the PATH).
DEBIAN_BIN = Path("/usr/lib/postgresql")


class PostgresMissing(RuntimeError):
    """No PostgreSQL server programs (initdb, pg_ctl) on this machine."""


def find_bin_dir() -> Path:
    """The directory holding ``initdb`` and ``pg_ctl``: from the PATH, else Debian's newest
    ``/usr/lib/postgresql/<version>/bin``. Raises PostgresMissing when there is neither."""
    found = shutil.which("pg_ctl")
    if found is not None and shutil.which("initdb") is not None:
        return Path(found).resolve().parent
    versions = sorted(
        (path for path in DEBIAN_BIN.glob("*/bin") if (path / "pg_ctl").exists() and (path / "initdb").exists()),
        key=lambda path: int(path.parent.name) if path.parent.name.isdigit() else 0,
    )
    if not versions:
        raise PostgresMissing(
            "no PostgreSQL server here: neither initdb and pg_ctl on the PATH nor /usr/lib/postgresql/*/bin "
            "(Debian: apt-get install postgresql)")
    return versions[-1]


class PostgresServer:
    """One throwaway PostgreSQL server whose data, socket and log live under ``directory``."""

    def __init__(self, directory: Path, bin_dir: Path | None = None) -> None:
        self.directory = Path(directory)
        self.bin_dir = bin_dir or find_bin_dir()
        self.port = 0
        self.as_root = os.geteuid() == 0

    @property
    def data_dir(self) -> Path:
        return self.directory / "data"

    @property
    def socket_dir(self) -> Path:
        return self.directory / "socket"

    @property
    def log_path(self) -> Path:
        return self.directory / "postgres.log"

    @property
    def url(self) -> str:
        """The SQLAlchemy URL of its maintenance database ``postgres``."""
        return self.database_url("postgres")

    def database_url(self, name: str) -> str:
        return f"postgresql+psycopg://{SUPERUSER}@127.0.0.1:{self.port}/{name}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def _run(self, *command: str) -> None:
        program = [str(self.bin_dir / command[0]), *command[1:]]
        if self.as_root:
            program = ["runuser", "-u", SYSTEM_USER, "--", *program]
        done = subprocess.run(program, capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(program)} exited {done.returncode}:\n{done.stdout}{done.stderr}\n"
                               f"{self.log()[-3000:]}")

    def _prepare_directories(self) -> None:
        for path in (self.directory, self.socket_dir):
            path.mkdir(parents=True, exist_ok=True)
        if not self.as_root:
            return
        import pwd

        try:
            user = pwd.getpwnam(SYSTEM_USER)
        except KeyError as error:
            raise PostgresMissing(f"running as root, and there is no system user {SYSTEM_USER!r} to run "
                                  "the server as (Debian's postgresql package creates it)") from error
        blocked = [parent for parent in self.directory.resolve().parents if not os.stat(parent).st_mode & 0o001]
        if blocked:
            raise RuntimeError(f"the user {SYSTEM_USER!r} cannot reach {self.directory}: {blocked[0]} has no search "
                               "bit for others (make the server's directory with private_directory())")
        for path in (self.directory, self.socket_dir):
            os.chown(path, user.pw_uid, user.pw_gid)

    def start(self) -> PostgresServer:
        """initdb (the first time) and start; returns once the server accepts connections."""
        began = time.perf_counter()
        self._prepare_directories()
        if not (self.data_dir / "PG_VERSION").exists():
            self._run("initdb", "-D", str(self.data_dir), "-U", SUPERUSER, "--auth=trust", "-E", "UTF8",
                      "--locale=C", "--no-sync")
        self.port = free_port()
        options = " ".join([
            f"-c port={self.port}", "-c listen_addresses=127.0.0.1", f"-c unix_socket_directories={self.socket_dir}",
            "-c fsync=off", "-c synchronous_commit=off", "-c full_page_writes=off", "-c max_connections=300",
        ])
        self._run("pg_ctl", "-D", str(self.data_dir), "-l", str(self.log_path), "-o", options, "-w", "-t", "60",
                  "start")
        self.start_seconds = time.perf_counter() - began
        return self

    def stop(self) -> None:
        """Shut the server down (open connections are closed); the directory stays."""
        if (self.data_dir / "postmaster.pid").exists():
            self._run("pg_ctl", "-D", str(self.data_dir), "-m", "fast", "-w", "stop")

    def __enter__(self) -> PostgresServer:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()


def private_directory(prefix: str = "alan-postgres-") -> Path:
    """A new empty directory under the system's temporary directory (0700), for a server's data; the caller
    removes it (``shutil.rmtree``) once the server has stopped."""
    return Path(tempfile.mkdtemp(prefix=prefix))


def _maintenance(url: sa.URL) -> sa.Engine:
    # CREATE and DROP DATABASE cannot run in a transaction: an autocommit engine on the server's own database.
    return sa.create_engine(url.set(database="postgres"), isolation_level="AUTOCOMMIT", poolclass=sa.pool.NullPool)


def create_database(url: str, name: str) -> str:
    """Create database ``name`` on the server of ``url``; the URL of the new database."""
    parsed = sa.make_url(url)
    assert name.replace("_", "").isalnum(), f"a plain database name, not {name!r}"
    engine = _maintenance(parsed)
    try:
        with engine.connect() as connection:
            connection.exec_driver_sql(f'CREATE DATABASE "{name}"')
    finally:
        engine.dispose()
    return parsed.set(database=name).render_as_string(hide_password=False)


def drop_database(url: str) -> None:
    """Drop the database that ``url`` names, closing any connection still on it."""
    parsed = sa.make_url(url)
    assert parsed.database not in (None, "postgres", "template0", "template1"), parsed.database
    engine = _maintenance(parsed)
    try:
        with engine.connect() as connection:
            connection.exec_driver_sql(f'DROP DATABASE IF EXISTS "{parsed.database}" WITH (FORCE)')
    finally:
        engine.dispose()


@contextmanager
def scratch_database(url: str, prefix: str = "alan_scratch") -> Iterator[str]:
    """A new, empty database on the server that ``url`` names, dropped on leaving; yields its URL."""
    scratch = create_database(url, f"{prefix}_{uuid.uuid4().hex[:12]}")
    try:
        yield scratch
    finally:
        drop_database(scratch)


@contextmanager
def bench_database(directory: Path, db_url: str | None, name: str = "alan.db") -> Iterator[str]:
    """A fresh database for one measurement, as a URL: the SQLite file ``directory/name`` (any left from an
    earlier run removed first) when ``db_url`` is None, else a scratch database on the PostgreSQL server that
    ``db_url`` names (dropped on leaving)."""
    if db_url is None or sa.make_url(db_url).get_backend_name() == "sqlite":
        directory.mkdir(parents=True, exist_ok=True)
        for leftover in directory.glob(f"{name}*"):
            leftover.unlink()
        yield db_url or f"sqlite:///{directory / name}"
        return
    with scratch_database(db_url, "alan_bench") as url:
        yield url


@contextmanager
def throwaway_server() -> Iterator[PostgresServer]:
    """A PostgreSQL server of this process's own in a private directory, stopped and removed on leaving."""
    directory = private_directory()
    try:
        server = PostgresServer(directory).start()
        try:
            yield server
        finally:
            server.stop()
    finally:
        shutil.rmtree(directory, ignore_errors=True)
