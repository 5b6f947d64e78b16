"""R_lift's pay for a hand on the table over training (``reward.lift_on_table_from``), and R_aff's grasp bonus's
with it.

A policy finds its first grasps with the hand on the table (a prop), paid by R_lift in full; paid less there
from the first frame, two seeds never grasped, and paid in full throughout, two of four seeds kept the prop
(results/learning). :class:`LiftOnTableSwitch` pays it in full until a frame count, then at the fraction of the
reward config (``reward.lift_on_table``), which the env's own term holds (and evaluation uses): at once, or
falling linearly to it over ``reward.lift_on_table_fade`` frames.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform


class LiftOnTableSwitch(Transform):
    """R_lift in full while the grasping hand touches the table until ``from_frames`` training frames, then at
    ``fraction``, reached linearly over ``fade_frames`` frames after ``from_frames`` (0: at once). It sets the
    ``on_table`` of the base env's ``lift`` term, and the ``grasp_bonus_on_table`` of its ``aff`` term where it
    has one (the grasp's pay on the table, one rule for both). It counts the env's steps (a persistent buffer,
    so checkpoints hold it and a resumed run switches at the same frame); a step of this process's env is
    ``frames_per_step`` training frames. A step's reward uses the value set after the step before it."""

    def __init__(self, from_frames: int, frames_per_step: int, fraction: float, fade_frames: int = 0):
        super().__init__(in_keys=[], out_keys=[])
        self.from_frames, self.frames_per_step, self.fraction = int(from_frames), int(frames_per_step), float(fraction)
        self.fade_frames = int(fade_frames)
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))
        self._applied: float | None = None

    @property
    def paid_on_table(self) -> float:
        """The share of R_lift paid with the hand on the table now."""
        past = int(self.steps) * self.frames_per_step - self.from_frames
        if past < 0:
            return 1.0
        if past >= self.fade_frames:
            return self.fraction
        return 1.0 - (1.0 - self.fraction) * past / self.fade_frames

    def _set_pay(self) -> None:
        value = self.paid_on_table
        if value != self._applied:
            reward = self.parent.base_env.reward_function
            reward.set_term("lift", on_table=value)
            if "aff" in reward.term_names:
                reward.set_term("aff", grasp_bonus_on_table=value)
            self._applied = value

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self._set_pay()
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self.steps += 1
        self._set_pay()
        return next_tensordict
