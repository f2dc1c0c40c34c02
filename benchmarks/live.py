"""A live ``alan serve`` subprocess on free loopback ports over its own data directory (benchmarks and tests)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import httpx

from server.settings import child_environment

ROOT = Path(__file__).resolve().parents[1]
STARTUP_SECONDS = 120.0
T = TypeVar("T")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LiveServer:
    """One ``alan serve`` process over ``data_dir``, its Viser view started only with ``viser=True`` (its
    port is named either way: the dashboard links to it). ``start`` again after a stop or a kill reuses
    the data directory (a restart). ``client`` is an httpx client of the API with the first operator's
    token. ``db_url`` names its database (``ALAN_DB_URL``); by default the SQLite file in ``data_dir``.
    Use it as a context manager to start and stop it."""

    def __init__(self, data_dir: Path, workers: int = 1, viser: bool = False,
                 startup_timeout: float = STARTUP_SECONDS, db_url: str | None = None) -> None:
        self.data_dir = data_dir
        self.db_url = db_url
        self.workers = workers
        self.startup_timeout = startup_timeout
        self.port = free_port()
        self.viser = viser
        self.viser_port = free_port()
        self.process: subprocess.Popen | None = None
        self.client: httpx.Client | None = None
        self.starts = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def viser_url(self) -> str:
        return f"http://127.0.0.1:{self.viser_port}"

    @property
    def log_path(self) -> Path:
        return self.data_dir / f"serve-{self.starts}.log"

    @property
    def token(self) -> str:
        return (self.data_dir / "operator-token").read_text().strip()

    def start(self) -> LiveServer:
        """Start the process and wait until ``/api/health`` answers 200."""
        assert self.process is None or self.process.poll() is not None, "the server is already running"
        self.starts += 1
        view = ["--viser-port", str(self.viser_port)] + ([] if self.viser else ["--no-viser"])
        database = {} if self.db_url is None else {"ALAN_DB_URL": self.db_url}
        env = child_environment(self.data_dir, ALAN_TORCH_THREADS="1", ALAN_WORKERS=str(self.workers),
                                ALAN_VISER="1" if self.viser else "0", **database)
        env.pop("ALAN_HOST", None)  # loopback only, whatever this process was told
        self.data_dir.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, "wb") as log:  # the child keeps its own handle on it
            self.process = subprocess.Popen(
                [sys.executable, "-m", "server.cli", "serve", "--port", str(self.port), *view],
                env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT,
            )

        def healthy() -> bool:
            try:
                return httpx.get(f"{self.url}/api/health", timeout=5).status_code == 200
            except httpx.TransportError:
                return False

        self.wait_for(healthy, self.startup_timeout, "/api/health", every=0.2)
        self.client = httpx.Client(
            base_url=f"{self.url}/api", headers={"Authorization": f"Bearer {self.token}"}, timeout=60
        )
        return self

    def api(self, method: str, path: str, body: dict | None = None) -> Any:
        """One API call with the operator's token; the decoded JSON answer (an error status raises)."""
        assert self.client is not None, "the server is not running"
        response = self.client.request(method, path, json=body)
        response.raise_for_status()
        return response.json() if response.content else None

    @property
    def database_url(self) -> str:
        """The URL of the database it serves (what ``ALAN_DB_URL`` told it, else its SQLite file)."""
        return self.db_url or f"sqlite:///{self.data_dir / 'alan.db'}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def signal(self, signum: int, timeout: float = 90.0) -> int:
        """Send ``signum`` and wait for the process to exit; returns its exit status."""
        assert self.process is not None
        if self.client is not None:
            self.client.close()
            self.client = None
        self.process.send_signal(signum)
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired as error:
            self.process.kill()
            self.process.wait()
            raise AssertionError(f"alan serve did not exit {timeout} s after signal {signum}:\n{self.log()}") from error

    def stop(self) -> None:
        """Terminate the process if it is still running."""
        if self.process is not None and self.process.poll() is None:
            self.signal(signal.SIGTERM)

    def __enter__(self) -> LiveServer:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def rss_bytes(self) -> int:
        """The server process's resident set size (VmRSS)."""
        return 1024 * self._status_kib("VmRSS")

    def peak_rss_mb(self) -> float:
        """The server process's high-water resident set (VmHWM) in MiB."""
        return self._status_kib("VmHWM") / 1024.0

    def cpu_seconds(self) -> float:
        """The server process's CPU time so far (user + system, all its threads)."""
        assert self.process is not None
        # Linux only: utime and stime are fields 14 and 15 of /proc/<pid>/stat, in clock ticks; the command
        # name (field 2) may hold spaces, so count from its closing parenthesis.
        fields = Path(f"/proc/{self.process.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def _status_kib(self, field: str) -> int:
        # Linux only: /proc/<pid>/status gives these in KiB.
        assert self.process is not None
        for line in Path(f"/proc/{self.process.pid}/status").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1])
        raise AssertionError(f"no {field} line in /proc status")

    def listening_addresses(self) -> set[str]:
        """Local IPv4 addresses (dotted) the process has a listening TCP socket on, on ``port``."""
        assert self.process is not None
        addresses = set()
        for line in Path(f"/proc/{self.process.pid}/net/tcp").read_text().splitlines()[1:]:
            fields = line.split()
            local, state = fields[1], fields[3]
            address, port = local.split(":")
            if state == "0A" and int(port, 16) == self.port:
                addresses.add(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
        return addresses

    def wait_for(self, predicate: Callable[[], T], timeout: float, what: str, every: float = 0.25) -> T:
        """Poll ``predicate`` until it returns something truthy; fail with ``what`` and the server's log."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            assert self.process is not None and self.process.poll() is None, f"the server exited:\n{self.log()}"
            time.sleep(every)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}\n{self.log()[-4000:]}")
