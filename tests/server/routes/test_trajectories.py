"""``/api/trajectories``: filters, details, frames, change images and overlays, animations."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from core.kitchen import AlanKitchenEnv
from core.types import Trajectory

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


def kitchen_trajectory(steps: int = 3) -> Trajectory:
    """A short trajectory of random actions in kitchen1, with a change image that marks one corner."""
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet")
    try:
        observation, info = env.reset(seed=1)
        frames, proprio, object_state, actions = [observation], [info["proprio"]], [info["object_state"]], []
        rng = np.random.default_rng(2)
        for _ in range(steps):
            action = rng.uniform(-1, 1, 7).astype(np.float32)
            observation, _, _, _, info = env.step(action)
            frames.append(observation)
            proprio.append(info["proprio"])
            object_state.append(info["object_state"])
            actions.append(action)
    finally:
        env.close()
    change = np.zeros((steps + 1, 32, 32), dtype=bool)
    change[1:, :8, :8] = True
    return Trajectory(frames=np.stack(frames), actions=np.stack(actions), proprio=np.stack(proprio).astype(np.float32),
                      change=change, change_sum=change.sum(axis=(1, 2)).astype(np.float32),
                      object_state=np.stack(object_state).astype(np.float32))


def test_frames_re_rendered_for_people_and_cached(client, lab, settings):
    run, _ = add_run(lab, successes=())
    trajectory_id = lab.store.append(run.id, 0, kitchen_trajectory())
    response = client.get(f"/api/trajectories/{trajectory_id}/render/2.png", params={"size": 256})
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    rendered = decode(response)
    assert rendered.shape == (256, 256, 3)
    # Every step was rendered at once and cached on disk, and the cache is what is served.
    cached = sorted(path.name for path in (settings.data_dir / "cache" / "renders" / str(trajectory_id)).iterdir())
    assert cached == [f"right-256-{t:03d}.png" for t in range(4)]
    assert client.get(f"/api/trajectories/{trajectory_id}/render/2.png", params={"size": 256}).content == response.content
    # The re-render shows the step as the policy saw it, larger.
    small = np.asarray(Image.fromarray(rendered).resize((128, 128), Image.Resampling.BILINEAR), dtype=int)
    assert np.abs(small - lab.store.get(trajectory_id).frames[2].astype(int)).mean() < 25
    assert decode(client.get(f"/api/trajectories/{trajectory_id}/render/0.png", params={"camera": "left"})).shape == (384, 384, 3)

    bad_camera = client.get(f"/api/trajectories/{trajectory_id}/render/0.png", params={"camera": "roof"})
    assert bad_camera.status_code == 422 and bad_camera.json()["detail"] == "kitchen1 has the cameras left, right, not 'roof'"
    assert client.get(f"/api/trajectories/{trajectory_id}/render/9.png").status_code == 404
    assert client.get(f"/api/trajectories/{trajectory_id}/render/0.png", params={"size": 4000}).status_code == 422
    assert client.get("/api/trajectories/999/render/0.png").status_code == 404
    # A record that does not fit the kitchen's scene (here a synthetic one) is refused in words, not a 500.
    _, synthetic = add_run(lab, successes=(False,))
    for path in (f"/api/trajectories/{synthetic[0]}/render/1.png", f"/api/trajectories/{synthetic[0]}/change/1/heat.png"):
        misfit = client.get(path)
        assert misfit.status_code == 422, path
        assert misfit.json()["detail"] == (f"trajectory {synthetic[0]} cannot be re-rendered: its record (proprioception of 9 "
                                           "values, object state of 3) does not fit kitchen1's scene (at least 15 and exactly 15)")


def test_change_heat_map_blends_over_the_re_render(client, lab):
    run, _ = add_run(lab, successes=())
    trajectory_id = lab.store.append(run.id, 0, kitchen_trajectory())
    base = decode(client.get(f"/api/trajectories/{trajectory_id}/render/1.png", params={"size": 128})).astype(int)
    heat = decode(client.get(f"/api/trajectories/{trajectory_id}/change/1/heat.png", params={"size": 128})).astype(int)
    assert heat.shape == (128, 128, 3)
    # The changed corner is tinted, the far corner is the frame as rendered.
    assert np.abs(heat[:24, :24] - base[:24, :24]).mean() > 30
    assert np.abs(heat[-48:, -48:] - base[-48:, -48:]).max() <= 1
    unchanged = decode(client.get(f"/api/trajectories/{trajectory_id}/change/0/heat.png", params={"size": 128})).astype(int)
    assert np.array_equal(unchanged, decode(client.get(f"/api/trajectories/{trajectory_id}/render/0.png", params={"size": 128})))
