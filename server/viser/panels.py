"""One browser's side panels in the Viser view: operator, kitchen and object, new run, jobs, goals, replay with labels, chart."""

from __future__ import annotations

import io
import logging
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np
import viser
from PIL import Image

from core.catalog import catalog
from server.errors import Conflict, TooLarge, Unprocessable, UnsupportedMedia
from server.schemas import RunCreate
from server.viser.replay import ReplayHost, ReplayPanel
from server.viser.scene import PREVIEW_SIZE
from server.viser.signin import SignIn

if TYPE_CHECKING:
    # viser does not export the progress bar's handle type at its top level.
    from viser._gui_handles import GuiProgressBarHandle

    from server.lab import Lab
    from server.viser.scene import KitchenScene

log = logging.getLogger("alan.viser")

NO_RUN = "(preview)"


class JobRow(NamedTuple):
    """What a job's progress bar shows."""

    kind: str
    run_id: int | None
    status: str
    progress: float


def live_jobs(lab: Lab) -> dict[int, JobRow]:
    """The queued and running jobs by id, from the Job table (which the workers throttle-write)."""
    from storage.models import Job, Status

    with lab.read_sessions() as session:
        live = session.query(Job).filter(Job.status.in_((Status.QUEUED, Status.RUNNING))).order_by(Job.id).all()
        return {job.id: JobRow(job.kind, job.run_id, job.status.value, float(job.progress)) for job in live}


class PanelHost(ReplayHost, Protocol):
    """What the panels need of their browser's session (``server.viser.session.ClientSession``)."""

    kitchen: str
    picked: str | None
    scene: KitchenScene | None

    def show_kitchen(self, kitchen: str) -> None:
        """Show ``kitchen`` in the mirror."""

    def watch(self, run_id: int | None) -> None:
        """Mirror the run's kitchen and replay what it stores (None: preview only)."""


