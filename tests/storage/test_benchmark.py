"""benchmarks/storage.py measures every figure it promises, on SQLite and on PostgreSQL (on tiny sizes here; speed is
not asserted)."""

from __future__ import annotations

import numpy as np

from benchmarks.storage import measure_storage


def test_measure_storage_reports_every_figure(tmp_path, rng, db_url):
    frames = rng.integers(0, 256, (6, 32, 32, 3), dtype=np.uint8)
    figures = measure_storage(tmp_path, frames=frames, list_count=300, appends=3, db_url=db_url, label_writers=3,
                              labels_per_writer=5)
    assert set(figures) == {
        "store_append_ms",
        "store_append_cpu_ms",
        "frame_read_ms",
        "sample_ms",
        "sample_recent_ms",
        "list_10k_ms",
        "list_10k_objects_ms",
        "bytes_per_trajectory",
        "label_write_ms",
        "label_writes_per_s",
        "label_group_writes_per_s",
    }
    assert all(value >= 0 for value in figures.values()) and figures["store_append_ms"] > 0, figures
    # Random 32x32 frames do not compress: six of them are at least 6 * 3 KiB of PNG.
    assert figures["bytes_per_trajectory"] > 6 * 32 * 32 * 3


def test_commit_stalls_are_measured_with_both_checkpoint_rules(tmp_path, rng):
    from benchmarks.storage import measure_commit_stalls

    frames = rng.integers(0, 256, (6, 32, 32, 3), dtype=np.uint8)
    figures = measure_commit_stalls(tmp_path, frames=frames, labels=60, append_every=10)
    names = [f"label_commit_{p}_ms{suffix}" for suffix in ("", "_sqlite_checkpoints") for p in ("p50", "p99", "p999")]
    assert sorted(figures) == sorted(names)
    for suffix in ("", "_sqlite_checkpoints"):
        assert 0 < figures[f"label_commit_p50_ms{suffix}"] <= figures[f"label_commit_p99_ms{suffix}"] <= figures[
            f"label_commit_p999_ms{suffix}"]
