"""One mp4 of many episodes, encoded with PyAV as lerobot 0.4.4 encodes its videos (AV1 by libsvtav1, yuv420p,
a keyframe every 2 frames, crf 30), and the ``info`` lerobot records for a video feature."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import av
import numpy as np

CODEC = "libsvtav1"
PIXEL_FORMAT = "yuv420p"


@contextlib.contextmanager
def keep_scheduling() -> Iterator[None]:
    """Give the calling thread back its scheduling policy after a call into the encoder.

    libsvtav1 (4.3, in PyAV's wheel), run as root, makes the thread that opens an encoder SCHED_FIFO at
    priority 99 and leaves it so. Every thread and process started from that thread afterwards inherits
    real-time priority: a lab in a root container, or a test session, whose browser or worker then spins
    starves both cores, and nothing at normal priority runs again (CI's hang after the export tests)."""
    if not hasattr(os, "sched_getscheduler"):
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield
    finally:
        if (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) != (policy, param.sched_priority):
            os.sched_setscheduler(0, policy, param)


class VideoFile:
    """Frames appended episode after episode into one constant-rate stream: frame n has pts n / fps, so an
    episode starting at frame k starts at ``k / fps`` seconds (its ``from_timestamp`` in the episodes table)."""

    def __init__(self, path: Path, fps: int, height: int, width: int, crf: int = 30, gop: int = 2) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path, self.fps = path, fps
        self.frames = 0
        self.bytes = 0
        self._container = av.open(str(path), "w")
        options = {"g": str(gop), "crf": str(crf), "preset": "12"}
        with keep_scheduling():
            stream = self._container.add_stream(CODEC, rate=fps, options=options)
        assert isinstance(stream, av.VideoStream), stream
        self._stream = stream
        self._stream.pix_fmt = PIXEL_FORMAT
        self._stream.width, self._stream.height = width, height
        self._time_base = Fraction(1, fps)

    def add(self, frames: np.ndarray) -> None:
        """Append (N, H, W, 3) uint8 RGB frames."""
        for rgb in frames:
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
            frame.pts, frame.time_base = self.frames, self._time_base
            with keep_scheduling():
                packets = self._stream.encode(frame)
            self._mux(packets)
            self.frames += 1

    def _mux(self, packets: list[av.Packet]) -> None:
        for packet in packets:
            self.bytes += packet.size
            self._container.mux(packet)

    def close(self) -> None:
        with keep_scheduling():
            self._mux(self._stream.encode(None))
            self._container.close()


def video_info(path: Path) -> dict[str, Any]:
    """What lerobot's ``get_video_info`` records under a video feature's ``info`` in meta/info.json."""
    with av.open(str(path), "r") as container:
        stream = container.streams.video[0]
        info: dict[str, Any] = {
            "video.height": stream.height,
            "video.width": stream.width,
            "video.codec": stream.codec.canonical_name,
            "video.pix_fmt": stream.pix_fmt,
            "video.is_depth_map": False,
            "video.fps": int(stream.base_rate or 0),
            "video.channels": 3,
        }
        audio = container.streams.audio
        info["has_audio"] = bool(audio)
    return info
