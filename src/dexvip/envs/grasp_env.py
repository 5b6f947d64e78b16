"""The grasping world as a TorchRL ``EnvBase``, batched over several worlds in one process.

TorchRL's ``DMControlWrapper`` refuses composer environments and seeds a random state that composer does
not use, so this is a small ``EnvBase`` of its own around ``dexvip.sim``'s composer environment. One
instance steps ``N`` composer worlds in turn and returns one TensorDict of batch ``[N]``: TorchRL's
per-step cost (TensorDict building, transforms, the policy's forward pass) is then paid once for ``N``
worlds instead of once per world.

It outputs float32 observations, the reward of a ``RewardFunction`` (its batched rule, once over all live
worlds) with every term under ``reward_terms``, and per-step flags (grasped, lifted, touch fraction, object index, divergence).
Episodes end by the time limit (``truncated``) or a physics blow-up (NaN/inf, MuJoCo instability, or the
object forced through the table: ``truncated`` too, flagged ``diverged``, reward 0, a warning naming the
object), never by ``terminated``: grasping has no terminal state. A blow-up in one world out of thousands
of episodes ends that episode, not the training run.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from dexvip.rewards import RewardFunction
from dexvip.sim.batch import BatchQuantities
from dexvip.sim.environment import WorldStepper
from dexvip.sim.task import SimulationError

log = logging.getLogger(__name__)

STATE_KEYS = ("joint_pos", "joint_vel", "touch", "hand_points", "aff_points", "hand_aff_dist", "ctrl_target")
VISUAL_KEYS = ("rgb", "depth", "aff_map")
FLAG_KEYS = ("grasped", "lifted", "diverged")


def _state_is_finite(observation: dict) -> bool:
    """Whether every state observation is finite, by one sum per key: a NaN or inf anywhere makes the sum
    non-finite, and the world's values (m, rad, N) are far from float64 overflow."""
    return math.isfinite(sum(observation[key].sum() for key in STATE_KEYS))


def grasp_specs(n: int, n_objects: int, term_names: Sequence[str], image_size: int | None):
    """The specs of a grasping env of ``n`` worlds (every backend's): observation, action, reward and done.
    ``image_size`` (pixels) adds the visual observations; None: state observations only."""
    observation = {
        "joint_pos": Unbounded((n, 30), dtype=torch.float32),
        "joint_vel": Unbounded((n, 30), dtype=torch.float32),
        "touch": Bounded(0.0, 1.0, (n, 21), dtype=torch.float32),
        "hand_points": Unbounded((n, 10, 3), dtype=torch.float32),
        "aff_points": Unbounded((n, 20, 3), dtype=torch.float32),
        "hand_aff_dist": Unbounded((n, 200), dtype=torch.float32),
        "ctrl_target": Unbounded((n, 30), dtype=torch.float32),
        "touch_fraction": Bounded(0.0, 1.0, (n, 1), dtype=torch.float32),
        "object_index": Categorical(n_objects, shape=(n, 1), dtype=torch.int64),
        "episode_yaw_rad": Unbounded((n, 1), dtype=torch.float32),
        "reward_terms": Composite(
            {name: Unbounded((n, 1), dtype=torch.float32) for name in term_names}, shape=(n,)
        ),
        **{key: Binary(n=1, shape=(n, 1), dtype=torch.bool) for key in FLAG_KEYS},
    }
    if image_size is not None:
        size = (image_size, image_size)
        observation["rgb"] = Bounded(0, 255, (n, 3, *size), dtype=torch.uint8)
        observation["depth"] = Unbounded((n, 1, *size), dtype=torch.float32)
        observation["aff_map"] = Bounded(0.0, 1.0, (n, 1, *size), dtype=torch.float32)
    done = Composite(
        done=Categorical(2, shape=(n, 1), dtype=torch.bool),
        terminated=Categorical(2, shape=(n, 1), dtype=torch.bool),
        truncated=Categorical(2, shape=(n, 1), dtype=torch.bool),
        shape=(n,),
    )
    return (Composite(observation, shape=(n,)), Bounded(-1.0, 1.0, (n, 30), dtype=torch.float32),
            Unbounded((n, 1), dtype=torch.float32), done)


