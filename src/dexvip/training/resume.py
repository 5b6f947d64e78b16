"""What a training run's checkpoint holds, and how a run continues from it (``resume``) or starts from another
run's (``init_from``).

The checkpoint holds the model, optimiser, normaliser statistics, frame and iteration counters and RNG states.
With one collector process (``collector.workers=1``) each iteration ``k`` starts from fresh episodes
(``reset_at_each_iter``) with the environments and torch reseeded from ``(seed, k)``, so a resumed run collects
the same next batch as an uninterrupted one. Collector processes are seeded once, when they start (from
``(seed, k)`` for a run resumed at ``k``): a resumed multi-process run continues with episodes of its own.
"""

from __future__ import annotations

import logging
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dexvip.agents.ppo import transferred_weights
from dexvip.envs.normalization import transferred_state
from dexvip.training.checkpoint import CheckpointError, check_compatible, check_complete, load_checkpoint, mismatch_text

log = logging.getLogger("dexvip.train")

# A run's checkpoint, in its run directory.
CHECKPOINT_NAME = "checkpoints/last.pt"
# What a training run saves (``checkpoint_state``) and a resumed one reads back.
RESUME_KEYS = ("loss", "optimizer", "env_transform", "frames", "iteration", "elapsed", "rng", "config")


def checkpoint_state(loss, optimizer, env, frames: int, iteration: int, elapsed: float, cfg: DictConfig,
                     code_version: str) -> dict[str, Any]:
    """Everything a run needs to continue exactly: the loss module's (actor-critic's) and optimiser's state,
    the env's transforms' (normaliser statistics, curricula), the counters, the RNG states, the resolved config
    and the commit of the code that wrote it (a later dexvip that cannot read the config names it)."""
    return {
        "loss": loss.state_dict(),
        "optimizer": optimizer.state_dict(),
        "env_transform": env.transform.state_dict(),
        "frames": frames,
        "iteration": iteration,
        "elapsed": elapsed,
        "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
        "config": OmegaConf.to_container(cfg, resolve=True),
        "code_version": code_version,
    }


def load_resume_state(cfg: DictConfig, checkpoint_path: Path) -> dict | None:
    """The checkpoint this run continues from. ``resume=true`` needs one: a run that was meant to continue does
    not start over unnoticed; ``resume=auto`` continues one if there is one, else starts a new run (a sweep
    job requeued before its first checkpoint, or started for the first time)."""
    if not checkpoint_path.exists():
        if cfg.resume != "auto":
            raise CheckpointError(
                f"resume=true: no checkpoint to resume at {checkpoint_path} (resume=auto starts a new run "
                "when there is none)"
            )
        log.info("resume=auto: no checkpoint at %s yet, starting a new run", checkpoint_path)
        return None
    state = load_checkpoint(checkpoint_path)
    check_compatible(state, cfg.obs.name, checkpoint_path)
    check_complete(state, RESUME_KEYS, checkpoint_path)
    return state


def restore(state: dict, loss, optimizer, env, checkpoint_path: Path) -> tuple[int, int, float]:
    """Load a resumed run's ``state`` into its loss module, optimiser and env, and the RNG states; returns its
    frames, iteration and training seconds."""
    try:
        loss.load_state_dict(state["loss"])
        optimizer.load_state_dict(state["optimizer"])
        # Checked now, applied again once the collector exists (see ``Trainer.train``).
        env.transform.load_state_dict(state["env_transform"])
    except (RuntimeError, KeyError, ValueError) as error:
        raise CheckpointError(
            f"checkpoint {checkpoint_path} does not match this run's model or observations: {mismatch_text(error)}"
        ) from None
    frames, iteration = int(state["frames"]), int(state["iteration"])
    torch.set_rng_state(state["rng"]["torch"])
    np.random.set_state(state["rng"]["numpy"])
    random.setstate(state["rng"]["python"])
    log.info("resumed from %s at %d frames (iteration %d)", checkpoint_path, frames, iteration)
    return frames, iteration, float(state["elapsed"])


def start_from(path: Path, obs: str, loss, optimizer, env) -> dict:
    """A new run from another run's checkpoint (``init_from``): its actor-critic, optimiser and observation
    statistics (``transferred_state``: the noise-free copies a true-state critic reads start from the
    observations' statistics of a run without them) loaded into ``loss``, ``optimizer`` and ``env``; frames,
    RNG and the noise ramp start anew. Returns the env state loaded."""
    try:
        state = load_checkpoint(path)
        check_compatible(state, obs, path)
        check_complete(state, ("loss", "optimizer", "env_transform", "frames", "config"), path)
    except CheckpointError as error:
        raise CheckpointError(f"init_from: {error}") from None
    try:
        loss.load_state_dict(transferred_weights(state["loss"], loss))
        optimizer.load_state_dict(state["optimizer"])
        env_state = transferred_state(state["env_transform"], env.transform)
        env.transform.load_state_dict(env_state)
    except (RuntimeError, KeyError, ValueError) as error:
        raise CheckpointError(
            f"init_from={path}: does not match this run's model or observations: {mismatch_text(error)}"
        ) from None
    source = state["config"]
    log.info("init_from=%s: the weights, optimiser and observation statistics of a run of method=%s "
             "noise=%s at %d frames; this run counts its frames from 0", path, source["method"]["name"],
             source["noise"]["name"], state["frames"])
    return env_state
