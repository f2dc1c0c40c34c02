"""Frames of stored trajectories re-rendered for people (any camera, a size fit for judging) from the
arm's joints and the objects' states, cached as PNG under ``$ALAN_DATA/cache/renders``."""

from __future__ import annotations

import io
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from PIL import Image

from server.errors import Unprocessable

if TYPE_CHECKING:
    from core.kitchen.replay import RecordRenderer
    from core.types import Trajectory

T = TypeVar("T")


class FrameRenders:
    """Re-renders in the web process, on one thread per kitchen (an EGL context belongs to its thread),
    never on a job worker or in the sampler's path. A miss renders every step of the trajectory at that
    camera and size at once (the player asks for them all next), then serves each from the disk cache."""

    def __init__(self, cache_dir: Path) -> None:
        self.cache_dir = cache_dir
        self._threads: dict[str, ThreadPoolExecutor] = {}
        self._renderers: dict[str, RecordRenderer] = {}
        self._lock = threading.Lock()

    def path(self, trajectory_id: int, camera: str, size: int, t: int) -> Path:
        return self.cache_dir / str(trajectory_id) / f"{camera}-{size}-{t:03d}.png"

    def png(self, trajectory_id: int, kitchen: str, record: Trajectory, t: int, size: int, camera: str | None) -> bytes:
        """Step ``t`` of the trajectory at ``size`` x ``size`` from ``camera`` (the policy camera by default).
        Unprocessable for a camera the kitchen does not have, or a record that does not fit its scene."""
        assert 0 <= t <= record.length, (t, record.length)
        sizes = record.proprio.shape[1], record.object_state.shape[1]
        names, policy, misfit = self._call(
            kitchen, lambda renderer: (renderer.cameras, renderer.policy_camera, renderer.misfit(*sizes)))
        if misfit is not None:
            raise Unprocessable(f"trajectory {trajectory_id} cannot be re-rendered: {misfit}")
        camera = camera or policy
        if camera not in names:
            raise Unprocessable(f"{kitchen} has the cameras {', '.join(names)}, not {camera!r}")
        path = self.path(trajectory_id, camera, size, t)
        if not path.is_file():
            self._call(kitchen, lambda renderer: self._render_all(renderer, trajectory_id, record, camera, size))
        return path.read_bytes()

    def _render_all(self, renderer: RecordRenderer, trajectory_id: int, record: Trajectory, camera: str, size: int) -> None:
        for step in range(record.length + 1):
            path = self.path(trajectory_id, camera, size, step)
            if path.is_file():
                continue
            rgb = renderer.render(record.proprio[step], record.object_state[step], camera, size)
            path.parent.mkdir(parents=True, exist_ok=True)
            buffer = io.BytesIO()
            Image.fromarray(np.ascontiguousarray(rgb)).save(buffer, format="PNG")
            partial = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            partial.write_bytes(buffer.getvalue())
            partial.replace(path)

    def _call(self, kitchen: str, work: Callable[[RecordRenderer], T]) -> T:
        """Run ``work(renderer)`` on the kitchen's render thread, making the renderer there on first use."""
        with self._lock:
            thread = self._threads.get(kitchen)
            if thread is None:
                thread = self._threads[kitchen] = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"alan-render-{kitchen}")

        def run() -> T:
            from core.kitchen.replay import RecordRenderer

            if kitchen not in self._renderers:
                self._renderers[kitchen] = RecordRenderer(kitchen)
            return work(self._renderers[kitchen])

        return thread.submit(run).result()

    def close(self) -> None:
        with self._lock:
            threads, self._threads = self._threads, {}
        for kitchen, thread in threads.items():
            renderer = self._renderers.pop(kitchen, None)
            if renderer is not None:
                thread.submit(renderer.close).result()
            thread.shutdown(wait=True)
