"""One browser's panels of the Viser view against a real lab (headless clients): replay, labels, chart, goals, jobs, watch list, mask."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from tests.server.viser.conftest import sign_in, wait


def _session_state(session) -> str:
    return f"(updates {session.updates}, playing {session.playing})"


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


@pytest.fixture
def signed_in(connect, operator_token):
    """A headless browser's session, signed in as a fresh operator."""
    _client, session = connect()
    name = f"operator-{session.client.client_id}"
    sign_in(session, operator_token(name))
    assert session.panels.signin.operator_name == name
    return session


def test_watching_a_run_replays_its_trajectories_and_labels_go_to_the_store(view, signed_in):
    from storage import crud

    lab, session, panels = view.lab, signed_in, signed_in.panels
    with lab.sessions() as db:
        run_id = crud.create_run(db, kitchen="kitchen1", target="cabinet", method="random", preset="smoke").id
    renderer = view.renderer("kitchen1")
    env = renderer.env
    # The kitchen's env renders on its renderer's thread (EGL contexts are per thread).
    first = renderer.call(_record, env, 1, 4, False)
    second = renderer.call(_record, env, 2, 4, True)
    lab.store.append(run_id, 0, first)

    panels.refresh_runs()
    option = next(option for option in panels.watch.options if option.startswith(f"#{run_id} "))
    panels.watch.value = option
    assert session.watched_run == run_id
    # Watching replays the newest stored trajectory, then each one stored later, up to its last step.
    # Generous timeouts: once in a full-suite run on a loaded 2-core machine the first playback took
    # over 60 s (not reproduced alone); the message carries the session's state for the next look.
    wait(lambda: session.updates >= first.length + 1 and not session.playing, 180, "the first playback",
         lambda: _session_state(session))
    updates = session.updates
    lab.store.append(run_id, 1, second)
    wait(lambda: session.updates >= updates + second.length + 1 and not session.playing, 180, "the live playback",
         lambda: _session_state(session))
    arm = env.ik.qpos_index
    np.testing.assert_allclose(session.scene.mirror.qpos[arm], second.proprio[-1][-7:], atol=1e-6)
    assert panels.replay.which.max == 1

    # The replay sliders pick a trajectory and a step: the frame and the mirror follow.
    panels.replay.which.value = 0
    panels.replay.step.value = 3
    np.testing.assert_array_equal(panels.replay.frame.image, first.frames[3])
    np.testing.assert_allclose(session.scene.mirror.qpos[arm], first.proprio[3][-7:], atol=1e-6)

    # "Success" writes a label through the same crud as the API, under the signed-in operator's name.
    panels.replay.success.value = True
    with lab.read_sessions() as db:
        trajectory_id = crud.get_trajectory_by_index(db, run_id, 0).id
        labels = [(label.labeller, label.success) for label in crud.current_labels(db, trajectory_id)]
    assert labels == [(panels.signin.operator_name, True)]
    assert "Saved: trajectory" in panels.status.content
    # The chart counts it: by human labels the first trajectory is now a success, by the oracle the second.
    curves = {trace.name: list(trace.y) for trace in panels.replay.chart.figure.data}
    assert curves == {"oracle": [0, 1], "human": [1, 1]}


def test_goal_uploads_are_checked_like_the_api(view, signed_in):
    from storage import crud

    panels = signed_in.panels
    signed_in.scene.pick("knife")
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
        goals = [(goal.id, goal.kitchen, goal.target, goal.source, goal.operator) for goal in crud.list_goals(session)]
    assert goals == [(goal_id, "kitchen1", "knife", "uploaded", panels.signin.operator_name)]


def test_job_progress_bars_follow_the_job_table(view, connect):
    from storage import crud
    from storage.models import Status

    _client, session = connect()
    panels = session.panels
    with view.lab.sessions() as db:
        job_id = crud.create_job(db, "segmenter").id
        crud.update_job(db, job_id, status=Status.RUNNING, progress=0.4)
    panels.refresh_jobs()
    bar = panels._job_bars[job_id]
    assert bar.value == pytest.approx(40.0) and f"job {job_id}" in bar.label
    with view.lab.sessions() as db:
        crud.update_job(db, job_id, status=Status.FINISHED, progress=1.0)
    panels.refresh_jobs()
    assert job_id not in panels._job_bars and panels.no_jobs.visible


