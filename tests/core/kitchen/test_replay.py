"""Re-rendering stored steps: a step posed from its record looks like the kitchen did at that step."""

from __future__ import annotations

import numpy as np

from core.kitchen import AlanKitchenEnv
from core.kitchen.replay import RecordRenderer


def test_a_record_renders_as_the_kitchen_looked():
    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet")
    _, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    records, views = [], []
    for _ in range(6):
        _, _, _, _, info = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        records.append((info["proprio"], info["object_state"]))
        views.append(env.render_camera(env.policy_camera, size=96)["rgb"])
    renderer = RecordRenderer("kitchen1")
    try:
        assert renderer.policy_camera == env.policy_camera
        for (proprio, object_state), seen in zip(records, views, strict=True):
            rebuilt = renderer.render(proprio, object_state, env.policy_camera, 96)
            assert rebuilt.shape == (96, 96, 3) and rebuilt.dtype == np.uint8
            assert np.abs(rebuilt.astype(int) - seen.astype(int)).mean() < 2.0
        # The arm moved between the first and the last step, and the renders show it.
        first = renderer.render(*records[0], env.policy_camera, 96).astype(int)
        last = renderer.render(*records[-1], env.policy_camera, 96).astype(int)
        assert np.abs(first - last).mean() > 2.0
        big = renderer.render(*records[-1], "left", 256)
        assert big.shape == (256, 256, 3)
    finally:
        renderer.close()
        env.close()
