"""The Viser view's panels against a real lab, without a browser: replay, labels, chart, goals, job bars."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
from PIL import Image

from benchmarks.live import free_port


def _wait(predicate, timeout: float, what: str, state=lambda: ""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what} {state()}")


def _view_state(view) -> str:
    return f"(updates {view.updates}, playing {view.playing}, status {view.status}, busy {view.busy_seconds:.1f} s)"


def _png(width: int, height: int) -> bytes:
    buffer = io.BytesIO()
    pixels = np.random.default_rng(width).integers(0, 255, (height, width, 3), dtype=np.uint8)
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def _record(env, seed: int, steps: int, success: bool):
    """A real kitchen trajectory (random actions) as the sampler would store it."""
    from core.types import Trajectory

    observation, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames, proprio, state, actions = [observation], [info["proprio"]], [info["object_state"]], []
    for _ in range(steps):
        action = rng.uniform(-1, 1, 7).astype(np.float32)
        observation, _, _, _, info = env.step(action)
        frames.append(observation)
        proprio.append(info["proprio"])
        state.append(info["object_state"])
        actions.append(action)
    change = np.zeros((steps + 1, 32, 32), dtype=bool)
    return Trajectory(
        frames=np.stack(frames), actions=np.stack(actions), proprio=np.stack(proprio), change=change,
        change_sum=np.zeros(steps + 1, dtype=np.float32), object_state=np.stack(state),
        events={"success": success, "event": "opened" if success else None, "step": steps if success else None},
        phase="random",
    )


@pytest.fixture(scope="module")
def view(tmp_path_factory):
    from server.lab import Lab
    from server.settings import Settings
    from server.viser.view import ViewRates, ViserView

    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), viser_port=free_port(), max_upload_bytes=200_000)
    lab = Lab.open(settings)
    view = ViserView(settings, lab, rates=ViewRates(pose_hz=20.0, poll_seconds=0.2))
    view.start()
    _wait(lambda: view.status != "starting", 180, "the view to be built")
    assert view.status == "ready", view.status
    yield view
    view.stop()
    lab.close()


def test_watching_a_run_replays_its_trajectories_and_labels_go_to_the_store(view):
    from storage import crud

    lab, panels = view.lab, view.panels
    with lab.sessions() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke").id
    env = view.scene.env
    # The scene's env renders on the scene's render thread (EGL contexts are per thread).
    first = view.scene.call(_record, env, 1, 4, False)
    second = view.scene.call(_record, env, 2, 4, True)
    lab.store.append(run_id, 0, first)

    panels.refresh_runs()
    option = next(option for option in panels.watch.options if option.startswith(f"#{run_id} "))
    panels.watch.value = option
    assert view.watched_run == run_id
    # Watching replays the newest stored trajectory, then each one stored later, up to its last step.
    # Generous timeouts: once in a full-suite run on a loaded 2-core machine the first playback took
    # over 60 s (not reproduced alone); the message carries the view's state for the next look.
    _wait(lambda: view.updates >= first.length + 1 and not view.playing, 180, "the first playback",
          lambda: _view_state(view))
    updates = view.updates
    lab.store.append(run_id, 1, second)
    _wait(lambda: view.updates >= updates + second.length + 1 and not view.playing, 180, "the live playback",
          lambda: _view_state(view))
    arm = env.ik.qpos_index
    np.testing.assert_allclose(view.scene.mirror.qpos[arm], second.proprio[-1][-7:], atol=1e-6)
    assert panels.replay.which.max == 1

    # The replay sliders pick a trajectory and a step: the frame and the mirror follow.
    panels.replay.which.value = 0
    panels.replay.step.value = 3
    np.testing.assert_array_equal(panels.replay.frame.image, first.frames[3])
    np.testing.assert_allclose(view.scene.mirror.qpos[arm], first.proprio[3][-7:], atol=1e-6)

    # "Success" writes a label through the same service as the API, under the typed labeller name.
    panels.replay.labeller.value = "alice"
    panels.replay.success.value = True
    with lab.read_sessions() as session:
        trajectory_id = crud.get_trajectory_by_index(session, run_id, 0).id
        labels = [(label.labeller, label.success) for label in crud.current_labels(session, trajectory_id)]
    assert labels == [("alice", True)]
    assert "Saved: trajectory" in panels.status.content
    # The chart counts it: by human labels the first trajectory is now a success, by the oracle the second.
    curves = {trace.name: list(trace.y) for trace in panels.replay.chart.figure.data}
    assert curves == {"oracle": [0, 1], "human": [1, 1]}


def test_goal_uploads_are_checked_like_the_api(view):
    from storage import crud

    panels = view.panels
    view.scene.pick("knife")
    goal_id = panels.add_goal_upload("goal.png", _png(160, 120))
    assert goal_id is not None
    assert panels.goal_image.image.shape == (128, 128, 3)
    assert panels.add_goal_upload("broken.png", b"\x89PNG not really") is None
    assert "(422)" in panels.status.content
    assert panels.add_goal_upload("goal.gif", b"GIF89a") is None
    assert "(415)" in panels.status.content
    assert panels.add_goal_upload("huge.png", _png(600, 600)) is None
    assert "(413)" in panels.status.content
    with view.lab.read_sessions() as session:
        goals = [(goal.id, goal.kitchen, goal.target, goal.source) for goal in crud.list_goals(session)]
    assert goals == [(goal_id, "kitchen1", "knife", "uploaded")]


def test_job_progress_bars_follow_the_job_table(view):
    from storage import crud
    from storage.models import Status

    panels = view.panels
    with view.lab.sessions() as session:
        job_id = crud.create_job(session, "segmenter").id
        crud.update_job(session, job_id, status=Status.RUNNING, progress=0.4)
    panels.refresh_jobs()
    bar = panels._job_bars[job_id]
    assert bar.value == pytest.approx(40.0) and f"job {job_id}" in bar.label
    with view.lab.sessions() as session:
        crud.update_job(session, job_id, status=Status.FINISHED, progress=1.0)
    panels.refresh_jobs()
    assert job_id not in panels._job_bars and panels.no_jobs.visible


def test_capturing_a_goal_goes_through_the_service_behind_the_api(view):
    from storage import crud

    panels = view.panels
    view.scene.pick("cabinet")
    goal_id = panels.capture_goal()
    assert goal_id is not None, panels.status.content
    with view.lab.read_sessions() as session:
        goal = crud.get_goal(session, goal_id)
        assert (goal.kitchen, goal.target, goal.source) == ("kitchen1", "cabinet", "captured")
        assert goal.object_state
    assert panels.goal_image.image.shape == (128, 128, 3)
