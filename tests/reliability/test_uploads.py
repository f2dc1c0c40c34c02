"""Bad goal uploads through the HTTP API (a live server, whose memory is watched) and the Viser upload path."""

from __future__ import annotations

import io
import types

import httpx
import numpy as np
import pytest
from PIL import Image

from benchmarks.live import LiveServer
from server.auth import add_operator
from server.lab import Lab
from server.settings import Settings
from server.viser.panels import OperatorPanels
from storage.models import Goal

from .uploads import bad_uploads, converted_uploads, encode, multipart_stream

HUGE_BODY = 100 * 1024 * 1024
RSS_MARGIN = 64 * 1024 * 1024
"""How much the server's resident memory may grow over all the bad uploads (a 100 MB body and a
1.2-gigapixel PNG among them): neither may be buffered or decoded."""

FIGURES: dict[str, int] = {}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    server = LiveServer(tmp_path_factory.mktemp("uploads") / "lab").start()
    yield server
    server.stop()


def upload(server: LiveServer, filename: str, content: bytes, content_type: str) -> httpx.Response:
    files = {"file": (filename, content, content_type)}
    return server.client.post("/goals", files=files, data={"kitchen": "kitchen1", "target": "cabinet"})


def goal_count(server: LiveServer) -> int:
    return len(server.client.get("/goals").json())


def stored_image(server: LiveServer, goal_id: int) -> np.ndarray:
    image = Image.open(io.BytesIO(server.client.get(f"/goals/{goal_id}/image.png").content))
    assert image.format == "PNG" and image.mode == "RGB", (image.format, image.mode)
    return np.asarray(image)


def check_converted(name: str, image: np.ndarray) -> None:
    """What a lab stores for an image it converts: policy-size RGB, its content kept."""
    assert image.shape == (128, 128, 3) and image.dtype == np.uint8, (name, image.shape)
    if name == "16-bit PNG":
        # A black-to-white ramp stays a ramp (Pillow's plain conversion clipped it to white).
        assert image[:8].mean() < 40 and image[-8:].mean() > 215 and 100 < image.mean() < 155, image.mean()
    if name == "RGBA PNG":
        # Alpha ramps from transparent (top) to opaque (bottom); transparent reads black.
        assert image[:4].mean() < 20 and image[-4:].mean() > 80, (image[:4].mean(), image[-4:].mean())


def test_bad_uploads_are_refused_with_a_message_and_nothing_is_stored(server):
    warm = upload(server, "warm.png", encode(Image.new("RGB", (64, 64), (10, 200, 30)), "PNG"), "image/png")
    assert warm.status_code == 201, warm.text
    before, rss_before = goal_count(server), server.rss_bytes()
    for case in bad_uploads():
        response = upload(server, case.filename, case.content, case.content_type)
        assert response.status_code == case.status, (case.name, response.status_code, response.text)
        detail = response.json()["detail"]
        assert isinstance(detail, str) and len(detail) > 10, (case.name, detail)
    huge = server.client.post(
        "/goals", content=multipart_stream(HUGE_BODY),
        headers={"Content-Type": "multipart/form-data; boundary=alanboundary"},
    )
    # Refused by the app's body limit while it streams in (FastAPI's own message: "Content Too Large").
    assert huge.status_code == 413 and huge.json()["detail"], (huge.status_code, huge.text)
    rss_after = server.rss_bytes()
    FIGURES.update(rss_before=rss_before, rss_after=rss_after)
    print(f"server RSS before the bad uploads {rss_before / 2**20:.1f} MiB, after {rss_after / 2**20:.1f} MiB")
    assert goal_count(server) == before, "a refused upload was stored"
    assert rss_after - rss_before < RSS_MARGIN, (rss_before, rss_after)
    assert server.client.get("/health").status_code == 200


def test_cmyk_16_bit_and_alpha_are_stored_as_policy_size_rgb(server):
    for case in converted_uploads():
        response = upload(server, case.filename, case.content, case.content_type)
        assert response.status_code == case.status, (case.name, response.text)
        check_converted(case.name, stored_image(server, response.json()["id"]))


@pytest.fixture
def viser_panels(tmp_path):
    """The Viser goal panel's upload handler over a real lab, with the GUI widgets it writes to
    replaced by plain attributes (building the Viser scene takes minutes on these machines)."""
    lab = Lab.open(Settings(data_dir=tmp_path, viser_enabled=False))
    messages: list[str] = []
    panel = types.SimpleNamespace(
        lab=lab, view=types.SimpleNamespace(kitchen="kitchen1", picked="cabinet"), say=messages.append,
        goal_image=types.SimpleNamespace(image=None), messages=messages,
    )
    panel._goal_target = lambda: OperatorPanels._goal_target(panel)
    # Uploading needs a signed-in operator (tests/server/viser/test_signin.py checks the token itself).
    with lab.sessions() as session:
        operator, _token = add_operator(session, "uploader")
        name = operator.name
    panel.require_operator = lambda _action: name
    panel.add_goal_upload = lambda name, content: OperatorPanels.add_goal_upload(panel, name, content)
    yield panel
    lab.close()


def stored_goals(lab: Lab) -> list[Goal]:
    with lab.read_sessions() as session:
        return list(session.query(Goal).all())


def test_the_viser_upload_path_refuses_the_same_uploads(viser_panels):
    cases = [*bad_uploads()]
    for case in cases:
        assert viser_panels.add_goal_upload(case.filename, case.content) is None, case.name
        message = viser_panels.messages[-1]
        assert message.startswith(f"Goal refused ({case.status})") and len(message) > 30, (case.name, message)
    assert viser_panels.add_goal_upload("huge.png", bytes(HUGE_BODY)) is None
    assert viser_panels.messages[-1].startswith("Goal refused (413)"), viser_panels.messages[-1]
    assert stored_goals(viser_panels.lab) == []

    for case in converted_uploads():
        goal_id = viser_panels.add_goal_upload(case.filename, case.content)
        assert goal_id is not None, (case.name, viser_panels.messages[-1])
        (goal,) = [goal for goal in stored_goals(viser_panels.lab) if goal.id == goal_id]
        image = Image.open(io.BytesIO(goal.image_png))
        assert image.mode == "RGB", image.mode
        check_converted(case.name, np.asarray(image))
        assert viser_panels.goal_image.image.shape == (128, 128, 3)
    # A browser's file name is the operator's to choose; the stored name fits the column (128).
    long_name = "g" * 300 + ".png"
    goal_id = viser_panels.add_goal_upload(long_name, converted_uploads()[1].content)
    (goal,) = [goal for goal in stored_goals(viser_panels.lab) if goal.id == goal_id]
    assert goal.name == long_name[:128]
