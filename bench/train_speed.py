"""Training-loop speed (issue #3): frames/s of the whole PPO loop against collection alone, and 2 workers
against 1, in one run on this machine.

  collect    the collector alone (same env, same policy), no update
  train      collection + PPO updates (4 epochs), what ``python -m dexvip.train`` does
for ``--workers 1`` and ``--workers 2`` (each with ``--worlds`` worlds per worker; the PPO update on
``--update-threads`` threads, 2 by default: the collector waits for it), ``obs=state``, the quickstart's settings.
The last line is ``train/collect=<r> workers2/workers1=<r>`` (training loop frames/s ratios).

    python bench/train_speed.py [--worlds 10] [--batches 4] [--update-threads 2]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import torch
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.config import register_configs


def config(workers: int, worlds: int, update_threads: int):
    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose(
            "config",
            overrides=[
                "experiment=quickstart", f"collector.workers={workers}", f"collector.worlds_per_worker={worlds}",
                f"collector.frames_per_batch={workers * worlds * 200}", f"collector.update_threads={update_threads}",
            ],
        )


def measure(workers: int, worlds: int, batches: int, update_threads: int) -> tuple[float, float]:
    from dexvip.agents.models import make_actor_critic
    from dexvip.agents.ppo import make_ppo_loss, ppo_update
    from dexvip.envs.factory import make_env
    from dexvip.train import make_collector

    cfg = config(workers, worlds, update_threads)
    torch.manual_seed(0)
    env = make_env(cfg, worlds, seed=0, normalize=True) if workers == 1 else None
    actor, critic = make_actor_critic(cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size)
    loss, _ = make_ppo_loss(actor, critic, cfg.agent.ppo)
    optimizer = torch.optim.Adam(loss.parameters(), lr=cfg.agent.ppo.lr)
    frames = cfg.collector.frames_per_batch
    collector = make_collector(cfg, actor, frames * (2 * batches + 1), env)
    iterator = iter(collector)
    next(iterator)  # warm-up: worker start, first compilation
    start = time.perf_counter()
    for _ in range(batches):
        next(iterator)
    collect = frames * batches / (time.perf_counter() - start)
    minibatch = frames // cfg.agent.ppo.minibatches
    start = time.perf_counter()
    for _ in range(batches):
        batch = next(iterator)
        torch.set_num_threads(cfg.collector.update_threads)
        ppo_update(loss, optimizer, batch, cfg.agent.ppo.epochs, minibatch, cfg.agent.ppo.max_grad_norm)
        torch.set_num_threads(1)
        if workers > 1:
            collector.update_policy_weights_()
    train = frames * batches / (time.perf_counter() - start)
    collector.shutdown()  # closes the env too
    return collect, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=10, help="worlds per worker process")
    parser.add_argument("--batches", type=int, default=4, help="timed batches per measurement")
    parser.add_argument("--update-threads", type=int, default=2, help="torch threads of the PPO update")
    args = parser.parse_args()
    torch.set_num_threads(1)
    results = {workers: measure(workers, args.worlds, args.batches, args.update_threads) for workers in (1, 2)}
    print(f"obs=state, quick objects, {args.worlds} worlds per worker, {args.batches} batches of 200 steps per world")
    print(f"{'workers':<10}{'collect frames/s':>18}{'train frames/s':>18}{'train/collect':>15}")
    for workers, (collect, train) in results.items():
        print(f"{workers:<10}{collect:>18.0f}{train:>18.0f}{train / collect:>15.2f}")
    print(f"train/collect={results[1][1] / results[1][0]:.2f} workers2/workers1={results[2][1] / results[1][1]:.2f}")


if __name__ == "__main__":
    main()
