"""A long command's stop on SIGINT or SIGTERM: the first asks the run to stop at its next safe point, the second
stops it at once.

``alan explore`` and ``alan reproduce`` pass the ``StopOnSignal`` as the run's ``should_stop``. The loop looks at
it between steps and while it waits for the trainer, saves a checkpoint and raises ``Cancelled``; without it a
Ctrl-C (or the SIGTERM a shell, a batch system or a machine going down sends first) raised ``KeyboardInterrupt``
wherever the main thread was and lost the training done since the last checkpoint, which at the paper preset is
every update of the world model's first training after the random phase.
"""

from __future__ import annotations

import signal
import sys
import threading
from types import FrameType
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopOnSignal:
    """Within ``with``: SIGINT / SIGTERM set the stop request (``stopper()`` is then True) and say so on stderr;
    another one while it is set raises ``KeyboardInterrupt``. The previous handlers come back on exit. Outside
    the main thread (where Python cannot install handlers) it installs none and never asks to stop."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._requested = threading.Event()
        self._previous: dict[int, Any] = {}

    def __call__(self) -> bool:
        return self._requested.is_set()

    def __enter__(self) -> StopOnSignal:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self._requested.is_set():
            raise KeyboardInterrupt
        self._requested.set()
        print(f"\n{signal.Signals(signum).name}: stopping {self.what} at its next safe point, after a checkpoint "
              "(send it again to stop at once)", file=sys.stderr, flush=True)
