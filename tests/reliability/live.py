"""``alan serve`` as a real subprocess on free ports and its own data directory: start, kill, restart, measure."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

STARTUP_SECONDS = 120.0


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class LiveServer:
    """One ``alan serve --no-viser`` process over ``data_dir``; ``start`` again after a kill reuses the
    data directory (a restart). ``client`` is an httpx client with the first operator's token."""

    def __init__(self, data_dir: Path, workers: int = 1) -> None:
        self.data_dir = data_dir
        self.workers = workers
        self.port = free_port()
        self.process: subprocess.Popen | None = None
        self.client: httpx.Client | None = None
        self.starts = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def log_path(self) -> Path:
        return self.data_dir / f"serve-{self.starts}.log"

    @property
    def token(self) -> str:
        return (self.data_dir / "operator-token").read_text().strip()

    def start(self) -> LiveServer:
        assert self.process is None or self.process.poll() is not None, "the server is already running"
        self.starts += 1
        env = dict(
            os.environ, ALAN_DATA=str(self.data_dir), MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl",
            ALAN_TORCH_THREADS="1", ALAN_WORKERS=str(self.workers),
        )
        env.pop("ALAN_DB_URL", None)
        env.pop("ALAN_HOST", None)
        self.data_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "wb")  # noqa: SIM115 - the child writes to it for its whole life
        self.process = subprocess.Popen(
            [sys.executable, "-m", "server.cli", "serve", "--no-viser", "--port", str(self.port)],
            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=Path(__file__).resolve().parents[2],
        )
        log.close()
        deadline = time.monotonic() + STARTUP_SECONDS
        while time.monotonic() < deadline:
            assert self.process.poll() is None, f"alan serve exited with {self.process.returncode}:\n{self.log()}"
            try:
                if httpx.get(f"{self.url}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        else:
            raise AssertionError(f"alan serve did not answer within {STARTUP_SECONDS} s:\n{self.log()}")
        self.client = httpx.Client(
            base_url=f"{self.url}/api", headers={"Authorization": f"Bearer {self.token}"}, timeout=60
        )
        return self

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
        """Terminate the process if it is still running (test teardown)."""
        if self.process is not None and self.process.poll() is None:
            self.signal(signal.SIGTERM)

    def rss_bytes(self) -> int:
        """The server process's resident set size (VmRSS from /proc)."""
        assert self.process is not None
        for line in Path(f"/proc/{self.process.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
        raise AssertionError("no VmRSS line in /proc status")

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

    def wait_for(self, predicate, timeout: float, what: str, every: float = 0.25):
        """Poll ``predicate`` until it returns something truthy; fail with ``what`` and the server's log."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            assert self.process is not None and self.process.poll() is None, f"the server exited:\n{self.log()}"
            time.sleep(every)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}\n{self.log()[-4000:]}")
