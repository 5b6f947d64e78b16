"""Speed of the grasping world on MuJoCo Warp (``env.backend=mjwarp``), ``--worlds`` worlds batched on one device.

Rows (steps/s count world-steps: one control step of one world, 5 physics substeps):
  compile   seconds of the first control step (Warp compiles its kernels; cached in ~/.cache/warp after)
  raw       MJWarp's control step alone (``WarpWorlds.step``: action map, substeps), random actions
  env       the TorchRL env's step: the raw step, observations, reward terms, flags, done
  train     frames/s of the whole PPO loop (``Trainer.train``: collection in process, update, metrics) from the
            end of its first batch to the end of its last, on the quickstart's settings with this backend
The last line is ``env_steps_per_s=<n> train_frames_per_s=<n> worlds=<n> device=<name>``.

    python bench/gpu_speed.py [--worlds 8] [--device cpu|cuda] [--steps 50] [--batches 3] [hydra overrides ...]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import torch

BACKEND = ["env.backend=mjwarp", "env.physics.noslip_iterations=0", "obs=state"]


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from dexvip import paths
    from dexvip.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return hydra_compose("config", overrides=["experiment=quickstart", *BACKEND, *overrides])


def synchronize(device: str) -> None:
    import warp as wp

    wp.synchronize_device(device)


def measure_env(worlds: int, device: str, steps: int, overrides: list[str]) -> dict:
    """Compile time, raw MJWarp steps/s and env steps/s of one env of ``worlds`` worlds."""
    from dexvip.envs.factory import make_base_env

    env = make_base_env(compose([f"env.mjwarp.device={device}", *overrides]), worlds, seed=0)
    generator = torch.Generator().manual_seed(0)
    actions = torch.rand(steps, worlds, 30, generator=generator) * 2 - 1
    td = env.reset()
    start = time.perf_counter()
    env.warp_worlds.step(actions[0].numpy())
    synchronize(device)
    compile_s = time.perf_counter() - start
    world = env.warp_worlds
    start = time.perf_counter()
    for action in actions:
        world.step(action.numpy())
    synchronize(device)
    raw = steps * worlds / (time.perf_counter() - start)
    td = env.reset()
    start = time.perf_counter()
    for action in actions:
        td = env.step(td.set("action", action.to(env.device)))["next"]
    synchronize(device)
    return {"compile_s": compile_s, "raw": raw, "env": steps * worlds / (time.perf_counter() - start)}


def measure_train(worlds: int, device: str, steps: int, batches: int, overrides: list[str]) -> float:
    """Frames/s of ``Trainer.train`` over ``batches`` batches of ``steps`` steps of ``worlds`` worlds."""
    from dexvip.training import records
    from dexvip.training.loop import Trainer

    frames = worlds * steps
    cfg = compose([
        f"env.mjwarp.device={device}", "collector.workers=1", f"collector.worlds_per_worker={worlds}",
        f"collector.frames_per_batch={frames}", f"collector.total_frames={frames * batches}",
        f"checkpoint_interval={frames * batches}", "eval.after_training=false", "logger.progress_bar=false",
        *overrides,
    ])
    ends = []
    write = records.MetricsLog.write

    def timed_write(self, record):
        write(self, record)
        ends.append(time.perf_counter())

    records.MetricsLog.write = timed_write
    with tempfile.TemporaryDirectory() as run_dir:
        trainer = Trainer(cfg, Path(run_dir))
        try:
            trainer.train()
        finally:
            trainer.close()
            records.MetricsLog.write = write
    return frames * (len(ends) - 1) / (ends[-1] - ends[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=8)
    parser.add_argument("--device", default="cpu", help="Warp's device: cpu or cuda (cuda:<i>)")
    parser.add_argument("--steps", type=int, default=50, help="control steps per timing (and per training batch)")
    parser.add_argument("--batches", type=int, default=3, help="training batches (the first is not timed)")
    args, overrides = parser.parse_known_args()
    env = measure_env(args.worlds, args.device, args.steps, overrides)
    print(f"compile   {env['compile_s']:8.1f} s (first control step)")
    print(f"raw       {env['raw']:8.1f} world-steps/s")
    print(f"env       {env['env']:8.1f} world-steps/s")
    train = measure_train(args.worlds, args.device, args.steps, args.batches, overrides)
    print(f"train     {train:8.1f} frames/s")
    import warp as wp

    name = wp.get_device(args.device).name.replace(" ", "_")
    print(f"env_steps_per_s={env['env']:.0f} train_frames_per_s={train:.0f} worlds={args.worlds} device={name}")


if __name__ == "__main__":
    main()
