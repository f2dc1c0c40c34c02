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
    detector: priors.ObjectDetector = priors.SimObjectDetector(env)
    rgb = env.render_camera(env.policy_camera, size=80)["rgb"]
    found = detector.detect(rgb)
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
