"""The Viser operator view: the kitchen of the watched run in 3D on its own port, started and stopped by the app."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from server.settings import Settings

if TYPE_CHECKING:
    from core.types import Trajectory
    from server.lab import Lab
    from server.viser.panels import OperatorPanels
    from server.viser.scene import KitchenScene

log = logging.getLogger("alan.viser")


@dataclass(frozen=True)
class ViewRates:
    """How often the view does each thing; a slow 2-core machine runs the sampler beside it."""

    pose_hz: float = 5.0
    poll_seconds: float = 1.0


class ViserView:
    """A ``viser.ViserServer`` on ``settings.viser_port``: the kitchen mirror, object picking and the panels.

    The view only reads what the sampler has stored (new trajectories of the watched run are replayed
    in the mirror at ``rates.pose_hz``), so it never runs inside the sampler's loop. The scene is built in
    a background thread so the API is up at once; ``stop`` closes the server. With
    ``settings.viser_enabled`` false both are no-ops.
    """

    def __init__(self, settings: Settings, lab: Lab | None = None, kitchen: str = "kitchen1", rates: ViewRates = ViewRates()) -> None:
        self.settings = settings
        self.lab = lab
        self.kitchen = kitchen
        self.rates = rates
        self.server: Any = None
        self.scene: KitchenScene | None = None
        self.panels: OperatorPanels | None = None
        self.status = "off"
        self.watched_run: int | None = None
        self.picked: str | None = None
        self._seen = 0
        self._playback: tuple[Trajectory, int] | None = None
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._builder: threading.Thread | None = None
        self._follower: threading.Thread | None = None
        self.updates = 0
        # CPU seconds of the update loop (the scene's render thread not included), for benchmarks.viser.
        self.busy_seconds = 0.0

    def start(self) -> None:
        if not self.settings.viser_enabled:
            return
        import viser

        self.server = viser.ViserServer(host=self.settings.host, port=self.settings.viser_port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.status = "starting"
        self._stop.clear()
        self._builder = threading.Thread(target=self._build, name="alan-viser-scene", daemon=True)
        self._builder.start()

    def _build(self) -> None:
        try:
            from server.viser.panels import OperatorPanels

            self.show_kitchen(self.kitchen)
            if self.lab is not None:
                self.panels = OperatorPanels(self.server, self.lab, self)
            self.status = "ready"
        except Exception as error:  # noqa: BLE001 - the API keeps serving without the 3D view
            log.exception("the Viser kitchen view could not be built")
            self.status = f"unavailable: {type(error).__name__}: {error}"
            self.server.gui.add_markdown(f"**Kitchen view unavailable**: {error}")
            return
        self._follower = threading.Thread(target=self._follow, name="alan-viser-follow", daemon=True)
        self._follower.start()

    def show_kitchen(self, kitchen: str) -> None:
        """Show ``kitchen`` (a preview until a run of it is watched), with its first object picked."""
        from server.viser.scene import KitchenScene

        with self._lock:
            if self.scene is not None and self.scene.kitchen == kitchen:
                return
            if self.scene is not None:
                self.scene.remove()
            self.scene = KitchenScene(self.server, kitchen, on_pick=self._on_pick)
            self.kitchen = kitchen
            self.picked = None
            self._playback = None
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

    def _follow(self) -> None:
        """The view's one background loop: poll the store and jobs, advance the live playback."""
        period = 1.0 / self.rates.pose_hz
        last_poll = 0.0
        while not self._stop.wait(period):
            now = time.monotonic()
            cpu = time.thread_time()
            try:
                if now - last_poll >= self.rates.poll_seconds:
                    last_poll = now
                    self._poll_store()
                    if self.panels is not None:
                        self.panels.refresh_jobs()
                # The camera image costs two renders: refresh it once a replayed trajectory ends.
                if self._advance_playback() == "ended" and self.panels is not None:
                    self.panels.refresh_camera()
            except Exception:  # noqa: BLE001 - one bad poll must not end the view
                log.exception("the Viser view's update failed")
            self.busy_seconds += time.thread_time() - cpu

    def _poll_store(self) -> None:
        run_id = self.watched_run
        if run_id is None or self.lab is None:
            return
        count = self.lab.store.count(run_id)
        if count > self._seen:
            trajectory = self.lab.store.load(run_id, count - 1)
            with self._lock:
                self._playback = (trajectory, 0)
            self._seen = count
            if self.panels is not None:
                self.panels.on_new_trajectory(run_id, count)

    def _advance_playback(self) -> str | None:
        """Show the next step of the live playback: "step", "ended" at its last step, None when idle."""
        with self._lock:
            if self._playback is None or self.scene is None:
                return None
            trajectory, t = self._playback
            self.scene.show_record(trajectory.proprio[t], trajectory.object_state[t])
            self.updates += 1
            self._playback = (trajectory, t + 1) if t < trajectory.length else None
            return "step" if self._playback is not None else "ended"

    def stop(self) -> None:
        self._stop.set()
        for thread in (self._builder, self._follower):
            if thread is not None:
                thread.join(timeout=30)
        if self.scene is not None:
            # Closes the scene's renderer on its own render thread (an EGL context cannot move threads).
            self.scene.remove()
            self.scene = None
        if self.server is not None:
            self.server.stop()
            self.server = None
        self.status = "off"
