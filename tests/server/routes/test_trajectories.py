"""``/api/trajectories``: filters, details, frames, change images and overlays, animations."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from ..conftest import add_run


def decode(response) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(response.content)))


def test_list_with_filters(client, lab, auth):
    alan, alan_ids = add_run(lab, method="alan", successes=(True, False, True))
    ec, ec_ids = add_run(lab, method="ec", successes=(False,))
    everything = client.get("/api/trajectories").json()
    assert everything["total"] == 4 and [t["id"] for t in everything["items"]] == alan_ids + ec_ids
    assert everything["items"][0]["method"] == "alan" and everything["items"][0]["my_label"] is None
    by_run = client.get("/api/trajectories", params={"run_id": ec.id}).json()
    assert [t["id"] for t in by_run["items"]] == ec_ids
    by_method = client.get("/api/trajectories", params={"method": "alan", "success": True}).json()
    assert [t["id"] for t in by_method["items"]] == [alan_ids[0], alan_ids[2]]
    page = client.get("/api/trajectories", params={"limit": 2, "offset": 1}).json()
    assert page["total"] == 4 and [t["id"] for t in page["items"]] == alan_ids[1:3]

    client.put(f"/api/trajectories/{alan_ids[1]}/label", json={"success": True}, headers=auth)
    mine = client.get("/api/trajectories", params={"labelled": True}, headers=auth).json()
    assert [t["id"] for t in mine["items"]] == [alan_ids[1]]
    assert mine["items"][0]["my_label"]["success"] is True and mine["items"][0]["labels"] == 1
    todo = client.get("/api/trajectories", params={"labelled": False, "run_id": alan.id}, headers=auth).json()
    assert [t["id"] for t in todo["items"]] == [alan_ids[0], alan_ids[2]]


def test_list_rejects_bad_filters(client):
    for params in ({"limit": 0}, {"limit": 5000}, {"offset": -1}, {"method": "x"}, {"success": "maybe"},
                   {"order": "random"}):
        assert client.get("/api/trajectories", params=params).status_code == 422, params


def test_detail(client, lab):
    _, ids = add_run(lab, successes=(True,))
    detail = client.get(f"/api/trajectories/{ids[0]}").json()
    assert detail["success"] is True and detail["event"] == "opened" and detail["length"] == 4
    assert len(detail["change_sum"]) == 5 and len(detail["predicted_reward"]) == 4
    assert detail["all_labels"] == []
    assert client.get("/api/trajectories/999").status_code == 404


def test_frames_and_change_images(client, lab):
    run, ids = add_run(lab, successes=(False,))
    record = lab.store.get(ids[0])
    frame = client.get(f"/api/trajectories/{ids[0]}/frames/2.png")
    assert frame.status_code == 200 and frame.headers["content-type"] == "image/png"
    np.testing.assert_array_equal(decode(frame), record.frames[2])
    change = decode(client.get(f"/api/trajectories/{ids[0]}/change/3.png"))
    assert change.shape == (16, 16)
    np.testing.assert_array_equal(change[::2, ::2] > 0, record.change[3])
    overlay = client.get(f"/api/trajectories/{ids[0]}/change/3/overlay.png")
    assert overlay.status_code == 200 and decode(overlay).shape[:2] == (16, 16)
    assert client.get(f"/api/trajectories/{ids[0]}/frames/-1.png").status_code == 422
    for path in ("frames/5.png", "change/9.png", "change/9/overlay.png"):
        response = client.get(f"/api/trajectories/{ids[0]}/{path}")
        assert response.status_code == 404, path
    assert client.get("/api/trajectories/999/frames/0.png").status_code == 404
    assert client.get(f"/api/trajectories/{ids[0]}/frames/x.png").status_code == 422


def test_animations(client, lab):
    _, ids = add_run(lab, successes=(False,))
    gif = client.get(f"/api/trajectories/{ids[0]}/animation.gif", params={"fps": 10})
    assert gif.status_code == 200 and gif.headers["content-type"] == "image/gif"
    image = Image.open(io.BytesIO(gif.content))
    assert image.n_frames == 5 and image.size == (16, 16)
    mp4 = client.get(f"/api/trajectories/{ids[0]}/animation.mp4")
    assert mp4.status_code == 200 and mp4.headers["content-type"] == "video/mp4"
    assert mp4.content[4:8] == b"ftyp"
    assert client.get(f"/api/trajectories/{ids[0]}/animation.gif", params={"fps": 0}).status_code == 422
    # A rate the writers cannot honour (found by the fuzz test: OpenCV refused fps=3e-61 with a 500).
    for kind in ("gif", "mp4"):
        url = f"/api/trajectories/{ids[0]}/animation.{kind}"
        assert client.get(url, params={"fps": 3e-61}).status_code == 422
        assert client.get(url, params={"fps": 61}).status_code == 422
        assert client.get(url, params={"fps": 0.5}).status_code == 200
    assert client.get("/api/trajectories/999/animation.mp4").status_code == 404
