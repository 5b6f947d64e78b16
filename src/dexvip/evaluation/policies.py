"""The policies an evaluation runs, behind one interface (``start(env)`` at each batch, then
``policy(tensordict, env)`` each step): the trained actor's action (its Gaussian's mean, or a sample from it), or
a scripted controller per world; and :func:`load_policy`, which rebuilds a run's actor and its normaliser
statistics from a checkpoint. Both policies pickle, so worker processes rebuild them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from dexvip.evaluation.worlds import observation_stats
from dexvip.training.checkpoint import CheckpointError, check_compatible, load_checkpoint, mismatch_text


class ActorPolicy:
    """The actor's action: its Gaussian's mean (the deterministic policy), or with ``sample`` a draw from the
    Gaussian as in training (torch's global RNG, which the evaluation seeds per batch of episodes). Pickles as
    its weights and model config, so a worker process rebuilds it."""

    def __init__(self, actor, model_cfg: Any, obs: str, image_size: int, sample: bool = False):
        self.actor = actor
        self._exploration = ExplorationType.RANDOM if sample else ExplorationType.DETERMINISTIC
        self._spec = (OmegaConf.to_container(model_cfg, resolve=True) if isinstance(model_cfg, DictConfig)
                      else dict(model_cfg), obs, image_size, sample)

    def start(self, env: TransformedEnv) -> None:
        del env

    def __call__(self, tensordict: TensorDictBase, env: TransformedEnv) -> TensorDictBase:
        del env
        with set_exploration_type(self._exploration):
            return self.actor(tensordict)

    def __getstate__(self):
        return {"spec": self._spec, "weights": {k: v.detach().clone() for k, v in self.actor.state_dict().items()}}

    def __setstate__(self, state):
        from dexvip.agents.models import make_actor_critic

        model_cfg, obs, image_size, sample = state["spec"]
        actor, _ = make_actor_critic(OmegaConf.create(model_cfg), obs, 30, image_size)
        actor.load_state_dict(state["weights"])
        self.__init__(actor, model_cfg, obs, image_size, sample)


class WorldPolicy:
    """A scripted controller per world: ``factory(task)`` gives a callable ``(physics) -> action`` in
    [-1, 1]^30 (e.g. ``lambda task: OraclePolicy(task, OracleParams())``), made anew for each batch of episodes.
    Reads the simulator, not the observations. ``factory`` must pickle to run in worker processes."""

    def __init__(self, factory: Callable):
        self.factory = factory
        self._controllers: list = []

    def start(self, env: TransformedEnv) -> None:
        self._controllers = [self.factory(world.task) for world in env.base_env.composer_envs]

    def __call__(self, tensordict: TensorDictBase, env: TransformedEnv) -> TensorDictBase:
        worlds = env.base_env.composer_envs
        actions = np.stack([control(world.physics) for control, world in zip(self._controllers, worlds)])
        tensordict.set("action", torch.as_tensor(actions, dtype=torch.float32))
        return tensordict


UNREAD_WHEN_MISSING = ("agent.ppo.", "env.mjwarp.")


def load_policy(
    checkpoint: str | os.PathLike, obs: str | None = None, sample: bool = False
) -> tuple[DictConfig, ActorPolicy, dict, dict]:
    """The run config, policy (the Gaussian's mean, or with ``sample`` draws from it), normaliser statistics and
    raw state of a checkpoint; one-line ``CheckpointError`` for a missing, torn or incompatible one."""
    from omegaconf.errors import OmegaConfBaseException

    from dexvip.agents.models import make_actor_critic
    from dexvip.config import Config, without_retired_keys

    state = load_checkpoint(checkpoint)
    try:
        # On the current schema, so fields added since the run was trained take their defaults.
        cfg = OmegaConf.merge(OmegaConf.structured(Config), without_retired_keys(state["config"]))
        # The learner's settings (agent.ppo) do not change how the policy acts, nor do MJWarp's (env.mjwarp) a
        # policy trained before that backend existed: those added since the run was trained may stay unset.
        missing = sorted(key for key in OmegaConf.missing_keys(cfg) if not key.startswith(UNREAD_WHEN_MISSING))
        if missing:
            written = f" ({state['code_version']}; evaluate it there)" if state.get("code_version") else ""
            raise CheckpointError(
                f"checkpoint {checkpoint}'s config lacks {', '.join(missing)}: written by an older dexvip{written}"
            )
        if obs is not None:
            check_compatible(state, obs, checkpoint)
        actor, _ = make_actor_critic(cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size)
        # The actor's parameters as the PPO loss holds them (ClipPPOLoss's state_dict, "actor_network_params.*").
        prefix = "actor_network_params."
        actor.load_state_dict({k[len(prefix):]: v for k, v in state["loss"].items() if k.startswith(prefix)})
        stats = observation_stats(state["env_transform"]) if cfg.collector.normalize_observations else None
    except CheckpointError:
        raise
    except (KeyError, RuntimeError, ValueError, TypeError, OmegaConfBaseException) as error:
        raise CheckpointError(
            f"checkpoint {checkpoint} does not match its own config or this code: {mismatch_text(error)}"
        ) from None
    return cfg, ActorPolicy(actor, cfg.agent.model, cfg.obs.name, cfg.obs.image_size, sample), stats, state
