"""Learner throughput: PPO updates/s and frames/s of the learner alone, for the paper's visual model.

What ``Trainer.train`` does with each collected batch on ``--device``, timed without collection: the batch to
the device, ``ppo_update`` (``agent.ppo.epochs`` passes of ``agent.ppo.minibatches`` minibatches, GAE at each
pass, the loss and an Adam step per minibatch), and the weights back into the collectors' CPU copy of the
actor. The model and the update are ``experiment=paper``'s (obs=visual, 64x64 RGB + depth + affordance map,
``conf/agent/ppo.yaml``'s 4 epochs of 4 minibatches, a batch of 64000 frames from 16 workers x 4 worlds), or
another preset's (``--experiment quickstart``: the state model on 4000-frame batches);
the batch is random data of the collector's keys and shapes, ``[workers * worlds, T]``, with episodes ending
every ``env.episode_steps`` steps. One untimed update first (allocations, cuDNN's choice of kernels).

    python bench/learner_speed.py --device cuda                      # the paper's batch, on a GPU machine
    python bench/learner_speed.py --device cpu --frames 1280 --updates 2   # a check that it runs, on a CPU
    python bench/learner_speed.py --device cpu --threads 1 --experiment quickstart   # the CPU quickstart's learner

The last line is ``learner_updates_per_s=<n> learner_frames_per_s=<n> device=<d> frames=<n>``.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # the config's checks import dm_control

import torch
from tensordict import TensorDict

from dexvip.agents.models import MOTOR_SHAPES, VISUAL_INPUTS, make_actor_critic
from dexvip.agents.ppo import make_ppo_loss, ppo_update

ACTION_DIM = 30


def compose(experiment: str, overrides: list[str]):
    """The preset's training config with ``overrides``, checked as a run's is."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from dexvip import paths
    from dexvip.config import register_configs
    from dexvip.validation import check_run_config

    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = hydra_compose("config", overrides=[f"experiment={experiment}", *overrides])
    check_run_config(cfg)
    return cfg


def observations(shape: tuple[int, int], image_size: int, visual: bool) -> dict[str, torch.Tensor]:
    """Random observations of the env's keys, dtypes and shapes over a ``[rows, T]`` batch (the images only
    for the visual model)."""
    data = {key: torch.randn(*shape, *dims) for key, dims in MOTOR_SHAPES.items()}
    data["touch"] = (torch.rand(*shape, *MOTOR_SHAPES["touch"]) < 0.3).float()
    if not visual:
        return data
    data["rgb"] = torch.randint(0, 256, (*shape, VISUAL_INPUTS["rgb"], image_size, image_size), dtype=torch.uint8)
    data["depth"] = torch.rand(*shape, 1, image_size, image_size)
    data["aff_map"] = (torch.rand(*shape, 1, image_size, image_size) < 0.2).float()
    return data


def random_batch(cfg, actor) -> TensorDict:
    """A collected batch of ``collector.frames_per_batch`` frames: ``[workers * worlds, T]`` observations, the
    actor's actions and log-probabilities of them, and the next step's observations, rewards and flags (an
    episode ends, truncated, every ``env.episode_steps`` steps, as collection from fresh episodes has them)."""
    rows = cfg.collector.workers * cfg.collector.worlds_per_worker
    shape = (rows, cfg.collector.frames_per_batch // rows)
    # The last dimension named as a collector names it: GAE's time.
    visual = cfg.obs.name == "visual"
    batch = TensorDict(observations(shape, cfg.obs.image_size, visual), batch_size=shape, names=[None, "time"])
    with torch.no_grad():
        actor(batch)
    ends = torch.zeros(*shape, 1, dtype=torch.bool)
    ends[:, cfg.env.episode_steps - 1 :: cfg.env.episode_steps] = True
    following = TensorDict(observations(shape, cfg.obs.image_size, visual), batch_size=shape, names=[None, "time"])
    following.update({"reward": torch.randn(*shape, 1), "terminated": torch.zeros_like(ends), "truncated": ends,
                      "done": ends.clone()})
    batch["next"] = following
    return batch


def time_updates(cfg, device: torch.device, updates: int) -> list[float]:
    """Seconds of each of ``updates`` learner steps on ``device`` (after one untimed): batch to the device, the
    PPO update, the weights into a CPU copy of the actor."""
    torch.manual_seed(0)
    actor, critic = make_actor_critic(cfg.agent.model, cfg.obs.name, ACTION_DIM, cfg.obs.image_size)
    batch = random_batch(cfg, actor)
    loss, _ = make_ppo_loss(actor, critic, cfg.agent.ppo)
    loss.to(device)
    optimizer = torch.optim.Adam(loss.parameters(), lr=cfg.agent.ppo.lr)
    collection_actor = copy.deepcopy(actor).to("cpu")
    ppo = cfg.agent.ppo
    minibatch = cfg.collector.frames_per_batch // ppo.minibatches
    seconds = []
    for _ in range(updates + 1):
        start = time.perf_counter()
        ppo_update(loss, optimizer, batch.to(device), ppo.epochs, minibatch, ppo.max_grad_norm)
        collection_actor.load_state_dict(actor.state_dict())
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        seconds.append(time.perf_counter() - start)
    return seconds[1:]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--frames", type=int, help="frames per batch (default: the paper's 64000)")
    parser.add_argument("--updates", type=int, default=5, help="timed updates (after one untimed)")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads(), help="torch threads (CPU)")
    parser.add_argument("--experiment", default="paper", help="the preset whose model and update are timed")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the preset's training config")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    overrides = [*([f"collector.frames_per_batch={args.frames}"] if args.frames else []), *args.overrides]
    cfg = compose(args.experiment, overrides)
    seconds = time_updates(cfg, device, args.updates)
    frames = cfg.collector.frames_per_batch
    ppo = cfg.agent.ppo
    median = statistics.median(seconds)
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else f"CPU, {args.threads} threads"
    print(f"device {device} ({name}); obs={cfg.obs.name} {cfg.obs.image_size}px; batch {frames} frames "
          f"[{cfg.collector.workers * cfg.collector.worlds_per_worker} x {frames // (cfg.collector.workers * cfg.collector.worlds_per_worker)}], "
          f"{ppo.epochs} epochs x {ppo.minibatches} minibatches of {frames // ppo.minibatches}")
    print("seconds per update: " + ", ".join(f"{s:.3f}" for s in seconds) + f" (median {median:.3f})")
    print(f"learner_updates_per_s={1 / median:.3f} learner_frames_per_s={frames / median:.0f} device={device} "
          f"frames={frames}")


if __name__ == "__main__":
    main()
