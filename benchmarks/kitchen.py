"""Kitchen speed: step + 128² policy render of AlanKitchenEnv next to the stock FrankaKitchen MJCF's rgb_array."""

from __future__ import annotations

import time

import mujoco
import numpy as np

IMAGE_SIZE = 128
STOCK_FRAME_SKIP = 40  # FrankaKitchen-v1's control period: 40 steps of 2 ms


def _alan_rate(steps: int, kitchen: str, target: str, seed: int) -> dict[str, float]:
    from core.kitchen import AlanKitchenEnv

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=IMAGE_SIZE, episode_length=steps + 1)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env.step(np.zeros(7, dtype=np.float32))  # the first step pays for lazy set-up
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 7).astype(np.float32))
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    render_start = time.perf_counter()
    for _ in range(steps):
        env.render_camera(env.policy_camera)
    render_elapsed = time.perf_counter() - render_start
    env.close()
    return {"steps_per_s": steps / elapsed, "ms_per_step": 1000 * elapsed / steps,
            "cpu_ms_per_step": 1000 * cpu / steps, "render_ms": 1000 * render_elapsed / steps}


def _stock_rate(steps: int, seed: int) -> dict[str, float]:
    """The gymnasium-robotics kitchen MJCF, stepped at its frame skip and rendered by gymnasium's
    MujocoRenderer ('rgb_array') with the model's own visual settings (shadows, 8x multisampling)."""
    from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

    from core.kitchen.scene import stock_kitchen_path

    model = mujoco.MjModel.from_xml_path(stock_kitchen_path())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    renderer = MujocoRenderer(model, data, width=IMAGE_SIZE, height=IMAGE_SIZE)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T

    def one_step() -> None:
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, nstep=STOCK_FRAME_SKIP)
        renderer.render("rgb_array")

    one_step()
    start, cpu_start = time.perf_counter(), time.process_time()
    for _ in range(steps):
        one_step()
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    render_start = time.perf_counter()
    for _ in range(steps):
        renderer.render("rgb_array")
    render_elapsed = time.perf_counter() - render_start
    renderer.close()
    return {"steps_per_s": steps / elapsed, "ms_per_step": 1000 * elapsed / steps,
            "cpu_ms_per_step": 1000 * cpu / steps, "render_ms": 1000 * render_elapsed / steps}


def measure_env_rates(steps: int = 50, seed: int = 0, stock_steps: int | None = None) -> dict[str, float]:
    """Step + 128x128 render rates, measured in this process one after the other.

    ``kitchen/alan_<kitchen>/*``: AlanKitchenEnv.step (IK, 50 physics substeps, policy camera render);
    ``kitchen/stock_frankakitchen/*``: the FrankaKitchen-v1 MJCF stepped 40 substeps and rendered
    through gymnasium's MujocoRenderer rgb_array (its frames take seconds on a CPU, hence fewer of them:
    ``stock_steps``, default steps // 10, at least 3); ``*/render_ms`` is the render alone (wall clock);
    ``*/cpu_ms_per_step`` is this process's CPU time per step, less sensitive to a busy machine.
    """
    stock_steps = stock_steps or max(3, steps // 10)
    results: dict[str, float] = {}
    for kitchen, target in (("kitchen1", "cabinet"), ("kitchen2", "pot")):
        for name, value in _alan_rate(steps, kitchen, target, seed).items():
            results[f"kitchen/alan_{kitchen}/{name}"] = round(value, 2)
    for name, value in _stock_rate(stock_steps, seed).items():
        results[f"kitchen/stock_frankakitchen/{name}"] = round(value, 2)
    return results
