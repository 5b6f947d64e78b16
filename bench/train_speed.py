"""Speed of the whole training loop: frames/s of ``python -m dexvip.train``'s loop against the bare physics.

Rows, measured in interleaved blocks (each row once per block, in rotating order; medians over blocks):
  train     frames/s of ``Trainer.train`` (collection, PPO update, metrics and logger, a checkpoint every
            ``--checkpoint-every`` batches) from the end of its first batch to the end of its last, in a fresh
            process, starting from the policy of ``--policy`` (a training checkpoint whose hand grasps, so that
            the contact-heavy phase of training is in the figure) with its normaliser statistics
  collect   the same run's frames/s of collection alone (the loop's own timing of each batch's collection)
  physics   raw ``mujoco.mj_step(model, data, 5)`` on the same model, replaying the actuator targets of one
            batch of the same policy on the run's worlds (20 in the quickstart), split over 2 threads (one per
            core: MuJoCo releases the GIL); each replay is checked to end in the recorded final state
  ceiling   what the first row's loop would reach if its collection cost only that raw physics (the update,
            logging and checkpoints as measured): the most any speed-up of collection alone can give
With ``--baseline-src DIR`` (another checkout's ``src``, e.g. of the previous commit) a ``baseline`` train row
runs that code in the same blocks, for an A/B of the loop. Each ``--variant LABEL OVERRIDE...`` adds a train
row of this code with those overrides over the others (e.g. ``--variant noslip0 env.physics.noslip_iterations=0``),
for an A/B of settings. With ``--collector ray`` a ``ray`` row runs the same
loop with ``collector=ray`` (the same workers as actors of a local Ray the run starts; ``.[cluster]``) beside
the ``train`` row's collector processes (TorchRL's MultiSyncCollector). ``--scaling worlds|workers|objects`` replaces the
rows by the scaling series of the benchmark docs (worlds per process, collector processes, 3 vs 27 objects).
The quickstart's settings unless overrides say otherwise. The last line is
``train_frames_per_s=<n> collect_frames_per_s=<n> physics_steps_per_s=<n>``.

    python bench/train_speed.py --policy assets/policies/quickstart_seed0.pt [--blocks 3] [--batches 8]
        [--baseline-src ../old/src] [--collector ray] [--scaling worlds] [hydra overrides ...]
        [--variant LABEL OVERRIDE ...]...
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

REPO = Path(__file__).resolve().parents[1]
EPISODE_STEPS = 200
SCALING = {
    "worlds": [
        (f"{w} worlds x 2 processes", [f"collector.worlds_per_worker={w}", f"collector.frames_per_batch={w * 2 * EPISODE_STEPS}"])
        for w in (1, 5, 10, 20, 40)
    ],
    "workers": [
        ("1 process x 20 worlds", ["collector.workers=1", "collector.worlds_per_worker=20"]),
        ("1 process x 20 worlds, 2 physics threads", ["collector.workers=1", "collector.worlds_per_worker=20", "collector.physics_threads=2"]),
        ("2 processes x 10 worlds", ["collector.workers=2", "collector.worlds_per_worker=10"]),
    ],
    "objects": [("3 objects (quick)", ["objects=quick"]), ("27 objects (all)", ["objects=all"])],
}


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from dexvip import paths
    from dexvip.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return hydra_compose("config", overrides=["experiment=quickstart", *overrides])


def load_policy(actor, critic, path: Path, transform) -> dict:
    """Load a training checkpoint's actor and critic into ``actor`` and ``critic`` (the critic's value head:
    its encoder is the actor's) and return ``transform``'s state with the checkpoint's in it (state the
    checkpoint predates, such as the normaliser hold's step count, stays ``transform``'s). Reads the PPO loss's
    state dict by the actor's and the critic head's own keys, which every version of the loss shares."""
    import torch

    state = torch.load(path, map_location="cpu", weights_only=False)
    loss = state["loss"]
    actor_prefix, critic_prefix = "actor_network_params.", "critic_network_params."
    actor.load_state_dict({k[len(actor_prefix):]: v for k, v in loss.items() if k.startswith(actor_prefix)})
    head = critic.module[-1]
    # The value head's keys, whether the loss held the whole critic (head under "module.1.") or the head alone.
    critic_state = {
        k[len(critic_prefix):].removeprefix("module.1."): v for k, v in loss.items() if k.startswith(critic_prefix)
    }
    head.load_state_dict({k: v for k, v in critic_state.items() if k in head.state_dict()})
    return {**transform.state_dict(), **state["env_transform"]}


def measure_train(policy: Path | None, batches: int, checkpoint_every: int, overrides: list[str]) -> dict:
    """One run of ``Trainer.train`` of ``batches`` batches in this process (child mode); frames/s."""
    import copy

    import torch

    from dexvip.training import records
    from dexvip.training.loop import Trainer

    with tempfile.TemporaryDirectory() as run_dir:
        probe = compose(overrides)
        frames = probe.collector.frames_per_batch
        cfg = compose([
            *overrides, f"collector.total_frames={frames * batches}", f"checkpoint_interval={frames * checkpoint_every}",
            "eval.after_training=false", "logger.progress_bar=false",
        ])
        trainer = Trainer(cfg, Path(run_dir))
        if policy is not None:
            env_state = load_policy(trainer.actor, trainer.critic, policy, trainer.env.transform)
            trainer.env.transform.load_state_dict(copy.deepcopy(env_state))
            trainer._resume_env_state = copy.deepcopy(env_state)  # noqa: SLF001 - what the collector processes start from
        ends, collect_fps, grasped = [], [], []
        write = records.MetricsLog.write

        def timed_write(self, record):
            write(self, record)
            ends.append(time.perf_counter())
            collect_fps.append(record["collect_fps"])
            grasped.append(record["grasp_step_rate"])

        records.MetricsLog.write = timed_write
        try:
            trainer.train()
        finally:
            trainer.close()
    torch.set_num_threads(1)
    return {
        "train": frames * (len(ends) - 1) / (ends[-1] - ends[0]),
        "collect": float(np.median(collect_fps[1:])),
        "grasp_step_rate": float(np.mean(grasped[1:])),
    }


def record_motion(policy: Path | None, overrides: list[str]):
    """One batch of the policy on one process's worth of all the run's worlds: per world, the episode's
    object and yaw, the actuator targets of every step and the final joint positions."""
    import torch

    from dexvip.agents.models import make_actor_critic
    from dexvip.envs.factory import make_env

    cfg = compose(overrides)
    worlds = cfg.collector.workers * cfg.collector.worlds_per_worker
    torch.manual_seed(0)
    env = make_env(cfg, worlds, seed=0, normalize=True)
    actor, critic = make_actor_critic(cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size)
    if policy is not None:
        env.transform.load_state_dict(load_policy(actor, critic, policy, env.transform))
    tasks = [world.task for world in env.base_env.composer_envs]
    td = env.reset()
    episodes = [(task.objects.active_index, task.episode_yaw) for task in tasks]
    targets = np.empty((EPISODE_STEPS, worlds, 30))
    with torch.no_grad():
        for t in range(EPISODE_STEPS):
            td = env.step(actor(td))
            targets[t] = [task.ctrl_target for task in tasks]
            td = td["next"]
    finals = [world.physics.data.qpos.copy() for world in env.base_env.composer_envs]
    return env, episodes, targets, finals


def time_physics(env, episodes, targets, finals, threads: int = 2) -> tuple[float, bool]:
    """Steps/s of bare ``mj_step(model, data, 5)`` replaying ``targets`` on each world's model from its
    episode's start (the env's reset places the object, untimed), worlds split over ``threads`` threads."""
    import mujoco

    worlds = env.base_env.composer_envs
    for world, (index, yaw) in zip(worlds, episodes):
        world.task.select_next_episode(index, yaw)
        world.reset()

    def replay(indices):
        for i in indices:
            model, data = worlds[i].physics.model.ptr, worlds[i].physics.data.ptr
            for ctrl in targets[:, i]:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data, 5)

    with ThreadPoolExecutor(threads) as pool:
        start = time.perf_counter()
        list(pool.map(replay, np.array_split(np.arange(len(worlds)), threads)))
        elapsed = time.perf_counter() - start
    same = all(np.array_equal(w.physics.data.qpos, final) for w, final in zip(worlds, finals))
    return targets.shape[0] * targets.shape[1] / elapsed, same


def run_child(src: Path, policy: Path | None, batches: int, checkpoint_every: int, overrides: list[str]) -> dict:
    """``measure_train`` in a fresh process whose ``dexvip`` is imported from ``src``."""
    command = [sys.executable, __file__, "--child", "--batches", str(batches), "--checkpoint-every", str(checkpoint_every)]
    if policy is not None:
        command += ["--policy", str(policy)]
    environment = {**os.environ, "PYTHONPATH": str(src), "PYTHONWARNINGS": "ignore"}
    done = subprocess.run([*command, *overrides], env=environment, capture_output=True, text=True, check=False)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode or not lines:
        raise SystemExit(f"train row with src={src} failed:\n{done.stderr[-3000:]}")
    return json.loads(lines[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", type=Path, help="a training checkpoint to start from (default: a fresh policy)")
    parser.add_argument("--blocks", type=int, default=3)
    parser.add_argument("--batches", type=int, default=8, help="batches per train row (the first is not timed)")
    parser.add_argument("--checkpoint-every", type=int, default=4, help="batches between checkpoints")
    parser.add_argument("--baseline-src", type=Path, help="another checkout's src/ for a baseline train row")
    parser.add_argument("--collector", choices=["ray"], help="also a row of the loop with this collector")
    parser.add_argument("--scaling", choices=sorted(SCALING), help="run a scaling series instead")
    parser.add_argument("--variant", nargs="+", action="append", default=[], metavar=("LABEL", "OVERRIDE"),
                        help="also a train row with these overrides (repeatable)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the training config")
    args = parser.parse_args()
    policy = args.policy.resolve() if args.policy else None
    if args.child:
        print(json.dumps(measure_train(policy, args.batches, args.checkpoint_every, args.overrides)))
        return

    src = REPO / "src"
    rows = [("train", src, args.overrides)]
    if args.baseline_src:
        rows.append(("baseline", args.baseline_src.resolve(), args.overrides))
    if args.collector:
        rows.append((args.collector, src, [f"collector={args.collector}", *args.overrides]))
    for label, *extra in args.variant:
        if not extra:
            raise SystemExit(f"--variant {label}: give at least one override after the label")
        rows.append((label, src, [*args.overrides, *extra]))
    if args.scaling:
        rows = [(label, src, [*args.overrides, *extra]) for label, extra in SCALING[args.scaling]]
    results: dict[str, list[dict]] = {label: [] for label, _, _ in rows}
    physics, replayed = [], True
    env, episodes, targets, finals = record_motion(policy, args.overrides)
    for block in range(args.blocks):
        order = rows[block % len(rows):] + rows[: block % len(rows)]
        for label, row_src, overrides in order:
            results[label].append(run_child(row_src, policy, args.batches, args.checkpoint_every, overrides))
        rate, same = time_physics(env, episodes, targets, finals)
        physics.append(rate)
        replayed &= same
    env.close()

    cfg = compose(args.overrides)
    collector = cfg.collector
    print(
        f"{args.blocks} blocks; train rows: {args.batches} batches, first untimed, checkpoint every "
        f"{args.checkpoint_every}; policy: {policy or 'fresh (untrained)'}"
    )
    print(
        f"settings{' (the scaling rows change some)' if args.scaling else ''}: {collector.workers} processes x "
        f"{collector.worlds_per_worker} worlds, {collector.frames_per_batch} frames per batch, "
        f"{collector.physics_threads} physics threads, objects={cfg.objects.set}"
    )
    print(f"physics row: raw mj_step(model, data, 5) on 2 threads, replayed the policy's motion: {replayed}")
    print(f"{'row':<44}{'train frames/s':>16}{'collect frames/s':>18}{'grasped steps':>15}")
    for label, values in results.items():
        train = np.median([v["train"] for v in values])
        collect = np.median([v["collect"] for v in values])
        grasp = np.mean([v["grasp_step_rate"] for v in values])
        print(f"{label:<44}{train:>16.0f}{collect:>18.0f}{grasp:>15.2f}")
    print(f"{'physics (raw mj_step, 2 threads)':<44}{np.median(physics):>16.0f}")
    if "baseline" in results:
        ratio = np.median([a["train"] / b["train"] for a, b in zip(results["train"], results["baseline"])])
        print(f"train/baseline={ratio:.2f} (median of per-block ratios)")
    if "ray" in results:
        ratio = np.median([a["train"] / b["train"] for a, b in zip(results["ray"], results["train"])])
        print(f"ray/train={ratio:.2f} (median of per-block ratios: collector=ray against the collector processes)")
    for label, *_ in args.variant:
        ratio = np.median([a["train"] / b["train"] for a, b in zip(results[label], results["train"])])
        print(f"{label}/train={ratio:.2f} (median of per-block ratios)")
    first = next(iter(results.values()))
    # Per block (the rows of a block ran minutes apart at most): the machine's speed drifts between blocks.
    per_block = np.median([v["train"] / rate for v, rate in zip(first, physics)])
    print(f"train/physics={per_block:.2f} (median of per-block ratios)")
    # The most a synchronous loop could reach on this physics: collection costing its raw physics alone (no
    # policy, TorchRL, transforms or world Python), the update, logging and checkpoints as measured. Per frame,
    # the loop's time outside collection is 1/train - 1/collect.
    ceiling = np.median([1.0 / (1.0 / rate + 1.0 / v["train"] - 1.0 / v["collect"]) for v, rate in zip(first, physics)])
    print(f"ceiling={ceiling:.0f} frames/s (median per block: collection at the raw physics' speed, the rest as measured)")
    print(
        f"train_frames_per_s={np.median([v['train'] for v in first]):.0f} "
        f"collect_frames_per_s={np.median([v['collect'] for v in first]):.0f} "
        f"physics_steps_per_s={np.median(physics):.0f}"
    )


if __name__ == "__main__":
    main()