class GraspEnv(EnvBase):
    """TorchRL view of ``N`` ``dexvip.sim.environment.GraspEnvironment`` worlds (batch size ``[N]``).

    ``select_next_episodes`` fixes the objects and yaws of the next reset (the evaluation protocol uses it);
    otherwise every reset samples them.
    Seeding world ``i`` with ``seed + i`` makes the batch reproducible and its worlds distinct.
    """

    batch_locked = True

    def __init__(
        self,
        composer_envs: Sequence,
        reward_fn: RewardFunction,
        device: str | torch.device = "cpu",
        physics_threads: int = 1,
    ):
        super().__init__(device=device, batch_size=torch.Size([len(composer_envs)]))
        self._envs = list(composer_envs)
        self._stepper = WorldStepper(physics_threads)
        self._tasks = [e.task for e in self._envs]
        # Public: a training transform changes its terms' parameters over training (envs/reward_schedule.py).
        self.reward_function = reward_fn
        task = self._tasks[0]
        self._visual = task.config.visual
        self._n_objects = len(task.objects.names)
        self._term_names = reward_fn.term_names
        n = len(self._envs)
        specs = grasp_specs(n, self._n_objects, self._term_names, task.config.image_size if self._visual else None)
        self.observation_spec, self.action_spec, self.reward_spec, self.full_done_spec = specs
        self._observations: list[dict] = [e.task.task_observables for e in self._envs]
        self._last: list[dict | None] = [None] * n
        self._last_terms = np.zeros((n, len(self._term_names)), np.float32)
        self._diverged = np.zeros(n, bool)

    @property
    def composer_envs(self) -> list:
        return self._envs

    @property
    def object_names(self) -> tuple[str, ...]:
        return self._tasks[0].objects.names

    def set_object_weights(self, weights) -> None:
        """Every world's probability of each object for the episodes it samples next (``None``: uniform)."""
        for task in self._tasks:
            task.set_object_weights(weights)

    def _pack(self) -> dict:
        """Stack the worlds' latest observations into tensors (one conversion per key, not per world)."""
        last = self._last
        keys = STATE_KEYS + (VISUAL_KEYS if self._visual else ())
        out = {}
        for key in keys:
            stacked = np.stack([obs[key] for obs in last])
            if key != "rgb":
                stacked = stacked.astype(np.float32)
                if not np.isfinite(stacked.sum()):  # a diverged world's last observation
                    np.nan_to_num(stacked, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            out[key] = torch.from_numpy(stacked)
        quantities = [t.quantities for t in self._tasks]
        diverged = self._diverged
        out["touch_fraction"] = torch.tensor([[q.touch_fraction] for q in quantities], dtype=torch.float32)
        out["object_index"] = torch.tensor([[t.objects.active_index] for t in self._tasks], dtype=torch.int64)
        out["episode_yaw_rad"] = torch.tensor([[t.episode_yaw] for t in self._tasks], dtype=torch.float32)
        out["grasped"] = torch.tensor([[q.grasped and not d] for q, d in zip(quantities, diverged)])
        out["lifted"] = torch.tensor([[q.lifted and not d] for q, d in zip(quantities, diverged)])
        out["diverged"] = torch.from_numpy(diverged.copy()).unsqueeze(-1)
        terms = torch.from_numpy(self._last_terms.copy())
        out["reward_terms"] = TensorDict(
            {name: terms[:, i : i + 1] for i, name in enumerate(self._term_names)}, batch_size=self.batch_size
        )
        return out

    def select_next_episodes(self, objects: Sequence[int | None], yaws: Sequence[float | None]) -> None:
        """Fix world ``i``'s next episode: object ``objects[i]`` (index into the set) at yaw ``yaws[i]`` (rad);
        ``None`` samples it. Applies to the next reset of each world only.

        A method rather than reset-tensordict entries: ``TransformedEnv`` passes a reset's input to its base
        env without such entries.
        """
        if len(objects) != len(self._envs) or len(yaws) != len(self._envs):
            raise ValueError(f"select_next_episodes needs one object and one yaw per world ({len(self._envs)})")
        for task, index, yaw in zip(self._tasks, objects, yaws):
            task.select_next_episode(index, yaw)

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        n = len(self._envs)
        mask = np.ones(n, bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n).numpy()
        for i in np.flatnonzero(mask):
            self._last[i] = self._envs[i].reset().observation
            self._tasks[i].select_next_episode(None, None)
            self._last_terms[i] = 0.0
            self._diverged[i] = False
        out = self._pack()
        false = torch.zeros(n, 1, dtype=torch.bool)
        out.update(done=false, terminated=false.clone(), truncated=false.clone())
        return TensorDict(out, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict["action"].detach().cpu().numpy().astype(np.float64)
        n = len(self._envs)
        rewards = np.zeros(n, np.float32)
        ended = np.zeros(n, bool)
        for i, timestep in enumerate(self._stepper.step(self._envs, actions)):
            env = self._envs[i]
            if isinstance(timestep, SimulationError):
                # The hand drove the object through the table top (the task's check): end this episode only.
                log.warning("world %d: %s; episode ended as diverged", i, timestep)
                timestep = None
            observation = self._last[i] if timestep is None else timestep.observation
            diverged = (
                timestep is None
                or bool(timestep.last() and timestep.discount == 0.0)
                or not _state_is_finite(observation)
            )
            if diverged:
                self._last_terms[i] = 0.0
                if timestep is None or not timestep.last():
                    # Composer does not know the episode is over: its next step must start a new one.
                    env._reset_next_step = True  # noqa: SLF001
            self._diverged[i] = diverged
            self._last[i] = observation
            ended[i] = diverged or timestep.last()
        live = np.flatnonzero(~self._diverged)
        if len(live):
            batch = BatchQuantities.from_steps([self._tasks[i].quantities for i in live], self.object_names)
            total, terms = self.reward_function.batched(batch)
            rewards[live] = total.numpy()
            self._last_terms[live] = torch.stack([terms[name] for name in self._term_names], dim=1).numpy()
        out = self._pack()
        ended_t = torch.from_numpy(ended).unsqueeze(-1)
        out.update(
            reward=torch.from_numpy(rewards).unsqueeze(-1),
            done=ended_t,
            terminated=torch.zeros_like(ended_t),
            truncated=ended_t.clone(),
        )
        return TensorDict(out, batch_size=self.batch_size)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self._stepper.close()
        super().close(raise_if_closed=raise_if_closed)

    def _set_seed(self, seed: int | None) -> None:
        for i, env in enumerate(self._envs):
            # Composer's hooks share this RandomState object: reseed it in place, do not replace it.
            env.random_state.seed(None if seed is None else seed + i)
