"""Speed of the grasping world: steps/s against raw MuJoCo and gymnasium-robotics, and vision.

One process, single-threaded. Interleaved blocks of whole episodes, the same uniform random actions in
[-1, 1]^30 for all, and for the two dexvip rows the same objects and yaws (the trajectory, and so the
contacts MuJoCo solves, depends on them):
  env        the composer GraspEnvironment with state observations and every per-step quantity, resets timed
  mj_step    ``mujoco.mj_step(model, data, 5)`` on the env's own compiled model, with the actuator targets the
             env's action mapping gives, each episode's object placed by an (untimed) env reset: it replays the
             env row's trajectories exactly (checked at every episode's end, printed)
  gymnasium  gymnasium-robotics ``AdroitHandRelocate-v1`` (same 5 substeps of 2 ms), resets timed
  torchrl    the TorchRL ``GraspEnv`` of ``--worlds`` worlds in this process (frames/s), for reference
then the vision world (64x64 RGB-D + affordance map, one render per step) alone.
Actions map onto the actuators' ranges (``env.action_mode=absolute``, as in gymnasium-robotics) unless an
override says otherwise. Medians over blocks; the ratios are medians of per-block ratios. The last line is
``env/mj_step=<r> env/gymnasium=<r> vision_steps_per_s=<n>``.

    python bench/env_speed.py [--objects all] [--blocks 15] [--episodes 2] [hydra overrides of the world ...]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import torch
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.config import register_configs


def load_config(objects: str, visual: bool, extra: tuple[str, ...] = ()):
    register_configs()
    # The world's own action mapping (the issue's, the paper's and gymnasium-robotics'): an action sets each
    # actuator's target across its range. The quickstart's relative mapping: env.action_mode=relative.
    overrides = [f"objects={objects}", f"obs={'visual' if visual else 'state'}", "reward=aff", "env.action_mode=absolute"]
    overrides += extra
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("config", overrides=overrides)


def time_env(env, actions: np.ndarray, episodes: list[tuple[int, float]]) -> tuple[float, list[np.ndarray]]:
    """Steps/s of the composer env over ``episodes`` (object index, yaw rad), resets included, and each
    episode's final joint positions."""
    final = []
    start = time.perf_counter()
    for (index, yaw), episode_actions in zip(episodes, np.split(actions, len(episodes))):
        env.task.select_next_episode(index, yaw)
        env.reset()
        for action in episode_actions:
            env.step(action)
        final.append(env.physics.data.qpos.copy())
    return len(actions) / (time.perf_counter() - start), final


def time_raw(env, actions: np.ndarray, episodes: list[tuple[int, float]]) -> tuple[float, list[np.ndarray]]:
    """Steps/s of bare ``mj_step(model, data, 5)`` on the env's model over the same episodes, with the
    actuator targets the env's action mapping gives the same actions (computed before timing; the env's reset
    places each object, untimed), and each episode's final joint positions."""
    model, data, task = env.physics.model.ptr, env.physics.data.ptr, env.task
    elapsed, final = 0.0, []
    for (index, yaw), episode_actions in zip(episodes, np.split(actions, len(episodes))):
        task.select_next_episode(index, yaw)
        env.reset()
        ctrls = task.ctrl_targets(episode_actions)
        start = time.perf_counter()
        for ctrl in ctrls:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, 5)
        elapsed += time.perf_counter() - start
        final.append(data.qpos.copy())
    return len(actions) / elapsed, final


def time_gymnasium(env, actions: np.ndarray, episodes: int) -> float:
    """Steps/s of gymnasium-robotics' env over ``episodes`` episodes of equal length, resets included."""
    start = time.perf_counter()
    for k, episode_actions in enumerate(np.split(actions, episodes)):
        env.reset(seed=k)
        for action in episode_actions:
            env.step(action)
    return len(actions) / (time.perf_counter() - start)


