"""The Viser operator view: the kitchen in 3D on its own port, one session per browser, started and stopped by the app."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from server.settings import Settings

if TYPE_CHECKING:
    import viser

    from server.lab import Lab
    from server.viser.scene import KitchenRenderer
    from server.viser.session import ClientSession

log = logging.getLogger("alan.viser")


@dataclass(frozen=True)
class ViewRates:
    """How often the view does each thing; a slow 2-core machine runs the sampler beside it."""

    pose_hz: float = 5.0
    poll_seconds: float = 1.0


class ViserView:
    """A ``viser.ViserServer`` on ``settings.viser_port``; each connected browser gets its own ``ClientSession``
    (mirror, watched run, operator, panels), so one browser never sees another's state.

    The view only reads what the sampler has stored (new trajectories of a watched run are replayed in
    that browser's mirror at ``rates.pose_hz``), so it never runs inside the sampler's loop. The first
    kitchen's renderer is built in a background thread so the API is up at once (``status`` says when
    it is ready; browsers that connect earlier wait for it); ``stop`` closes the server. With
    ``settings.viser_enabled`` false both are no-ops.
    """

    def __init__(self, settings: Settings, lab: Lab | None = None, kitchen: str = "kitchen1", rates: ViewRates = ViewRates()) -> None:
        self.settings = settings
        self.lab = lab
        self.kitchen = kitchen
        self.rates = rates
        self.server: Any = None
        self.status = "off"
        self.sessions: dict[int, ClientSession] = {}
        self._renderers: dict[str, KitchenRenderer] = {}
        self._renderers_lock = threading.Lock()
        self._sessions_lock = threading.Lock()
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._builder: threading.Thread | None = None
        self._follower: threading.Thread | None = None
        # CPU seconds of the update loop (the render threads not included), for benchmarks.viser.
        self.busy_seconds = 0.0

    @property
    def updates(self) -> int:
        """Mirror poses sent, over every browser (for benchmarks.viser)."""
        return sum(session.updates for session in list(self.sessions.values()))

    def start(self) -> None:
        if not self.settings.viser_enabled:
            return
        import viser

        self.server = viser.ViserServer(host=self.settings.host, port=self.settings.viser_port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.status = "starting"
        self._stop.clear()
        self._ready.clear()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._builder = threading.Thread(target=self._build, name="alan-viser-scene", daemon=True)
        self._builder.start()

    def _build(self) -> None:
        try:
            eye, lookat = self.renderer(self.kitchen).camera_pose()
            self.server.initial_camera.position = tuple(eye)
            self.server.initial_camera.look_at = tuple(lookat)
            self.server.initial_camera.up = (0.0, 0.0, 1.0)
            self.status = "ready"
        except Exception as error:  # noqa: BLE001 - the API keeps serving without the 3D view
            log.exception("the Viser kitchen view could not be built")
            self.status = f"unavailable: {type(error).__name__}: {error}"
            self.server.gui.add_markdown(f"**Kitchen view unavailable**: {error}")
            return
        finally:
            self._ready.set()
        self._follower = threading.Thread(target=self._follow, name="alan-viser-follow", daemon=True)
        self._follower.start()

    def renderer(self, kitchen: str) -> KitchenRenderer:
        """The kitchen's shared renderer, built on first use (every browser's priors and camera images)."""
        from server.viser.scene import KitchenRenderer

        with self._renderers_lock:
            if kitchen not in self._renderers:
                self._renderers[kitchen] = KitchenRenderer(kitchen)
            return self._renderers[kitchen]

    def _connect(self, client: viser.ClientHandle) -> None:
        """A browser connected: build its session (on viser's thread pool, once the first renderer is ready)."""
        from server.viser.session import ClientSession

        self._ready.wait()
        if self.status != "ready" or self._stop.is_set():
            return
        try:
            session = ClientSession(client, self.lab, self.renderer, self.kitchen)
        except Exception as error:  # noqa: BLE001 - one browser's failure must not end the view
            log.exception("the Viser view could not be built for client %s", client.client_id)
            client.gui.add_markdown(f"**Kitchen view unavailable**: {error}")
            return
        with self._sessions_lock:
            if client.client_id in self.server.get_clients():
                self.sessions[client.client_id] = session

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def _follow(self) -> None:
        """The view's one background loop: poll the store and jobs, advance every browser's live playback."""
        period = 1.0 / self.rates.pose_hz
        last_poll = 0.0
        while not self._stop.wait(period):
            now = time.monotonic()
            cpu = time.thread_time()
            sessions = list(self.sessions.values())
            try:
                if now - last_poll >= self.rates.poll_seconds:
                    last_poll = now
                    rows = self._job_rows()
                    for session in sessions:
                        session.poll_store()
                        session.show_jobs(rows)
                for session in sessions:
                    session.advance_playback()
            except Exception:  # noqa: BLE001 - one bad poll must not end the view
                log.exception("the Viser view's update failed")
            self.busy_seconds += time.thread_time() - cpu

    def _job_rows(self) -> dict[int, Any]:
        """The live jobs, read once per poll for every browser (``server.viser.panels.JobRow``)."""
        from server.viser.panels import live_jobs

        if self.lab is None:
            return {}
        return live_jobs(self.lab)

    def stop(self) -> None:
        self._stop.set()
        self._ready.set()
        for thread in (self._builder, self._follower):
            if thread is not None:
                thread.join(timeout=30)
        with self._sessions_lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for session in sessions:
            session.close()
        if self.server is not None:
            self.server.stop()
            self.server = None
        with self._renderers_lock:
            renderers, self._renderers = list(self._renderers.values()), {}
        for renderer in renderers:
            # Closes the renderer on its own render thread (an EGL context cannot move threads).
            renderer.close()
        self.status = "off"
