"""Soak: step the training env for a long time under heavy noise and check that nothing crashes or leaks.

    python bench/soak.py [--steps 1000000] [--worlds 10] [--checkpoint <run>/checkpoints/last.pt]
        [training overrides ...]

The env is training's (``dexvip.envs.factory.make_env``: the worlds, the noise transforms and a normaliser that
keeps learning), on ``objects=all`` under ``noise=heavy`` unless the overrides say otherwise, with the
quickstart's world otherwise. Each episode batch (one 200-step episode per world, every world resetting on a
random object and yaw) is driven in turn by uniform random actions, the scripted oracle, and, with
``--checkpoint``, a trained policy (its deterministic action on the env's observations). An exception while
stepping counts as a crash: the env is rebuilt and the soak goes on. Resident memory is read from
``/proc/self/statm`` after the first ``--warmup`` fraction of the steps and at the end.

Last line: ``soak steps=<n> crashes=<n> diverged=<k> rss_growth=<x>%`` (``diverged``: worlds whose physics
went unstable, each ending its episode as the env does in training).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

import numpy as np  # noqa: E402
import torch  # noqa: E402


def resident_mib() -> float:
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from dexvip import paths
    from dexvip.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return hydra_compose("config", overrides=["objects=all", "noise=heavy", *overrides])


class RandomPolicy:
    """Uniform actions in [-1, 1]^30."""

    def __init__(self, seed: int):
        self.generator = torch.Generator().manual_seed(seed)

    def start(self, env) -> None:
        del env

    def __call__(self, tensordict, env):
        del env
        tensordict.set("action", torch.rand(tensordict.batch_size + (30,), generator=self.generator) * 2 - 1)
        return tensordict


def policies(checkpoint: str | None, seed: int) -> dict:
    from dexvip.evaluation.policies import WorldPolicy, load_policy
    from dexvip.sim.oracle import OracleParams, OraclePolicy

    chosen = {"random": RandomPolicy(seed), "oracle": WorldPolicy(lambda task: OraclePolicy(task, OracleParams()))}
    if checkpoint:
        chosen["trained"] = load_policy(checkpoint)[1]
    return chosen


def episode_batch(env, policy, rng: np.random.Generator) -> int:
    """One episode per world on random objects and yaws; the number of worlds that diverged."""
    from torchrl.envs.utils import step_mdp

    base = env.base_env
    n = len(base.composer_envs)
    objects = len(base.composer_envs[0].task.objects.names)
    base.select_next_episodes(list(rng.integers(objects, size=n)), list(rng.uniform(0.0, np.pi, size=n)))
    diverged = np.zeros(n, bool)
    with torch.no_grad():
        td = env.reset()
        policy.start(env)
        for _ in range(base.composer_envs[0].task.config.episode_steps):
            td = env.step(policy(td, env))
            diverged |= td["next", "diverged"].reshape(n).numpy()
            if td["next", "done"].all():
                break
            td = step_mdp(td)
    return int(diverged.sum())


def soak(cfg, steps: int, worlds: int, checkpoint: str | None, warmup: float, seed: int) -> dict:
    from dexvip.envs.factory import make_env

    rng = np.random.default_rng(seed)
    drivers = policies(checkpoint, seed)
    names = list(drivers)
    env = make_env(cfg, worlds, seed, normalize=True)
    episode_steps = int(cfg.env.episode_steps)
    done = {"steps": 0, "crashes": 0, "diverged": 0, "batches": 0}
    rss_warm = None
    start = time.perf_counter()
    while done["steps"] < steps:
        name = names[done["batches"] % len(names)]
        try:
            done["diverged"] += episode_batch(env, drivers[name], rng)
        except Exception:  # a soak counts crashes instead of stopping at the first
            done["crashes"] += 1
            traceback.print_exc()
            env = make_env(cfg, worlds, seed + done["batches"], normalize=True)
        done["steps"] += worlds * episode_steps
        done["batches"] += 1
        if rss_warm is None and done["steps"] >= warmup * steps:
            rss_warm = resident_mib()
        if done["batches"] % 50 == 0:
            print(f"{done['steps']} steps ({done['steps'] / (time.perf_counter() - start):.0f}/s), "
                  f"crashes {done['crashes']}, diverged {done['diverged']}, RSS {resident_mib():.0f} MiB", flush=True)
    env.close()
    done["rss_warm_mib"] = rss_warm
    done["rss_end_mib"] = resident_mib()
    done["seconds"] = time.perf_counter() - start
    return done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000, help="control steps, summed over the worlds")
    parser.add_argument("--worlds", type=int, default=10)
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--warmup", type=float, default=0.1, help="fraction of the steps before memory is measured")
    parser.add_argument("--seed", type=int, default=0)
    args, overrides = parser.parse_known_args()
    from dexvip.warning_filters import ignore_unavoidable_warnings

    ignore_unavoidable_warnings()
    torch.set_num_threads(1)
    cfg = compose(overrides)
    result = soak(cfg, args.steps, args.worlds, args.checkpoint, args.warmup, args.seed)
    growth = 100.0 * (result["rss_end_mib"] - result["rss_warm_mib"]) / result["rss_warm_mib"]
    print(f"{result['seconds']:.0f} s, {result['batches']} episode batches of {args.worlds} worlds; RSS "
          f"{result['rss_warm_mib']:.0f} MiB after warm-up, {result['rss_end_mib']:.0f} MiB at the end")
    print(f"soak steps={result['steps']} crashes={result['crashes']} diverged={result['diverged']} "
          f"rss_growth={growth:.1f}%")


if __name__ == "__main__":
    main()
