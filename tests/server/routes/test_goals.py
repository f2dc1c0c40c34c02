"""``/api/goals``: multipart upload with its limits and validation, capture in the simulator, list, get, image."""

from __future__ import annotations

import io
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from tests.server.conftest import lab_client


def encoded(image: np.ndarray | Image.Image, format: str = "PNG") -> bytes:
    buffer = io.BytesIO()
    (image if isinstance(image, Image.Image) else Image.fromarray(image)).save(buffer, format=format)
    return buffer.getvalue()


def upload(client, auth, data: bytes, content_type: str = "image/png", **fields):
    form = {"kitchen": "kitchen1", "target": "cabinet", **fields}
    return client.post("/api/goals", files={"file": ("goal", data, content_type)}, data=form, headers=auth)


def test_upload_crops_and_resizes_to_the_policy_size(client, auth):
    wide = np.zeros((100, 200, 3), dtype=np.uint8)
    wide[:, 50:150] = (255, 0, 0)  # the centre square is red, the margins black
    response = upload(client, auth, encoded(wide), name="red door")
    assert response.status_code == 201, response.text
    goal = response.json()
    assert (goal["kitchen"], goal["target"], goal["source"], goal["name"]) == ("kitchen1", "cabinet", "uploaded", "red door")
    image = client.get(f"/api/goals/{goal['id']}/image.png")
    assert image.status_code == 200 and image.headers["content-type"] == "image/png"
    pixels = np.asarray(Image.open(io.BytesIO(image.content)))
    assert pixels.shape == (128, 128, 3)
    assert (np.abs(pixels.astype(int) - (255, 0, 0)).max(axis=-1) < 8).all()


def test_upload_reads_jpeg_and_converts_to_rgb(client, auth):
    grey = Image.fromarray(np.full((64, 64), 128, dtype=np.uint8), mode="L")
    response = upload(client, auth, encoded(grey, "JPEG"), content_type="image/jpeg")
    assert response.status_code == 201
    pixels = np.asarray(Image.open(io.BytesIO(client.get(f"/api/goals/{response.json()['id']}/image.png").content)))
    assert pixels.shape == (128, 128, 3)


def test_upload_errors(client, auth, anonymous):
    good = encoded(np.zeros((32, 32, 3), dtype=np.uint8))
    assert upload(anonymous, {}, good).status_code == 401
    unsupported = upload(client, auth, b"hello", content_type="text/plain")
    assert unsupported.status_code == 415 and "unsupported image type" in unsupported.json()["detail"]
    corrupt = upload(client, auth, b"\x89PNG\r\n\x1a\n" + b"garbage" * 20)
    assert corrupt.status_code == 422 and "not a readable PNG" in corrupt.json()["detail"]
    mislabelled = upload(client, auth, encoded(np.zeros((32, 32, 3), dtype=np.uint8), "JPEG"))
    assert mislabelled.status_code == 422
    assert mislabelled.json()["detail"] == ("the upload is not a readable PNG image: the file is a JPEG image; "
                                            "send it with its own type, or save it as PNG")
    text = upload(client, auth, b"shopping list: eggs, flour\n" * 4)
    assert text.status_code == 422
    assert text.json()["detail"] == ("the upload is not a readable PNG image: its bytes are not an image "
                                     "(a text file or another kind of file named like one?)")
    assert upload(client, auth, b"").status_code == 422
    assert upload(client, auth, encoded(np.zeros((4, 4, 3), dtype=np.uint8))).status_code == 422
    assert upload(client, auth, good, target="fridge").status_code == 422
    assert upload(client, auth, good, kitchen="kitchen9").status_code == 422
    missing = client.post("/api/goals", data={"kitchen": "kitchen1", "target": "cabinet"}, headers=auth)
    assert missing.status_code == 422
    assert client.get("/api/goals").json() == []


def test_a_decompression_bomb_is_refused_before_decoding(client, auth):
    # 5000 x 5000 = 25 M pixels of one colour: a small file that would decode to 75 MB.
    bomb = encoded(Image.new("RGB", (5000, 5000)))
    assert len(bomb) < 1_000_000
    response = upload(client, auth, bomb)
    assert response.status_code == 413 and "pixels" in response.json()["detail"]


