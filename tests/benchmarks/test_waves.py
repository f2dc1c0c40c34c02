"""benchmarks/waves: a cell or development run still going is left alone, never resumed a second time."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

SESSION = Path(__file__).resolve().parents[2] / "benchmarks" / "waves" / "session.sh"


def _would_start(store: Path) -> subprocess.CompletedProcess:
    """session.sh's check for ``store`` in a shell of its own session (its autogroup nice is set, not pytest's)."""
    script = f'source "{SESSION}"; refuse_if_running "$1"; echo would-start'
    return subprocess.run(["setsid", "bash", "-c", script, "bash", str(store)], capture_output=True, text=True,
                          env={**os.environ, "ALAN_CELL_SESSION": "1"}, timeout=60)


def test_a_run_still_going_is_left_alone_and_a_stopped_one_goes_on(tmp_path):
    store, other = tmp_path / "knife-11-current", tmp_path / "knife-11"
    store.mkdir()
    running = subprocess.Popen(["sleep", "120"], env={**os.environ, "ALAN_DATA": str(store)})
    try:
        refused = _would_start(store)
        assert refused.returncode == 0 and "would-start" not in refused.stdout, refused.stderr
        assert f"running already (pid {running.pid}): {store}" in refused.stderr
        assert "would-start" in _would_start(other).stdout, "a prefix of a running store's path is another store"
    finally:
        running.kill()
        running.wait()
    assert "would-start" in _would_start(store).stdout
