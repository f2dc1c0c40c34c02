"""Operators in the Viser view: read-only until a token works, refused tokens, attribution, revocation, one state per browser."""

from __future__ import annotations

import time

import numpy as np

from tests.server.viser.conftest import sign_in, wait


def _controls(panels) -> dict[str, bool]:
    """Which of the controls that change the lab are enabled."""
    return {
        "start run": not panels.start_button.disabled,
        "upload goal": not panels.goal_upload.disabled,
        "capture goal": not panels.goal_capture.disabled,
        "success": not panels.replay.success.disabled,
        "no success": not panels.replay.failure.disabled,
    }


def _runs(lab) -> list[int]:
    from storage import crud

    with lab.read_sessions() as session:
        return [run.id for run in crud.list_runs(session)]


def _stored_trajectory(view, lab) -> tuple[int, int]:
    """A run with one stored trajectory (a real kitchen's, random actions): (run id, trajectory id)."""
    from core.types import Trajectory
    from storage import crud

    renderer = view.renderer("kitchen1")

    def record() -> Trajectory:
        env = renderer.env
        observation, info = env.reset(seed=4)
        frames, proprio, state = [observation], [info["proprio"]], [info["object_state"]]
        for action in np.random.default_rng(4).uniform(-1, 1, (3, 7)).astype(np.float32):
            observation, _, _, _, info = env.step(action)
            frames.append(observation)
            proprio.append(info["proprio"])
            state.append(info["object_state"])
        return Trajectory(
            frames=np.stack(frames), actions=np.zeros((3, 7), np.float32), proprio=np.stack(proprio),
            change=np.zeros((4, 32, 32), bool), change_sum=np.zeros(4, np.float32), object_state=np.stack(state),
            events={"success": False, "event": None, "step": None}, phase="random",
        )

    with lab.sessions() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke").id
    lab.store.append(run_id, 0, renderer.call(record))
    with lab.read_sessions() as session:
        return run_id, crud.get_trajectory_by_index(session, run_id, 0).id


def _watch(session, run_id: int) -> None:
    panels = session.panels
    panels.refresh_runs()
    panels.watch.value = next(option for option in panels.watch.options if option.startswith(f"#{run_id} "))
    wait(lambda: panels.replay.trajectory_id is not None, 60, "the watched run's trajectory to load")


def _labels(lab, trajectory_id: int) -> list[tuple[str, bool]]:
    from storage import crud

    with lab.read_sessions() as session:
        return [(label.labeller, label.success) for label in crud.current_labels(session, trajectory_id)]


def test_the_view_is_read_only_until_a_token_is_entered(view, connect):
    client, session = connect()
    panels = session.panels
    assert session.picked == "cabinet"
    assert _controls(panels) == dict.fromkeys(_controls(panels), False)
    assert "Read-only" in panels.signin.notice.content
    assert "Sign in" in panels.run_note.content and "Sign in" in panels.goal_note.content
    # No free-text labeller any more: who labels comes from the token.
    assert not hasattr(panels.replay, "labeller")

    # A browser can send a click for a disabled button (viser does not check): the server still refuses.
    runs = _runs(view.lab)
    client.update(panels.start_button._impl.uuid, value=True)
    wait(lambda: "Read-only" in panels.status.content, 30, "the refusal", lambda: panels.status.content)
    assert "sign in with an operator token to start runs" in panels.status.content
    assert panels.start_runs() == [] and panels.capture_goal() is None
    time.sleep(0.5)
    assert _runs(view.lab) == runs


def test_a_wrong_token_is_refused_and_not_kept(view, connect, operator_token):
    operator_token("wrong-token-owner")
    _client, session = connect()
    signin = session.panels.signin
    sign_in(session, "not-a-token-of-this-lab")
    assert signin.operator_name is None and signin._token is None
    assert signin.notice.content.startswith("Sign-in refused: this token belongs to no operator")
    # The field is emptied so the rejected token is not kept in the browser either.
    assert signin.token.value == ""
    assert _controls(session.panels) == dict.fromkeys(_controls(session.panels), False)
    # An empty box says what is needed.
    sign_in(session, "   ")
    assert "an operator token is required" in signin.notice.content


