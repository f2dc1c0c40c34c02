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
