"""The Viser view's replay panel: a stored trajectory on a slider, label buttons, and the successes chart."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Literal, Protocol

import numpy as np
import plotly.graph_objects as go
import viser

if TYPE_CHECKING:
    from core.types import Trajectory
    from server.lab import Lab

CURVES: tuple[tuple[Literal["oracle", "human"], str], ...] = (("oracle", "solid"), ("human", "dot"))
"""The chart's two curves: whose verdicts count, and the line's dash."""


class ReplayHost(Protocol):
    """What the replay panel needs of its browser's session (``server.viser.session.ClientSession``)."""

    watched_run: int | None

    def replay_step(self, trajectory: Trajectory, t: int) -> None:
        """Pose the mirror at step ``t`` of a stored trajectory."""


class ReplayPanel:
    """Replays the watched run's trajectories in the mirror and the frame image, and labels them.

    Labels go through ``storage.crud.set_label``, the code behind ``PUT /api/trajectories/{id}/label``,
    under the signed-in operator's name: ``operator(action)`` checks the browser's token again and
    returns that name, or None (and says why) when nobody is signed in.
    """

    def __init__(self, gui: viser.GuiApi, lab: Lab, view: ReplayHost, say: Callable[[str], None],
                 operator: Callable[[str], str | None]) -> None:
        self.lab = lab
        self.view = view
        self.say = say
        self.operator = operator
        self.gui = gui
        self.trajectory: Trajectory | None = None
        self.trajectory_id: int | None = None
        self.signed_in = False
        self._lock = threading.Lock()
        with self.gui.add_folder("Replay and label"):
            self.which = self.gui.add_slider("Trajectory", min=0, max=1, step=1, initial_value=0, disabled=True)
            self.step = self.gui.add_slider("Step", min=0, max=1, step=1, initial_value=0, disabled=True)
            self.frame = self.gui.add_image(np.zeros((128, 128, 3), dtype=np.uint8), label="stored frame")
            self.label_note = self.gui.add_markdown("Sign in to label.")
            self.success = self.gui.add_button("Success", color="green", disabled=True)
            self.failure = self.gui.add_button("No success", color="red", disabled=True)
            self.verdicts = self.gui.add_markdown("")
        with self.gui.add_folder("Cumulative successes"):
            self.chart = self.gui.add_plotly(go.Figure(), aspect=1.2)

        @self.which.on_update
        def _(_event: viser.GuiEvent) -> None:
            self.load(int(self.which.value))

        @self.step.on_update
        def _(_event: viser.GuiEvent) -> None:
            self.show_step(int(self.step.value))

        @self.success.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.label(True)

        @self.failure.on_click
        def _(_event: viser.GuiEvent) -> None:
            self.label(False)

    def on_watch(self, run_id: int | None) -> None:
        """A run is watched (or none): point the sliders at its stored trajectories."""
        count = 0 if run_id is None else self.lab.store.count(run_id)
        self.on_new_trajectory(run_id, count)

    def on_new_trajectory(self, run_id: int | None, count: int) -> None:
        """The watched run stored its ``count``-th trajectory: widen the slider, refresh the chart."""
        self.which.disabled = count == 0
        self.which.max = max(1, count - 1)
        if count and self.trajectory is None:
            self._set_slider(self.which, count - 1, self.load)
        self.refresh_chart(run_id)

    def load(self, index: int) -> None:
        """Show trajectory ``index`` of the watched run at its first step."""
        from storage.crud.trajectories import get_trajectory_by_index

        run_id = self.view.watched_run
        if run_id is None:
            return
        with self.lab.read_sessions() as session:
            row = get_trajectory_by_index(session, run_id, index)
            if row is None:
                return
            trajectory_id = row.id
        with self._lock:
            self.trajectory = self.lab.store.load(run_id, index)
            self.trajectory_id = trajectory_id
        self.step.max = self.trajectory.length
        self.step.disabled = False
        self.set_signed_in(self.signed_in)
        self._set_slider(self.step, 0, self.show_step)
        self.show_verdicts()

    def set_signed_in(self, signed_in: bool) -> None:
        """Label buttons work only for a signed-in operator and a shown trajectory."""
        self.signed_in = signed_in
        self.success.disabled = self.failure.disabled = not signed_in or self.trajectory_id is None
        self.label_note.content = "" if signed_in else "Sign in to label."

    @staticmethod
    def _set_slider(slider: viser.GuiSliderHandle, value: int, apply: Callable[[int], None]) -> None:
        """Move a slider, applying the value once (assigning a changed value runs its callback)."""
        if int(slider.value) == value:
            apply(value)
        else:
            slider.value = value

    def show_step(self, t: int) -> None:
        trajectory = self.trajectory
        if trajectory is None:
            return
        t = min(max(0, t), trajectory.length)
        self.frame.image = trajectory.frames[t]
        self.view.replay_step(trajectory, t)

    def show_verdicts(self) -> None:
        from storage import crud

        trajectory_id = self.trajectory_id
        assert trajectory_id is not None, "no trajectory is shown"
        with self.lab.read_sessions() as session:
            labels = [(label.labeller, label.success) for label in crud.current_labels(session, trajectory_id)]
        oracle = "success" if self.trajectory is not None and self.trajectory.success else "no success"
        human = ", ".join(f"{name}: {'success' if success else 'no success'}" for name, success in labels) or "none yet"
        self.verdicts.content = f"Trajectory id {self.trajectory_id}. Oracle: **{oracle}**. Labels: {human}."

    def label(self, success: bool) -> None:
        """Write the operator's label of the shown trajectory, as the dashboard's S / F keys do."""
        from storage import crud

        if self.trajectory_id is None:
            self.say("No trajectory to label.")
            return
        labeller = self.operator("label")
        if labeller is None:
            return
        with self.lab.sessions() as session:
            crud.set_label(session, self.trajectory_id, labeller, success, note="labelled in the Viser view")
        self.say(f"Saved: trajectory {self.trajectory_id} **{'success' if success else 'no success'}** by {labeller}.")
        self.show_verdicts()
        self.refresh_chart(self.view.watched_run)

    def refresh_chart(self, run_id: int | None) -> None:
        """Cumulative successes of the watched run against its trajectories, by oracle and by human labels."""
        from server.services.metrics import success_curves

        figure = go.Figure()
        if run_id is not None:
            with self.lab.read_sessions() as session:
                for source, dash in CURVES:
                    runs, _methods = success_curves(session, [run_id], source)
                    for curve in runs:
                        cumulative = curve["cumulative"]
                        figure.add_scatter(
                            x=list(range(1, len(cumulative) + 1)), y=cumulative, name=source, line={"dash": dash}
                        )
        figure.update_layout(
            margin={"l": 40, "r": 10, "t": 10, "b": 40}, xaxis_title="trajectories", yaxis_title="successes",
            legend={"orientation": "h"},
        )
        self.chart.figure = figure
