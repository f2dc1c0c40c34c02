"""One browser of the Viser view: its own kitchen mirror, watched run, playback, operator and panels."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import viser

if TYPE_CHECKING:
    from core.types import Trajectory
    from server.lab import Lab
    from server.viser.panels import JobRow, OperatorPanels
    from server.viser.scene import KitchenRenderer, KitchenScene

log = logging.getLogger("alan.viser")


class ClientSession:
    """Everything one browser sees and does; nothing here is shared with another browser.

    Viser's client state lasts one websocket connection (a reload is a new client), so a session is
    built when a browser connects and dropped when it leaves. The view's background loop calls
    ``poll_store`` and ``advance_playback``; the panels call ``show_kitchen``, ``watch`` and
    ``replay_step``.
    """

    def __init__(self, client: viser.ClientHandle, lab: Lab | None, renderer: Callable[[str], KitchenRenderer],
                 kitchen: str) -> None:
        self.client = client
        self.lab = lab
        self._renderer = renderer
        self.kitchen = kitchen
        self.scene: KitchenScene | None = None
        self.panels: OperatorPanels | None = None
        self.watched_run: int | None = None
        self.picked: str | None = None
        self.updates = 0
        self._seen = 0
        self._playback: tuple[Trajectory, int] | None = None
        self._lock = threading.RLock()
        self.show_kitchen(kitchen)
        if lab is not None:
            from server.viser.panels import OperatorPanels
            from server.viser.signin import client_address

            self.panels = OperatorPanels(client.gui, lab, self, lambda: client_address(client))

    def show_kitchen(self, kitchen: str) -> None:
        """Show ``kitchen`` (a preview until a run of it is watched), with its first object picked."""
        from server.viser.scene import KitchenScene

        with self._lock:
            if self.scene is not None and self.scene.kitchen == kitchen:
                return
            if self.scene is not None:
                self.scene.remove()
            self.scene = KitchenScene(self.client, self._renderer(kitchen), on_pick=self._on_pick)
            self.kitchen = kitchen
            self.picked = None
            self._playback = None
            # The client's camera is known once the browser has reported it (never for a bare websocket).
            if self.client.camera.update_timestamp != 0.0:
                eye, lookat = self.scene.renderer.camera_pose()
                self.client.camera.position, self.client.camera.look_at = eye, lookat
        if self.panels is not None:
            self.panels.on_kitchen(kitchen)
        # A kitchen is shown with its first object picked, so the prior is visible and a run can start at once.
        self.scene.pick(self.scene.labels[0])

    def _on_pick(self, label: str) -> None:
        self.picked = label
        if self.panels is not None:
            self.panels.on_pick(label)

    def watch(self, run_id: int | None) -> None:
        """Mirror the run's kitchen and replay each trajectory it stores from now on (None: preview only)."""
        self.watched_run = run_id
        if run_id is None or self.lab is None:
            return
        from storage.models import Run

        with self.lab.read_sessions() as session:
            run = session.get(Run, run_id)
            assert run is not None, f"run {run_id} does not exist"
            kitchen = run.kitchen
        self.show_kitchen(kitchen)
        self._seen = max(0, self.lab.store.count(run_id) - 1)

    @property
    def playing(self) -> bool:
        """True while a newly stored trajectory is being replayed in the mirror."""
        return self._playback is not None

    def replay_step(self, trajectory: Trajectory, t: int) -> None:
        """Pose the mirror at step ``t`` of a stored trajectory (the replay slider), stopping live playback."""
        assert 0 <= t <= trajectory.length, (t, trajectory.length)
        with self._lock:
            self._playback = None
            assert self.scene is not None
            self.scene.show_record(trajectory.proprio[t], trajectory.object_state[t])
            self.updates += 1

    def poll_store(self) -> None:
        """Start replaying the watched run's newest trajectory when it has stored one since the last poll."""
        run_id = self.watched_run
        if run_id is None or self.lab is None:
            return
        count = self.lab.store.count(run_id)
        if count > self._seen:
            trajectory = self.lab.store.load(run_id, count - 1)
            self._seen = count
            # The panels first: showing a run's first trajectory in the replay poses the mirror (which
            # stops a playback), and the live playback should win.
            if self.panels is not None:
                self.panels.on_new_trajectory(run_id, count)
            with self._lock:
                self._playback = (trajectory, 0)

    def advance_playback(self) -> str | None:
        """Show the next step of the live playback: "step", "ended" at its last step, None when idle."""
        with self._lock:
            if self._playback is None or self.scene is None:
                return None
            trajectory, t = self._playback
            self.scene.show_record(trajectory.proprio[t], trajectory.object_state[t])
            self.updates += 1
            self._playback = (trajectory, t + 1) if t < trajectory.length else None
            ended = self._playback is None
        # The camera image costs a large render: refresh it once a replayed trajectory ends.
        if ended and self.panels is not None:
            self.panels.refresh_camera()
        return "ended" if ended else "step"

    def show_jobs(self, rows: dict[int, JobRow]) -> None:
        if self.panels is not None:
            self.panels.show_jobs(rows)

    def close(self) -> None:
        """The browser left: its scene and GUI went with its connection; drop what the server holds."""
        with self._lock:
            self._playback = None
            self.watched_run = None
            self.scene = None