def time_torchrl(env, steps: int) -> float:
    env.reset()
    action = env.full_action_spec.rand()
    td = env.reset().set("action", action["action"])
    start = time.perf_counter()
    for _ in range(steps):
        td.set("action", env.full_action_spec.rand()["action"])
        _, td = env.step_and_maybe_reset(td)
    return steps * env.batch_size.numel() / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default="all", help="object set of conf/objects (default: all 27)")
    parser.add_argument("--blocks", type=int, default=15)
    parser.add_argument("--episodes", type=int, default=2, help="episodes (of env.episode_steps) per block")
    parser.add_argument("--worlds", type=int, default=8, help="worlds of the TorchRL row")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the world, e.g. env.physics.cone=elliptic")
    args = parser.parse_args()
    torch.set_num_threads(1)

    import gymnasium as gym
    import gymnasium_robotics  # noqa: F401  (registers the Adroit envs)

    from dexvip.envs.factory import make_base_env
    from dexvip.sim.world import choice_name, load_assets, make_world

    cfg = load_config(args.objects, visual=False, extra=tuple(args.overrides))
    world = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    relocate = gym.make("AdroitHandRelocate-v1")
    torchrl_env = make_base_env(cfg, args.worlds, seed=0)
    rng = np.random.default_rng(0)
    rows: dict[str, list[float]] = {"env": [], "mj_step": [], "gymnasium": [], "torchrl": []}
    episode_steps = cfg.env.episode_steps
    n_objects = len(world.task.objects.names)
    low, high = np.deg2rad(cfg.env.yaw_range_deg)
    replayed = True
    for _ in range(args.blocks):
        episodes = [(int(rng.integers(n_objects)), float(rng.uniform(low, high))) for _ in range(args.episodes)]
        actions = rng.uniform(-1.0, 1.0, size=(args.episodes * episode_steps, 30))
        env_rate, env_final = time_env(world, actions, episodes)
        raw_rate, raw_final = time_raw(world, actions, episodes)
        # Both rows must have simulated the same motion, or their costs are not comparable.
        replayed &= all(np.array_equal(a, b) for a, b in zip(env_final, raw_final))
        rows["env"].append(env_rate)
        rows["mj_step"].append(raw_rate)
        rows["gymnasium"].append(time_gymnasium(relocate, actions.astype(np.float32), args.episodes))
        rows["torchrl"].append(time_torchrl(torchrl_env, max(1, len(actions) // args.worlds)))

    vision_cfg = load_config(args.objects, visual=True, extra=tuple(args.overrides))
    vision_world = make_world(vision_cfg.env, vision_cfg.obs, load_assets(vision_cfg.objects), seed=0)
    vision = []
    for _ in range(max(3, args.blocks // 2)):
        episodes = [(int(rng.integers(n_objects)), float(rng.uniform(low, high)))]
        vision.append(time_env(vision_world, rng.uniform(-1.0, 1.0, size=(episode_steps, 30)), episodes)[0])

    medians = {name: float(np.median(values)) for name, values in rows.items()}
    medians["vision"] = float(np.median(vision))
    solver = cfg.env.physics
    print(
        f"objects={args.objects} ({n_objects}), {args.blocks} blocks x {args.episodes} episodes x {episode_steps} steps, "
        f"1 thread; solver: {choice_name(solver.cone)} cones, impratio {solver.impratio}, "
        f"noslip {solver.noslip_iterations}"
    )
    print(f"actions: {choice_name(cfg.env.action_mode)}; raw row replayed the env's trajectories: {replayed}")
    print(f"{'world':<34}{'median steps/s':>16}{'min':>10}{'max':>10}")
    labels = {
        "env": "dexvip composer env (state)",
        "mj_step": "raw mj_step(model, data, 5)",
        "gymnasium": "gymnasium AdroitHandRelocate-v1",
        "torchrl": f"dexvip TorchRL GraspEnv x{args.worlds}",
        "vision": "dexvip composer env (64x64 RGB-D)",
    }
    for name, label in labels.items():
        values = vision if name == "vision" else rows[name]
        print(f"{label:<34}{medians[name]:>16.0f}{min(values):>10.0f}{max(values):>10.0f}")
    # Ratios per block (both rows of a block ran the same episodes, close in time), then their median: the
    # machine's speed drifts between blocks more than the rows differ within one.
    env_raw = float(np.median(np.array(rows["env"]) / np.array(rows["mj_step"])))
    env_gym = float(np.median(np.array(rows["env"]) / np.array(rows["gymnasium"])))
    # The physics alone against gymnasium's whole step: the ceiling of env/gymnasium under this solver.
    raw_gym = float(np.median(np.array(rows["mj_step"]) / np.array(rows["gymnasium"])))
    print(f"(raw mj_step/gymnasium={raw_gym:.2f}: the most env/gymnasium can be with these contacts and solver)")
    print(f"env/mj_step={env_raw:.2f} env/gymnasium={env_gym:.2f} vision_steps_per_s={medians['vision']:.0f}")


if __name__ == "__main__":
    main()