class OperatorPanels:
    """One browser's GUI (``gui`` is its ``client.gui``). Every action goes through the same server code
    as the HTTP API (``server.services`` and ``server.schemas`` validation), so both surfaces agree.

    Looking is open to anyone who reaches the port; acting (starting runs, adding goals, labelling)
    needs the browser's operator (``SignIn``): the controls stay disabled until a token works, and each
    action checks the token again and is done as that operator.
    """

    def __init__(self, gui: viser.GuiApi, lab: Lab, view: PanelHost, address: Callable[[], str] = lambda: "unknown") -> None:
        self.lab = lab
        self.view = view
        self.gui = gui
        self._job_bars: dict[int, GuiProgressBarHandle] = {}
        self._jobs_lock = threading.Lock()
        self._last_jobs: set[int] = set()
        self.status = self.gui.add_markdown("Pick an object: click it in 3D or choose it below.")
        self.signin = SignIn(gui, lab, self.on_operator, address)
        self._build_scene_panel()
        self._build_run_panel()
        self.jobs_folder = self.gui.add_folder("Jobs")
        with self.jobs_folder:
            self.no_jobs = self.gui.add_markdown("No running jobs.")
        self.replay = ReplayPanel(gui, lab, view, self.say, self.require_operator)
        self._build_goal_panel()
        self.on_operator(None)
        self.refresh_runs()
        if view.picked is not None:
            self.on_pick(view.picked)
        else:
            self.refresh_camera()

    def say(self, text: str) -> None:
        """The one-line status shown at the top of the panel (also what the browser test reads)."""
        self.status.content = text

    # Operator

    def on_operator(self, name: str | None) -> None:
        """The browser signed in as ``name`` (None: signed out): enable or disable what mutates the lab."""
        signed_in = name is not None
        self.start_button.disabled = not signed_in or self.view.picked is None
        self.goal_upload.disabled = self.goal_capture.disabled = not signed_in
        self.replay.set_signed_in(signed_in)
        self.run_note.content = "" if signed_in else "Sign in (top of the panel) to start runs."
        self.goal_note.content = "" if signed_in else "Sign in (top of the panel) to add goals."

    def require_operator(self, action: str) -> str | None:
        """The signed-in operator's name, its token checked again now; None, with the reason shown, otherwise."""
        name = self.signin.operator()
        if name is None:
            self.say(f"Read-only: sign in with an operator token to {action}.")
        return name

    # Kitchen, object and camera

    def _build_scene_panel(self) -> None:
        with self.gui.add_folder("Kitchen"):
            self.kitchen = self.gui.add_dropdown("Kitchen", catalog().kitchen_names, initial_value=self.view.kitchen)
            self.watch = self.gui.add_dropdown("Watch run", (NO_RUN,), initial_value=NO_RUN)
            self.object = self.gui.add_dropdown("Object", ("(none)", *catalog().targets[self.view.kitchen]), initial_value="(none)")
            blank = np.zeros((PREVIEW_SIZE, PREVIEW_SIZE, 3), dtype=np.uint8)
            self.camera = self.gui.add_image(blank, label="picked object's mask (policy camera)")
            self.closeup = self.gui.add_image(blank, label="its close-up")

        @self.kitchen.on_update
        def _(_event: viser.GuiEvent) -> None:
            if self.view.watched_run is None:
                self.view.show_kitchen(self.kitchen.value)

        @self.watch.on_update
        def _(_event: viser.GuiEvent) -> None:
            value = self.watch.value
            self.view.watch(None if value == NO_RUN else int(value.split()[0].lstrip("#")))
            self.replay.on_watch(self.view.watched_run)

        @self.object.on_update
        def _(_event: viser.GuiEvent) -> None:
            if self.object.value in catalog().targets[self.view.kitchen] and self.object.value != self.view.picked:
                assert self.view.scene is not None
                self.view.scene.pick(self.object.value)

    def on_kitchen(self, kitchen: str) -> None:
        """The view now shows ``kitchen``: reset the object choices and the camera."""
        self.kitchen.value = kitchen
        self.object.options = ("(none)", *catalog().targets[kitchen])
        self.object.value = "(none)"
        self.refresh_camera()

    def on_pick(self, label: str) -> None:
        """An object was picked (in 3D or in the dropdown): it becomes the mask of new runs."""
        self.object.value = label
        self.run_target.content = f"Target (mask): **{self.view.kitchen} / {label}**"
        self.start_button.disabled = self.signin.operator_name is None
        self.say(f"Picked **{label}**: its point cloud and the arm's reset target are shown.")
        self.refresh_camera()

    def refresh_camera(self) -> None:
        scene = self.view.scene
        if scene is not None:
            self.camera.image, self.closeup.image = scene.camera_image()

    def refresh_runs(self) -> None:
        """Fill the "watch run" dropdown from the runs table."""
        from server.services.runs import is_reach_run
        from storage.crud.runs import list_runs

        with self.lab.read_sessions() as session:
            # Goal-reaching trials sit in hidden companion runs: nothing to watch there.
            runs = [run for run in list_runs(session, limit=200) if not is_reach_run(run)]
            options = [f"#{run.id} {run.method} {run.kitchen}/{run.target} seed {run.seed}" for run in runs]
        current = self.watch.value
        self.watch.options = (NO_RUN, *options)
        self.watch.value = current if current in self.watch.options else NO_RUN

    # New run

    def _build_run_panel(self) -> None:
        with self.gui.add_folder("New run"):
            self.run_target = self.gui.add_markdown("Target (mask): pick an object first.")
            self.run_note = self.gui.add_markdown("")
            self.methods = {
                method.name: self.gui.add_checkbox(method.name, initial_value=method.name == "alan", hint=method.description)
                for method in catalog().methods
            }
            presets = catalog().presets
            self.preset = self.gui.add_dropdown(
                "Preset", tuple(preset.name for preset in presets), initial_value="smoke",
                hint="; ".join(f"{preset.name}: {preset.description}" for preset in presets),
            )
            self.seeds = self.gui.add_text("Seeds", initial_value="0")
            self.start_button = self.gui.add_button("Start run", disabled=True, icon=viser.Icon.PLAYER_PLAY)

        @self.start_button.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.start_runs()

    def start_runs(self) -> list[int]:
        """Create and start runs for the picked object through the service behind ``POST /api/runs``; returns their ids."""
        from pydantic import ValidationError

        from server.services.run_launch import create_runs

        if self.view.picked is None:
            self.say("Pick an object first.")
            return []
        operator = self.require_operator("start runs")
        if operator is None:
            return []
        try:
            seeds = [int(part) for part in self.seeds.value.replace(" ", "").split(",") if part]
            request = RunCreate(
                kitchen=self.view.kitchen,
                target=self.view.picked,
                methods=[method for method, box in self.methods.items() if box.value],
                preset=self.preset.value,
                seeds=seeds,
            )
            with self.lab.sessions() as session:
                run_ids = [run.id for run in create_runs(session, self.lab, request, operator)]
        except (ValueError, ValidationError) as error:
            self.say(f"Not started: {error}")
            return []
        except (Conflict, Unprocessable) as error:
            self.say(f"Not started ({error.status}): {error.detail}")
            return []
        log.info("operator %s started run(s) %s from the Viser view", operator, run_ids)
        self.say(f"Started run(s) {', '.join(f'#{run_id}' for run_id in run_ids)} as {operator}.")
        self.refresh_runs()
        self.watch.value = next(option for option in self.watch.options if option.startswith(f"#{run_ids[0]} "))
        return run_ids

    # Jobs

    def refresh_jobs(self) -> None:
        self.show_jobs(live_jobs(self.lab))

    def show_jobs(self, rows: dict[int, JobRow]) -> None:
        """One progress bar per live job (``live_jobs``); the watch list follows when jobs come or go."""
        with self._jobs_lock:
            for job_id in set(self._job_bars) - set(rows):
                self._job_bars.pop(job_id).remove()
            with self.jobs_folder:
                for job_id, (kind, run_id, status, progress) in rows.items():
                    if job_id not in self._job_bars:
                        self._job_bars[job_id] = self.gui.add_progress_bar(0.0, animated=True)
                    bar = self._job_bars[job_id]
                    bar.value = 100.0 * float(progress)
                    bar.label = f"job {job_id} {kind} run #{run_id} {status} {100 * progress:.0f} %"
            self.no_jobs.visible = not rows
        if set(rows) != self._last_jobs:
            self._last_jobs = set(rows)
            self.refresh_runs()

    # Goals

    def _build_goal_panel(self) -> None:
        with self.gui.add_folder("Goal image", expand_by_default=False):
            self.goal_note = self.gui.add_markdown("")
            self.goal_upload = self.gui.add_upload_button("Upload goal image", mime_type="image/*", icon=viser.Icon.UPLOAD)
            self.goal_capture = self.gui.add_button("Capture goal in simulator", icon=viser.Icon.CAMERA)
            self.goal_image = self.gui.add_image(np.zeros((128, 128, 3), dtype=np.uint8), label="latest goal")

        @self.goal_upload.on_upload
        def _(_event: viser.GuiEvent) -> None:
            upload = self.goal_upload.value
            self.add_goal_upload(upload.name, upload.content)

        @self.goal_capture.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.capture_goal()

    def _goal_target(self) -> str | None:
        if self.view.picked is None:
            self.say("Pick the goal's object first.")
        return self.view.picked

    def add_goal_upload(self, name: str, content: bytes) -> int | None:
        """Store an uploaded goal with the API's checks (size cap, type, decoding); returns its id."""
        from server.services.goal_intake import store_upload
        from server.services.goals import ACCEPTED_TYPES

        target = self._goal_target()
        if target is None:
            return None
        operator = self.require_operator("add goals")
        if operator is None:
            return None
        suffix = name.rsplit(".", 1)[-1].lower()
        by_suffix = {kind.split("/")[1]: kind for kind in ACCEPTED_TYPES} | {"jpg": "image/jpeg"}
        content_type = by_suffix.get(suffix, f"application/x-{suffix}")
        try:
            # The column (and the API's form field) hold 128 characters; a browser's file name may be longer.
            goal = store_upload(self.lab, self.view.kitchen, target, content, content_type, name[:128], operator)
        except (TooLarge, Unprocessable, UnsupportedMedia) as error:
            self.say(f"Goal refused ({error.status}): {error.detail}")
            return None
        self.goal_image.image = _decode_png(goal.image_png)
        log.info("operator %s uploaded goal #%s from the Viser view", operator, goal.id)
        self.say(f"Goal #{goal.id} uploaded for {self.view.kitchen}/{target} by {operator}.")
        return goal.id

    def capture_goal(self) -> int | None:
        """Capture a goal with the scripted expert through the service behind ``POST /api/goals/capture``."""
        from server.services.goal_intake import store_capture

        target = self._goal_target()
        if target is None:
            return None
        operator = self.require_operator("add goals")
        if operator is None:
            return None
        self.say(f"Capturing a {target} goal…")
        try:
            goal = store_capture(self.lab, self.view.kitchen, target, operator=operator)
        except Unprocessable as error:
            self.say(f"Capture failed ({error.status}): {error.detail}")
            return None
        self.goal_image.image = _decode_png(goal.image_png)
        log.info("operator %s captured goal #%s from the Viser view", operator, goal.id)
        self.say(f"Goal #{goal.id} captured for {self.view.kitchen}/{target} by {operator}.")
        return goal.id

    def on_new_trajectory(self, run_id: int, count: int) -> None:
        self.replay.on_new_trajectory(run_id, count)


def _decode_png(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