def test_a_token_enables_actions_done_as_its_operator_until_it_is_revoked(view, connect, operator_token):
    from storage import crud

    lab = view.lab
    run_id, trajectory_id = _stored_trajectory(view, lab)
    token = operator_token("alice")
    _client, session = connect()
    panels = session.panels
    _watch(session, run_id)
    assert panels.replay.success.disabled

    sign_in(session, token)
    assert panels.signin.operator_name == "alice"
    assert "Signed in as **alice**" in panels.signin.notice.content
    assert panels.signin.token.value == "" and not panels.signin.token.visible and panels.signin.sign_out_button.visible
    assert _controls(panels) == dict.fromkeys(_controls(panels), True)

    # The label is stored under the token's operator, through the same crud as the API's label route.
    panels.replay.success.value = True
    assert _labels(lab, trajectory_id) == [("alice", True)]
    assert "by alice" in panels.status.content

    # Rotating the token (what `alan operator` does to revoke it) ends the session at its next action.
    with lab.sessions() as db:
        crud.rotate_token(db, "alice")
    panels.replay.failure.value = True
    assert _labels(lab, trajectory_id) == [("alice", True)]
    assert panels.signin.operator_name is None
    assert panels.signin.notice.content.startswith("Signed out: your token no longer belongs to an operator")
    assert "Read-only" in panels.status.content
    assert _controls(panels) == dict.fromkeys(_controls(panels), False)
    # ... and the old token cannot sign in again.
    sign_in(session, token)
    assert panels.signin.operator_name is None and "Sign-in refused" in panels.signin.notice.content


def test_each_browser_keeps_its_own_panel_state(view, connect, operator_token):
    lab = view.lab
    run_id, trajectory_id = _stored_trajectory(view, lab)
    token = operator_token("bob")
    first_client, first = connect()
    second_client, second = connect()
    assert first is not second and first.panels is not second.panels

    sign_in(first, token)
    _watch(first, run_id)
    first.scene.pick("knife")
    first.panels.replay.success.value = True
    assert _labels(lab, trajectory_id) == [("bob", True)]

    # The second browser sees none of it: no operator, no watched run, its own object and messages.
    assert first.watched_run == run_id and first.picked == "knife"
    assert second.watched_run is None and second.picked == "cabinet"
    assert second.panels.watch.value == "(preview)" and second.panels.replay.trajectory_id is None
    assert second.panels.signin.operator_name is None and "Read-only" in second.panels.signin.notice.content
    assert "by bob" in first.panels.status.content and "bob" not in second.panels.status.content
    assert _controls(second.panels) == dict.fromkeys(_controls(second.panels), False)
    assert first.scene.picked == "knife" and second.scene.picked == "cabinet"

    # A browser cannot press another browser's buttons: the second one's client sends a click for the
    # first one's "Success" (the ids are the first client's own), and nothing is labelled.
    second_client.update(first.panels.replay.failure._impl.uuid, value=True)
    time.sleep(1.0)
    assert _labels(lab, trajectory_id) == [("bob", True)]

    # The first client's own click goes through, as bob.
    first_client.update(first.panels.replay.failure._impl.uuid, value=True)
    wait(lambda: _labels(lab, trajectory_id) == [("bob", False)], 30, "the first browser's own click")

    # Leaving drops the session; the other browser stays.
    first_id = first.client.client_id
    first_client.close()
    wait(lambda: first_id not in view.sessions, 30, "the first browser's session to be dropped")
    assert second.client.client_id in view.sessions


def test_repeated_wrong_tokens_lock_the_browsers_address_out(view, connect, operator_token, monkeypatch):
    from server.auth import FailureLimit
    from server.viser.signin import client_address

    # A limit of its own for this test: the module's other tests sign in from the same address.
    monkeypatch.setattr(view.lab, "failures", FailureLimit(limit=3, window_s=60))
    token = operator_token("carol")
    _client, session = connect()
    signin = session.panels.signin
    address = client_address(session.client)
    assert address == "127.0.0.1", "the headless browser's websocket comes from loopback"
    for _ in range(3):
        sign_in(session, "guessing")
        assert signin.notice.content.startswith("Sign-in refused: this token belongs to no operator")
    # Past the limit even the right token is not checked, from any browser at that address ...
    _other, second = connect()
    for browser in (session, second):
        sign_in(browser, token)
        assert browser.panels.signin.operator_name is None
        assert browser.panels.signin.notice.content.startswith(
            "Sign-in refused: too many failed sign-ins from 127.0.0.1"), browser.panels.signin.notice.content
    # ... and the API's token checks from that address meet the same count.
    assert view.lab.failures.retry_after("127.0.0.1") > 0
    assert view.lab.failures.retry_after("192.0.2.7") == 0


def test_behind_a_proxy_on_loopback_the_forwarded_address_is_counted(view, connect, monkeypatch):
    from server.auth import FailureLimit
    from server.viser.signin import client_address

    monkeypatch.setattr(view.lab, "failures", FailureLimit(limit=1, window_s=60))
    # What nginx sends with `proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for` (docs/server.md).
    _client, proxied = connect({"X-Forwarded-For": "198.51.100.4, 203.0.113.9"})
    assert client_address(proxied.client) == "203.0.113.9", "the entry the proxy on loopback added"
    sign_in(proxied, "guessing")
    assert view.lab.failures.retry_after("203.0.113.9") > 0
    # A browser without the proxy's header is another address, still free to sign in.
    _direct, direct = connect()
    assert client_address(direct.client) == "127.0.0.1" and view.lab.failures.retry_after("127.0.0.1") == 0
