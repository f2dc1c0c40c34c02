"""A few real kitchen trajectories for the model tests: expert and random actions, sim-truth change labels."""

from __future__ import annotations

import numpy as np


def kitchen_trajectories(count: int, steps: int, image_size: int = 64, seed: int = 0,
                         kitchen: str = "kitchen1", target: str = "cabinet") -> dict[str, np.ndarray]:
    """``count`` trajectories, alternating the scripted expert and uniform random actions, stacked
    time-major like ``ReplaySource.sample``; change is the simulator's truth of c_t = f_c(x_t, x_0)."""
    from core.change.ground_truth import Episode, TruthConfig, truth_cells
    from core.kitchen import AlanKitchenEnv, layout
    from core.kitchen.experts import expert_policy

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=image_size, episode_length=steps)
    rng = np.random.default_rng(seed)
    frames, actions, changes = [], [], []
    for number in range(count):
        observation, info = env.reset(seed=seed + number)
        policy = expert_policy(env) if number % 2 == 0 else None
        rendered, taken = [], []
        states = {label: [] for label in env.objects.labels}
        for t in range(steps + 1):
            view = env.render_camera(env.policy_camera, segmentation=True)
            rendered.append(view)
            for label, state in env.objects.split(env.objects.object_state(env.data)).items():
                states[label].append(state.copy())
            if t == steps:
                break
            if policy is not None:
                action = np.asarray(policy(observation, info), dtype=np.float32)
            else:
                action = rng.uniform(-1, 1, 7).astype(np.float32)
            observation, _, _, _, info = env.step(action)
            taken.append(action)
        episode = Episode(
            kind="expert", kitchen=kitchen, target=target,
            frames=np.stack([view["rgb"] for view in rendered]),
            segmentation=np.stack([view["segmentation"] for view in rendered]),
            robot_geoms=np.asarray(env.objects.robot_geoms),
            object_geoms={label: np.asarray(env.objects.geoms[label]) for label in env.objects.labels},
            object_states={label: np.stack(values) for label, values in states.items()},
            kinds={label: layout.OBJECTS[label].kind for label in env.objects.labels},
        )
        frames.append(episode.frames)
        actions.append(np.stack(taken))
        changes.append(truth_cells(episode, TruthConfig()).astype(np.float32))
    env.close()
    return {"frames": np.stack(frames, 1), "actions": np.stack(actions, 1), "change": np.stack(changes, 1)}
