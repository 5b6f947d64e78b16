"""The grasping world on MuJoCo Warp as a TorchRL ``EnvBase`` (``env.backend=mjwarp``): ``N`` worlds batched on
one device, stepped together.

Its specs are the composer env's (``dexvip.envs.grasp_env.grasp_specs``): the same observation keys and shapes,
the same reward terms under ``reward_terms``, the same flags and done/truncation, so transforms, the PPO loop,
the reward config and the metrics run unchanged on it. Everything per step is one batched torch computation
over ``wp.to_torch`` views of MJWarp's arrays (``dexvip.sim.warp_world``): observations, the reward terms
(``dexvip.rewards``, the composer backend's own), the success flags, divergence and resets; no world is
stepped alone.

As the composer env: episodes end by the time limit (``truncated``) or a physics blow-up (``truncated`` and
``diverged``, reward 0); each reset draws an object (uniform, or by ``set_object_weights``) and a yaw in
``env.yaw_range_deg`` per world, unless ``select_next_episodes`` fixed them; a partial reset (``_reset``)
restarts only its worlds. Observations are float32 whatever MJWarp's precision. State observations only
(``obs=state``): the visual ones need a renderer this backend does not drive.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase

from dexvip.envs.grasp_env import grasp_specs
from dexvip.rewards import RewardFunction
from dexvip.sim.warp_world import WarpSizes, WarpWorlds


class MJWarpGraspEnv(EnvBase):
    """TorchRL view of ``worlds`` MJWarp copies of a composer ``GraspEnvironment``'s world (batch ``[worlds]``),
    on MJWarp ``warp_device`` (``cpu`` or ``cuda:<i>``); its tensors are on the matching torch device."""

    batch_locked = True

    def __init__(self, composer_env, worlds: int, reward_fn: RewardFunction, warp_device: str, sizes: WarpSizes):
        self._world = WarpWorlds(composer_env, worlds, warp_device, sizes)
        super().__init__(device=self._world.torch_device, batch_size=torch.Size([worlds]))
        # Public: a training transform changes its terms' parameters over training (envs/reward_schedule.py).
        self.reward_function = reward_fn
        self._term_names = reward_fn.term_names
        specs = grasp_specs(worlds, len(self._world.object_names), self._term_names, None)
        self.observation_spec, self.action_spec, self.reward_spec, self.full_done_spec = specs
        self._generator = torch.Generator()
        self._object_weights: torch.Tensor | None = None
        self._next_objects: list[int | None] = [None] * worlds
        self._next_yaws: list[float | None] = [None] * worlds
        self._steps = torch.zeros(worlds, dtype=torch.int64, device=self.device)
        self._terms = torch.zeros(worlds, len(self._term_names), device=self.device)
        self._diverged = torch.zeros(worlds, dtype=torch.bool, device=self.device)

    @property
    def warp_worlds(self) -> WarpWorlds:
        return self._world

    @property
    def object_names(self) -> tuple[str, ...]:
        return self._world.object_names

    def set_object_weights(self, weights) -> None:
        """Every world's probability of each object for the episodes it samples next (``None``: uniform)."""
        if weights is not None:
            weights = torch.as_tensor(np.asarray(weights, dtype=np.float64))
            if weights.shape != (len(self.object_names),) or (weights < 0).any() or abs(float(weights.sum()) - 1) > 1e-6:
                raise ValueError(f"object weights must be {len(self.object_names)} probabilities, got {weights}")
        self._object_weights = weights

    def select_next_episodes(self, objects: Sequence[int | None], yaws: Sequence[float | None]) -> None:
        """Fix world ``i``'s next episode: object ``objects[i]`` (index into the set) at yaw ``yaws[i]`` (rad);
        ``None`` samples it. Applies to the next reset of each world only."""
        n = self.batch_size[0]
        if len(objects) != n or len(yaws) != n:
            raise ValueError(f"select_next_episodes needs one object and one yaw per world ({n})")
        self._next_objects, self._next_yaws = list(objects), list(yaws)

    def _episodes(self, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The objects and yaws of the worlds ``mask`` resets (every world's entry; only those are used), the
        selected ones where ``select_next_episodes`` fixed them, else drawn; the selections are then spent."""
        n = self.batch_size[0]
        objects, yaws = self._world.sample_episodes(self._generator, n, self._object_weights)
        for i in torch.nonzero(mask.cpu()).reshape(-1).tolist():
            if self._next_objects[i] is not None:
                objects[i] = self._next_objects[i]
            if self._next_yaws[i] is not None:
                yaws[i] = self._next_yaws[i]
            self._next_objects[i] = self._next_yaws[i] = None
        return objects, yaws

    def _observation(self, q) -> dict:
        """The observations and flags of the worlds' quantities ``q`` (a ``BatchQuantities``)."""
        world = self._world
        valid = ~self._diverged
        out = {
            "joint_pos": q.joint_pos,
            "joint_vel": q.joint_vel,
            "touch": q.touch,
            "hand_points": q.hand_points,
            "aff_points": q.aff_points,
            "hand_aff_dist": q.hand_aff_dist.flatten(1),
            "ctrl_target": torch.as_tensor(world.ctrl_target, device=self.device),
        }
        # A diverged world's last state is not finite: zeros, as the composer env reports it.
        out = {k: torch.nan_to_num(v.to(torch.float32), nan=0.0, posinf=0.0, neginf=0.0) for k, v in out.items()}
        n = self.batch_size[0]
        out.update(
            touch_fraction=q.touch_fraction.to(torch.float32).reshape(n, 1),
            object_index=world.object_index.reshape(n, 1).clone(),
            episode_yaw_rad=world.episode_yaw.to(torch.float32).reshape(n, 1),
            grasped=(q.grasped & valid).reshape(n, 1),
            lifted=(q.lifted & valid).reshape(n, 1),
            diverged=self._diverged.reshape(n, 1).clone(),
            reward_terms=TensorDict(
                {name: self._terms[:, i : i + 1].clone() for i, name in enumerate(self._term_names)},
                batch_size=self.batch_size,
            ),
        )
        return out

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool, device=self.device)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n).to(self.device)
        objects, yaws = self._episodes(mask)
        self._world.reset(mask, objects, yaws)
        self._steps[mask] = 0
        self._terms[mask] = 0.0
        self._diverged[mask] = False
        out = self._observation(self._world.quantities())
        false = torch.zeros(n, 1, dtype=torch.bool, device=self.device)
        out.update(done=false, terminated=false.clone(), truncated=false.clone())
        return TensorDict(out, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        n = self.batch_size[0]
        world = self._world
        world.step(tensordict["action"].detach().cpu().numpy())
        self._steps += 1
        q = world.quantities()
        self._diverged = world.diverged(q)
        reward, terms = self.reward_function.batched(q)
        valid = ~self._diverged
        self._terms = torch.stack([terms[name] for name in self._term_names], dim=1).to(torch.float32)
        self._terms[~valid] = 0.0
        reward = torch.where(valid, reward, 0.0).to(torch.float32)
        out = self._observation(q)
        ended = (self._diverged | (self._steps >= world.episode_steps)).reshape(n, 1)
        out.update(
            reward=reward.reshape(n, 1),
            done=ended,
            terminated=torch.zeros_like(ended),
            truncated=ended.clone(),
        )
        return TensorDict(out, batch_size=self.batch_size)

    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            self._generator.seed()
        else:
            self._generator.manual_seed(seed)
