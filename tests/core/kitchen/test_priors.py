"""Visual priors: detector masks, back-projection to world points, and the reset target they give."""

from __future__ import annotations

import numpy as np
import pytest

from core.kitchen import layout, priors
from core.kitchen.render import CameraIntrinsics

from .conftest import SETTINGS


def test_mask_to_point_cloud_inverts_a_pinhole_projection():
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # looks along +y, image y down
    intrinsics = CameraIntrinsics(50.0, 50.0, 15.5, 11.5, np.array([1.0, 2.0, 3.0]), rotation)
    depth = np.full((24, 32), 2.0, dtype=np.float32)
    mask = np.zeros((24, 32), dtype=bool)
    mask[11:13, 15:17] = True
    points = priors.mask_to_point_cloud(mask, depth, intrinsics)
    assert points.shape == (4, 3)
    np.testing.assert_allclose(points.mean(axis=0), [1.0, 4.0, 3.0], atol=1e-6)
    corner = np.zeros_like(mask)
    corner[0, 0] = True
    expected = np.array([1.0 - 15.5 / 50 * 2, 4.0, 3.0 + 11.5 / 50 * 2])
    np.testing.assert_allclose(priors.mask_to_point_cloud(corner, depth, intrinsics)[0], expected, atol=1e-6)


def test_back_projected_masks_land_on_the_objects(kitchen_envs):
    env = kitchen_envs("kitchen1", "knife")
    env.reset(seed=0)
    frame = env.render_camera(env.policy_camera, size=96, depth=True)
    intrinsics = env.camera_intrinsics(env.policy_camera, size=96)
    masks = env.object_masks(env.policy_camera, size=96, part="prior")
    for label in ("knife", "pan"):
        points = priors.mask_to_point_cloud(masks[label], frame["depth"], intrinsics)
        distance = np.linalg.norm(points - env.part_position(label), axis=1)
        assert len(points) > 3 and np.median(distance) < 0.06, (label, np.median(distance))


def test_sim_detector_speaks_the_detector_protocol(kitchen_envs):
    env = kitchen_envs("kitchen2", "shelf")
    env.reset(seed=0)
    detector: priors.ObjectDetector = priors.SimObjectDetector(env.objects)
    found = detector.detect(env.camera_frame(env.policy_camera, size=80))
    assert sorted(label for label, _ in found) == sorted(layout.KITCHENS["kitchen2"])
    assert all(mask.shape == (80, 80) and mask.dtype == bool for _, mask in found)


@pytest.mark.parametrize("kitchen, target", SETTINGS)
def test_reset_lands_at_the_chosen_mask(kitchen_envs, kitchen, target):
    env = kitchen_envs(kitchen, target)
    _, info = env.reset(seed=0)
    truth = env.part_position(target)
    assert np.linalg.norm(env.prior_target.centre - truth) < 0.03, (env.prior_target.centre, truth)
    assert np.linalg.norm(env.ee_position() - info["reset_target"]) < 0.02
    standoff = np.linalg.norm(layout.OBJECTS[target].standoff)
    assert abs(np.linalg.norm(env.ee_position() - truth) - standoff) < 0.04
    _, again = env.reset()
    assert 0 < np.abs(again["reset_target"] - info["reset_target"]).max() <= 2 * env.prior_config.jitter


def test_reset_follows_an_object_that_moved(kitchen_envs):
    env = kitchen_envs("kitchen2", "pot")
    _, first = env.reset(seed=0)
    pot = env.objects.qpos_slices[env.objects.labels.index("pot")]
    env.data.qpos[pot.start:pot.start + 2] += [-0.12, 0.05]  # pushed aside during the last trajectory
    _, moved = env.reset()
    shift = np.asarray(moved["reset_target"]) - np.asarray(first["reset_target"])
    assert np.allclose(shift[:2], [-0.12, 0.05], atol=3 * env.prior_config.jitter + 0.01), shift
    assert np.linalg.norm(env.ee_position() - moved["reset_target"]) < 0.02


def test_reset_near_an_opened_door_leaves_it_where_it_was(kitchen_envs):
    env = kitchen_envs("kitchen1", "cabinet")
    env.reset(seed=0)
    door = env.objects.qpos_slices[0]
    env.data.qpos[door] = 0.9
    env.reset()
    assert env.data.qpos[door][0] == pytest.approx(0.9, abs=0.005)
    # the handle moved ~0.3 m with the door; the re-detected centre follows it (seen partly, from the side)
    assert np.linalg.norm(env.prior_target.centre - env.part_position("cabinet")) < 0.08
    assert np.linalg.norm(env.ee_position() - env.part_position("cabinet")) < 0.15
