"""The AV1 encoder leaves the scheduling of the thread that used it, and of what that thread starts, as it was."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

from storage.export.video import VideoFile, video_info

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="POSIX scheduling calls only")


def _policy() -> tuple[int, int]:
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority


def test_encoding_a_video_keeps_the_threads_scheduling(tmp_path):
    """Run as root, libsvtav1 turns the thread that opens an encoder SCHED_FIFO 99 and leaves it so (seen here:
    a test session's later browser inherited it and starved both cores). Without root it cannot, and the test
    still checks that nothing changed."""
    seen: dict[str, tuple[int, int]] = {}

    def export() -> None:
        seen["before"] = _policy()
        video = VideoFile(tmp_path / "episode.mp4", fps=10, height=64, width=64)
        video.add(np.random.default_rng(0).integers(0, 255, (6, 64, 64, 3), dtype=np.uint8))
        video.close()
        seen["after"] = _policy()
        child = threading.Thread(target=lambda: seen.__setitem__("child", _policy()))
        child.start()
        child.join()

    # In a thread of its own, as the lab's export job runs: the test session's own thread is never at risk.
    worker = threading.Thread(target=export)
    worker.start()
    worker.join()
    assert seen["before"] == seen["after"] == seen["child"], seen
    assert video_info(tmp_path / "episode.mp4")["video.codec"] == "av1"
