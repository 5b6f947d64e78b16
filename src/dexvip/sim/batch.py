"""The task's per-step quantities of ``N`` worlds at once, as torch tensors (the batched ``StepQuantities``).

The reward terms (``dexvip.rewards.terms``) read it. A batched backend (``dexvip.sim.warp_world``) fills one
per control step on its device; the composer backend stacks its worlds' ``StepQuantities`` into one
(``from_steps``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import torch

from dexvip.sim.task import StepQuantities


@dataclasses.dataclass
class BatchQuantities:
    """``StepQuantities`` of ``N`` worlds (world frame, metres; leading dimension ``N``). ``object_index`` indexes
    ``object_names`` (the set's names, shared by every world)."""

    object_names: tuple[str, ...]
    object_index: torch.Tensor  # (N,) int64
    grasped: torch.Tensor  # (N,) bool
    lifted: torch.Tensor  # (N,) bool
    hand_object_contact: torch.Tensor  # (N,) bool
    object_table_contact: torch.Tensor  # (N,) bool
    hand_table_contact: torch.Tensor  # (N,) bool
    touch: torch.Tensor  # (N, 21) bool
    touch_fraction: torch.Tensor  # (N,)
    hand_points: torch.Tensor  # (N, 10, 3)
    aff_points: torch.Tensor  # (N, 20, 3)
    hand_aff_dist: torch.Tensor  # (N, 10, 20)
    object_pos: torch.Tensor  # (N, 3)
    object_quat: torch.Tensor  # (N, 4) w x y z
    object_com: torch.Tensor  # (N, 3)
    object_lift: torch.Tensor  # (N,)
    joint_pos: torch.Tensor  # (N, 30)
    joint_vel: torch.Tensor  # (N, 30)

    @classmethod
    def from_steps(cls, steps: Sequence[StepQuantities], object_names: Sequence[str]) -> BatchQuantities:
        """The batch of per-world ``steps`` (float64, on the CPU): one stack per array field, one per kind of
        scalar (the composer backend builds one at every control step)."""
        names = tuple(object_names)
        arrays = {name: torch.from_numpy(np.stack([np.asarray(getattr(q, name)) for q in steps]))
                  for name in _ARRAY_FIELDS}
        flags = torch.from_numpy(np.array([[getattr(q, name) for name in _FLAG_FIELDS] for q in steps], bool))
        scalars = torch.from_numpy(np.array([[getattr(q, name) for name in _SCALAR_FIELDS] for q in steps], np.float64))
        return cls(
            object_names=names,
            object_index=torch.tensor([names.index(q.object_name) for q in steps]),
            **{name: flags[:, j] for j, name in enumerate(_FLAG_FIELDS)},
            **{name: scalars[:, j] for j, name in enumerate(_SCALAR_FIELDS)},
            **arrays,
        )


_FLAG_FIELDS = ("grasped", "lifted", "hand_object_contact", "object_table_contact", "hand_table_contact")
_SCALAR_FIELDS = ("touch_fraction", "object_lift")
_ARRAY_FIELDS = ("touch", "hand_points", "aff_points", "hand_aff_dist", "object_pos", "object_quat", "object_com",
                 "joint_pos", "joint_vel")
