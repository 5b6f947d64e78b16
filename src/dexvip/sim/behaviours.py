"""Scripted behaviours besides the oracle's grasp, each one a way a policy can fail: hover over the object, flee
from it, push it. A reward (with its shaping) must pay each of them less than the grasp
(``dexvip.rewards.landscape``); they are the oracle's own plan followed on another timeline, with the arm's slides
shifted.

The arm's three slides (``ARTx``, ``ARTy``, ``ARTz``) move the hand along world -x (sideways), +z (up) and +y
(towards the object, which stands in front of the hand's start); offsets are in metres of slide travel.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from dexvip.sim.oracle import OracleParams, OraclePolicy
from dexvip.sim.task import StepQuantities

SIDEWAYS, UP, FORWARD = 0, 1, 2  # indices of ARTx, ARTy, ARTz in the hand's joints


def _ramp(step: int, start: int, end: int) -> float:
    return float(np.clip((step - start) / max(end - start, 1), 0.0, 1.0))


class ScriptedBehaviour(OraclePolicy):
    """The oracle's plan at ``timeline(step)`` instead of ``step`` (a held phase: ``min(step, k)``), the arm's six
    joint targets shifted by ``arm_offset(step)`` (m or rad), and no trial plans (the rules' own plan)."""

    def __init__(
        self,
        task,
        params: OracleParams,
        timeline: Callable[[int], int],
        arm_offset: Callable[[int], np.ndarray] | None = None,
    ):
        super().__init__(task, dataclasses.replace(params, trials=0))
        self._timeline = timeline
        self._arm_offset = arm_offset

    def _joint_targets(self, plan, targets, step: int) -> np.ndarray:
        joints = super()._joint_targets(plan, targets, self._timeline(step))
        if self._arm_offset is not None:
            joints[:6] = joints[:6] + self._arm_offset(step)
        return joints


def phase_steps(params: OracleParams, episode_steps: int) -> dict[str, int]:
    """The control steps at which the oracle's approach and descent end."""
    return {"approach": int(params.approach_end * episode_steps), "descend": int(params.descend_end * episode_steps)}


def hover(task, params: OracleParams) -> ScriptedBehaviour:
    """Approach as the oracle does and stay there, the open hand above the grasp point (``hover_height``)."""
    approach = phase_steps(params, task.config.episode_steps)["approach"]
    return ScriptedBehaviour(task, params, lambda step: min(step, approach))


def flee(task, params: OracleParams, distance: float = 0.3) -> ScriptedBehaviour:
    """Keep the start pose and withdraw the arm ``distance`` m backwards and sideways over the first 60 steps."""
    def offset(step: int) -> np.ndarray:
        out = np.zeros(6)
        out[FORWARD] = -distance * _ramp(step, 0, 60)
        out[SIDEWAYS] = distance * _ramp(step, 0, 60)
        return out

    return ScriptedBehaviour(task, params, lambda step: 0, offset)


def push(task, params: OracleParams) -> ScriptedBehaviour:
    """Descend as the oracle does with the hand open, then drive the arm forwards through the object (it
    touches and shoves it; the arm is too slow to throw a 1 kg object off the table, see ``knocked_off``)."""
    descend = phase_steps(params, task.config.episode_steps)["descend"] - 10

    def offset(step: int) -> np.ndarray:
        out = np.zeros(6)
        out[UP] = -0.1 * _ramp(step, descend, descend + 10)
        out[FORWARD] = 0.6 * _ramp(step, descend, descend + 50)
        return out

    return ScriptedBehaviour(task, params, lambda step: min(step, descend), offset)


def record(env, policy, object_index: int, yaw: float) -> list[StepQuantities]:
    """One episode of the composer ``env`` under ``policy`` on object ``object_index`` at ``yaw`` (rad): the
    task's quantities after every control step (copies)."""
    env.task.select_next_episode(object_index, yaw)
    timestep = env.reset()
    out = []
    while not timestep.last():
        timestep = env.step(policy(env.physics))
        out.append(dataclasses.replace(env.task.quantities))
    return out
