"""The Viser view's kitchen scene without a browser: picking by click, the prior, the mirror, the overlay."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.live import free_port


def test_the_preview_tints_and_outlines_only_the_picked_mask():
    from server.viser.scene import mask_preview

    rgb = np.full((6, 6, 3), 100, dtype=np.uint8)
    mask = np.zeros((6, 6), dtype=bool)
    mask[1:5, 1:5] = True
    colour = np.array([230.0, 57.0, 70.0], dtype=np.float32)
    image = mask_preview(rgb, mask, colour)
    assert (image[~mask] == 100).all()
    # The mask's border is white, its inside pulled toward the colour.
    border = mask.copy()
    border[2:4, 2:4] = False
    assert (image[border] == 255).all()
    np.testing.assert_allclose(image[2:4, 2:4].reshape(-1, 3), np.tile(0.45 * 100 + 0.55 * colour, (4, 1)), atol=1)
    # No picked mask (or an empty one): the camera image as it is.
    assert (mask_preview(rgb, None, colour) == rgb).all()
    assert (mask_preview(rgb, np.zeros((6, 6), dtype=bool), colour) == rgb).all()


def test_the_closeup_frames_the_mask_large():
    from server.viser.scene import mask_closeup

    image = np.zeros((100, 100, 3), dtype=np.uint8)
    mask = np.zeros((100, 100), dtype=bool)
    mask[40:50, 60:65] = True
    image[mask] = 255
    closeup = mask_closeup(image, mask, size=200, least=20)
    # A 10 x 5 mask in a 20-pixel square crop, shown at 200: the mask now spans about half the close-up.
    bright = closeup[..., 0] > 128
    rows, cols = np.nonzero(bright)
    assert closeup.shape == (200, 200, 3)
    assert 90 <= np.ptp(rows) + 1 <= 110 and 40 <= np.ptp(cols) + 1 <= 60, (np.ptp(rows), np.ptp(cols))
    # Near the image's edge the crop stays inside the image; without a mask the whole image is shown.
    edge = np.zeros((100, 100), dtype=bool)
    edge[0:3, 97:100] = True
    assert mask_closeup(image, edge, size=50, least=20).shape == (50, 50, 3)
    assert mask_closeup(image, None, size=50).shape == (50, 50, 3)


@pytest.fixture(scope="module")
def scene():
    import viser

    from server.viser.scene import KitchenRenderer, KitchenScene

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    picks: list[str] = []
    renderer = KitchenRenderer("kitchen1")
    # Shown to every browser of the server (the view gives each browser its own, on its client handle).
    kitchen = KitchenScene(server, renderer, on_pick=picks.append)
    kitchen.picks = picks
    yield kitchen
    kitchen.remove()
    server.stop()
    renderer.close()


def test_clicking_an_object_mesh_picks_it_and_shows_its_prior(scene):
    from core.kitchen.priors import PriorConfig, locate

    env = scene.renderer.env

    def kitchen_prior(label):
        return locate(env.prior_frames(PriorConfig()), label, env.detector)

    for label in scene.labels:
        handles = scene.pick_handles[label]
        assert handles, label
        # What viser runs when the browser reports a click on that mesh.
        handles[0]._impl.click_cb[0].callback(None)
        assert scene.picked == label and scene.picks[-1] == label
        names = {node.name for node in scene.prior_nodes}
        assert names == {"/prior/points", "/prior/reset_target", "/prior/reset_label"}, names
        points = scene.prior_nodes[0].points
        assert points.ndim == 2 and points.shape[1] == 3 and len(points) > 0
        # The cloud sits on the object's prior part, and the target is the kitchen's own reset target.
        part = env.part_position(label)
        assert np.linalg.norm(points.mean(axis=0) - part) < 0.08, (label, points.mean(axis=0), part)
        prior = scene.renderer.call(kitchen_prior, label)
        target = np.asarray(scene.prior_nodes[1].position)
        np.testing.assert_allclose(target, prior.centre + prior.standoff, atol=1e-4)


def _random_steps(env, seed: int, steps: int) -> dict:
    _, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        _, _, _, _, info = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
    return info


def test_the_mirror_follows_stored_records(scene):
    env = scene.renderer.env
    # The kitchen's env renders on its renderer's thread (EGL contexts are per thread).
    info = scene.renderer.call(_random_steps, env, 3, 4)
    scene.show_record(info["proprio"], info["object_state"])
    # Stored records are float32: the mirror matches the simulation to that precision.
    np.testing.assert_allclose(scene.mirror.qpos[env.ik.qpos_index], env.data.qpos[env.ik.qpos_index], atol=1e-5)
    for label, part in env.objects.split(env.objects.object_state(env.data)).items():
        index = env.objects.labels.index(label)
        np.testing.assert_allclose(scene.mirror.qpos[env.objects.qpos_slices[index]], part, atol=1e-5)
    np.testing.assert_allclose(scene.mirror.xpos, env.data.xpos, atol=2e-3)


def test_the_camera_image_shows_the_picked_mask_as_the_detector_finds_it(scene):
    from server.viser.scene import PREVIEW_SIZE

    scene.pick("cabinet")
    raw, masks = scene.renderer.camera(scene.mirror.qpos.copy(), PREVIEW_SIZE)
    image, closeup = scene.camera_image()
    assert image.shape == closeup.shape == raw.shape == (PREVIEW_SIZE, PREVIEW_SIZE, 3) and image.dtype == np.uint8
    picked = masks["cabinet"]
    assert picked.any()
    assert (image[~picked] == raw[~picked]).all()
    assert (image[picked] != raw[picked]).any(axis=-1).mean() > 0.9
