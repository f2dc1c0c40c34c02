"""Contact and motion readings of the target: what exploration's instrumentation reports per trajectory."""

from __future__ import annotations

import numpy as np

from core.kitchen import AlanKitchenEnv
from core.kitchen.experts import expert_policy


def test_contact_is_seen_when_the_expert_grasps_the_cabinet_handle():
    env = AlanKitchenEnv("kitchen1", "cabinet", image_size=32)
    _, info = env.reset(seed=0)
    assert not env.objects.in_contact(env.data, "cabinet"), "the reset must not start in contact"
    assert not info["contact"]
    policy, touched, states = expert_policy(env), False, [info["object_state"]]
    for _ in range(10):
        info = env.advance(policy(None, info))
        touched = touched or info["contact"]
        states.append(info["object_state"])
    assert touched
    opened = env.objects.max_motion("cabinet", np.stack(states))
    assert opened > 0.1, opened  # radians: the expert pulls the door open
    env.close()


def test_a_latched_gripper_holds_between_the_deadband_and_a_plain_one_follows_the_sign():
    from core.kitchen.controller import ControllerConfig

    latched = AlanKitchenEnv("kitchen1", "knife", image_size=32, controller=ControllerConfig(gripper_deadband=0.5))
    plain = AlanKitchenEnv("kitchen1", "knife", image_size=32)
    for env in (latched, plain):
        env.reset(seed=0)
    still = np.zeros(7, np.float32)
    commands = [0.9, 0.2, -0.2, -0.9, 0.3]
    seen = {"latched": [], "plain": []}
    for command in commands:
        still[6] = command
        for name, env in (("latched", latched), ("plain", plain)):
            seen[name].append(bool(env.advance(still)["gripper_closed"]))
    assert seen["latched"] == [True, True, True, False, False]
    assert seen["plain"] == [True, True, False, False, True]
    latched.close()
    plain.close()


def test_object_motions_read_every_object_from_the_states_alone_and_agree_with_the_scene():
    import pytest

    from core.kitchen import layout

    env = AlanKitchenEnv("kitchen1", "cabinet", image_size=32)
    _, info = env.reset(seed=0)
    start = info["object_state"].astype(np.float64)
    parts = env.objects.split(start.astype(np.float32))
    assert list(parts) == ["cabinet", "knife", "pan"]
    # The cabinet door turned 0.015 rad (under its tolerance), the knife slid 3 cm, the pan rose 4 mm (settling).
    later = start.copy()
    later[0] += 0.015
    later[1:4] += (0.03, 0.0, 0.0)
    later[8 + 2] += 0.004
    states = np.stack([start, later, start])
    motions = layout.object_motions("kitchen1", states)
    assert motions == pytest.approx({"cabinet": 0.015, "knife": 0.03, "pan": 0.004}, abs=1e-6)
    for label in motions:
        assert motions[label] == pytest.approx(env.objects.max_motion(label, states.astype(np.float32)), abs=1e-5)
    assert [label for label, motion in motions.items() if layout.moved(label, motion)] == ["knife"]
    with pytest.raises(ValueError, match="kitchen2"):
        layout.object_motions("kitchen2", states[:, :8])
    env.close()