def test_an_upload_over_the_byte_cap_is_413(settings, auth):
    with lab_client(replace(settings, max_upload_bytes=1000)) as client:
        token = settings.token_path.read_text().strip()
        noise = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
        response = upload(client, {"Authorization": f"Bearer {token}"}, encoded(noise))
        assert response.status_code == 413 and "1000 bytes" in response.json()["detail"]
        # A body far over the cap is cut off while it streams in, before the form is parsed.
        huge = upload(client, {"Authorization": f"Bearer {token}"}, b"\0" * (2 * 1024 * 1024))
        assert huge.status_code == 413
        assert client.get("/api/goals").json() == []


def test_list_get_and_404(client, auth):
    first = upload(client, auth, encoded(np.zeros((32, 32, 3), dtype=np.uint8))).json()
    second = upload(client, auth, encoded(np.zeros((32, 32, 3), dtype=np.uint8)), kitchen="kitchen2",
                    target="fridge").json()
    assert [goal["id"] for goal in client.get("/api/goals").json()] == [second["id"], first["id"]]
    assert [goal["id"] for goal in client.get("/api/goals", params={"kitchen": "kitchen1"}).json()] == [first["id"]]
    assert client.get(f"/api/goals/{first['id']}").json() == first
    assert client.get("/api/goals/999").status_code == 404
    assert client.get("/api/goals/999/image.png").status_code == 404


def test_capture_errors(client, auth, anonymous):
    body = {"kitchen": "kitchen1", "target": "cabinet"}
    assert anonymous.post("/api/goals/capture", json=body).status_code == 401
    assert client.post("/api/goals/capture", json={**body, "target": "pot"}, headers=auth).status_code == 422
    assert client.post("/api/goals/capture", json={**body, "seed": -1}, headers=auth).status_code == 422


@pytest.mark.slow
def test_capture_in_the_simulator(client, auth):
    response = client.post("/api/goals/capture", json={"kitchen": "kitchen1", "target": "cabinet"}, headers=auth)
    assert response.status_code == 201, response.text
    goal = response.json()
    assert goal["source"] == "captured" and goal["target"] == "cabinet"
    pixels = np.asarray(Image.open(io.BytesIO(client.get(f"/api/goals/{goal['id']}/image.png").content)))
    assert pixels.shape == (128, 128, 3) and pixels.std() > 0
    with client.app.state.lab.read_sessions() as session:
        from storage import crud

        row = crud.get_goal(session, goal["id"])
        assert row.object_state and row.sim_state


def test_the_change_cells_that_phi_compares(client, auth, monkeypatch):
    """A captured open cabinet sets many change cells against a trial's start; an uploaded frame of the kitchen at
    rest (the arm elsewhere) sets almost none; the overlay is the goal image tinted where the cells are."""
    from core.kitchen import AlanKitchenEnv

    opened = client.post("/api/goals/capture", json={"kitchen": "kitchen1", "target": "cabinet"}, headers=auth).json()
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=128)
    try:
        rest, _ = env.reset(seed=7)
    finally:
        env.close()
    at_rest = upload(client, auth, encoded(rest)).json()
    open_change = client.get(f"/api/goals/{opened['id']}/change").json()
    rest_change = client.get(f"/api/goals/{at_rest['id']}/change").json()
    assert open_change["goal_id"] == opened["id"] and open_change["of"] == rest_change["of"] == 32 * 32
    assert open_change["cells"] >= 20 > 5 >= rest_change["cells"], (open_change, rest_change)
    assert open_change["image"] == f"/api/goals/{opened['id']}/change.png"
    overlay = np.asarray(Image.open(io.BytesIO(client.get(open_change["image"]).content)))
    plain = np.asarray(Image.open(io.BytesIO(client.get(f"/api/goals/{opened['id']}/image.png").content)))
    assert overlay.shape == plain.shape == (128, 128, 3)
    tinted = np.any(overlay != plain, axis=-1)
    assert 20 * 16 <= tinted.sum() <= open_change["cells"] * 16, "each changed cell tints its 4 x 4 pixels"
    assert client.get("/api/goals/999/change").status_code == 404

    from core.change import checkpoints

    monkeypatch.setattr(checkpoints, "SHIPPED_CHECKPOINT", checkpoints.model_path(client.app.state.lab.data_dir))
    unmeasured = upload(client, auth, encoded(rest)).json()
    refused = client.get(f"/api/goals/{unmeasured['id']}/change")
    assert refused.status_code == 409 and "segmenter" in refused.json()["detail"]
    assert client.get(f"/api/goals/{opened['id']}/change").json() == open_change, "measured once, then cached"