def test_capturing_a_goal_goes_through_the_service_behind_the_api(view, signed_in):
    from storage import crud

    panels = signed_in.panels
    signed_in.scene.pick("cabinet")
    goal_id = panels.capture_goal()
    assert goal_id is not None, panels.status.content
    with view.lab.read_sessions() as session:
        goal = crud.get_goal(session, goal_id)
        assert (goal.kitchen, goal.target, goal.source) == ("kitchen1", "cabinet", "captured")
        assert goal.operator == panels.signin.operator_name is not None
        assert goal.object_state
    assert panels.goal_image.image.shape == (128, 128, 3)
    assert f"by {panels.signin.operator_name}" in panels.status.content


def test_the_watch_list_leaves_out_the_goal_reaching_runs(view, connect):
    from server.services.runs import is_reach_run
    from storage import crud

    with view.lab.sessions() as db:
        explored = crud.create_run(db, kitchen="kitchen1", target="knife", method="alan", preset="smoke").id
        # How server.services.reach keeps a source run's trials: a companion run marked in its config.
        reach = crud.create_run(db, kitchen="kitchen1", target="knife", method="alan", preset="smoke",
                                config={"reach": {"source_run": explored}}).id
        assert is_reach_run(crud.get_run(db, reach))
    _client, session = connect()
    options = session.panels.watch.options
    assert any(option.startswith(f"#{explored} ") for option in options)
    assert not any(option.startswith(f"#{reach} ") for option in options), options


def test_the_mask_preview_shows_the_picked_object_large(view, connect):
    from server.viser.scene import MASK_COLOURS, PREVIEW_SIZE

    _client, session = connect()
    session.scene.pick("pan")
    image = session.panels.camera.image
    assert image.shape == (PREVIEW_SIZE, PREVIEW_SIZE, 3) and PREVIEW_SIZE >= 3 * 128
    raw, masks = session.scene.renderer.camera(session.scene.mirror.qpos.copy(), PREVIEW_SIZE)
    picked = masks["pan"]
    assert picked.any()
    # Only the picked object is tinted: every other pixel, the other objects' masks included, is the camera's.
    others = np.zeros_like(picked)
    for label, mask in masks.items():
        if label != "pan":
            others |= mask
    assert others.any()
    np.testing.assert_array_equal(image[~picked], raw[~picked])
    changed = (image[picked] != raw[picked]).any(axis=-1)
    assert changed.mean() > 0.9
    # The tint pulls the picked pixels toward the pan's colour.
    colour = MASK_COLOURS[session.scene.labels.index("pan")]
    assert np.abs(image[picked] - colour).mean() < np.abs(raw[picked].astype(float) - colour).mean()
    # The close-up beside it is mostly the pan: its tinted pixels cover far more of it than of the full view.
    closeup = session.panels.closeup.image
    assert closeup.shape == image.shape

    def tinted(pixels):
        return (np.abs(pixels.astype(float) - colour).sum(axis=-1) < 120).mean()

    assert tinted(closeup) > 4 * tinted(image), (tinted(closeup), tinted(image))


def test_runs_started_from_the_view_are_the_signed_in_operators(view, signed_in, run_gate, monkeypatch):
    from server.jobs import JOB_KINDS
    from storage import crud

    # The exploration job is a gate: the panel, the launch service and the job manager are the real ones.
    monkeypatch.setitem(JOB_KINDS, "explore", run_gate.kind)
    view.lab.jobs.start()  # the lab behind the view serves no API here, so nothing else has started its jobs
    try:
        panels = signed_in.panels
        signed_in.scene.pick("cabinet")
        panels.preset.value = "smoke"
        run_ids = panels.start_runs()
        assert len(run_ids) == 1, panels.status.content
        assert f"as {panels.signin.operator_name}" in panels.status.content
        with view.lab.read_sessions() as session:
            run = crud.get_run(session, run_ids[0])
            (job,) = crud.list_jobs(session, run_id=run.id)
            assert run.operator == job.operator == panels.signin.operator_name is not None
    finally:
        run_gate.release.set()
        view.lab.jobs.shutdown(timeout=30)
