"""The Viser view's kitchen scene without a browser: picking by click, the prior, the mirror, the overlay."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.live import free_port


def test_overlay_tints_only_masked_pixels_and_the_picked_object_more():
    from server.viser.scene import overlay_masks

    rgb = np.full((4, 4, 3), 100, dtype=np.uint8)
    first = np.zeros((4, 4), dtype=bool)
    first[0, 0] = True
    second = np.zeros((4, 4), dtype=bool)
    second[3, 3] = True
    image = overlay_masks(rgb, {"a": first, "b": second}, ("a", "b"), picked="b")
    untouched = ~(first | second)
    assert (image[untouched] == 100).all()
    assert not (image[0, 0] == 100).all() and not (image[3, 3] == 100).all()
    # The picked object's tint is stronger: farther from the original pixel.
    assert np.abs(image[3, 3].astype(int) - 100).sum() > np.abs(image[0, 0].astype(int) - 100).sum() * 1.5


@pytest.fixture(scope="module")
def scene():
    import viser

    from server.viser.scene import KitchenScene

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    picks: list[str] = []
    kitchen = KitchenScene(server, "kitchen1", on_pick=picks.append)
    kitchen.picks = picks
    yield kitchen
    kitchen.remove()
    server.stop()


def test_clicking_an_object_mesh_picks_it_and_shows_its_prior(scene):
    from core.kitchen.priors import PriorConfig, locate

    def kitchen_prior(label):
        return locate(scene.env.prior_frames(PriorConfig()), label, scene.env.detector)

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
        part = scene.env.part_position(label)
        assert np.linalg.norm(points.mean(axis=0) - part) < 0.08, (label, points.mean(axis=0), part)
        prior = scene.call(kitchen_prior, label)
        target = np.asarray(scene.prior_nodes[1].position)
        np.testing.assert_allclose(target, prior.centre + prior.standoff, atol=1e-4)


def _random_steps(env, seed: int, steps: int) -> dict:
    _, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        _, _, _, _, info = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
    return info


def test_the_mirror_follows_stored_records(scene):
    env = scene.env
    # The scene's env renders on the scene's render thread (EGL contexts are per thread).
    info = scene.call(_random_steps, env, 3, 4)
    scene.show_record(info["proprio"], info["object_state"])
    # Stored records are float32: the mirror matches the simulation to that precision.
    np.testing.assert_allclose(scene.mirror.qpos[env.ik.qpos_index], env.data.qpos[env.ik.qpos_index], atol=1e-5)
    for label, part in env.objects.split(env.objects.object_state(env.data)).items():
        index = env.objects.labels.index(label)
        np.testing.assert_allclose(scene.mirror.qpos[env.objects.qpos_slices[index]], part, atol=1e-5)
    np.testing.assert_allclose(scene.mirror.xpos, env.data.xpos, atol=2e-3)


def test_the_camera_image_shows_the_detected_masks(scene):
    scene.pick("cabinet")
    raw, masks = scene.call(scene._camera)
    image = scene.camera_image()
    assert image.shape == raw.shape and image.dtype == np.uint8
    covered = np.zeros(raw.shape[:2], dtype=bool)
    for mask in masks.values():
        covered |= mask
    assert covered.any()
    assert (image[~covered] == raw[~covered]).all()
    assert (image[covered] != raw[covered]).any(axis=-1).mean() > 0.9
