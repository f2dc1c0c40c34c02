"""A real lab with its Viser view on a free port, and headless browsers that connect to it (each gets its own session)."""

from __future__ import annotations

import time

import pytest

from benchmarks.live import free_port
from benchmarks.viser_client import HeadlessClient, wait_for_session


def wait(predicate, timeout: float, what: str, state=lambda: ""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what} {state()}")


@pytest.fixture(scope="module")
def view(tmp_path_factory):
    from server.lab import Lab
    from server.settings import Settings
    from server.viser.view import ViewRates, ViserView

    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), viser_port=free_port(), max_upload_bytes=200_000)
    lab = Lab.open(settings)
    view = ViserView(settings, lab, rates=ViewRates(pose_hz=20.0, poll_seconds=0.2))
    view.start()
    wait(lambda: view.status != "starting", 180, "the view to be built")
    assert view.status == "ready", view.status
    yield view
    view.stop()
    lab.close()


@pytest.fixture
def connect(view):
    """``connect()`` opens a headless browser on the view and returns (its client, its ``ClientSession``)."""
    clients: list[HeadlessClient] = []

    def open_one(headers: dict[str, str] | None = None):
        before = set(view.sessions)
        client = HeadlessClient(view.settings.viser_port, headers=headers)
        clients.append(client)
        return client, wait_for_session(view, before)

    yield open_one
    for client in clients:
        client.close()


@pytest.fixture
def operator_token(view):
    """``operator_token(name)``: a new operator of the view's lab and their token (as ``alan operator add``)."""
    from server.auth import add_operator

    def make(name: str) -> str:
        with view.lab.sessions() as session:
            return add_operator(session, name)[1]

    return make


def sign_in(session, token: str) -> None:
    """Type ``token`` into the session's panel and press *Sign in*, as the browser's events do."""
    signin = session.panels.signin
    signin.token.value = token
    signin.sign_in_button.value = True
