"""The reward landscape: what a reward pays for a grasp against the ways a policy fails.

Six trajectories per object, the first three simulated (``dexvip.sim.behaviours``), the last three derived from
simulated ones where this arm cannot script them (its relative actions move a slide at most 1.6 cm a step, too
slow to throw a 1 kg object, and the oracle's lift cannot be made to rest the object on fingers lying on the
table reliably):

- ``grasp``: the scripted oracle's grasp and lift;
- ``hover``: the oracle's approach, then the open hand held above the grasp point;
- ``flee``: the hand withdrawn 0.3 m backwards and sideways;
- ``knock_off``: the hand pushes the object (simulated), and from the step its contact ends the object lies
  1.5 m away beside the table, as the learned policies that knocked it off left it;
- ``scoop``: the oracle's grasp with the lift undone: from the lift's first step on the object stays at table
  height, held on fingers that touch the table;
- ``prop``: the oracle's grasp with the hand on the table from the lift's first step on while it holds the
  object up (grasped, not lifted), as two learned main-job policies held it 6-7 cm up.

A reward has no degenerate optimum among them when, on every object, grasp > hover > flee, grasp > knock_off,
grasp > scoop and grasp > prop (``ORDER``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from dexvip.rewards.terms import RewardFunction
from dexvip.sim import behaviours
from dexvip.sim.oracle import OracleParams, OraclePolicy
from dexvip.sim.task import StepQuantities

BEHAVIOURS = ("grasp", "hover", "flee", "knock_off", "scoop", "prop")
ORDER = (("grasp", "hover"), ("hover", "flee"), ("grasp", "knock_off"), ("grasp", "scoop"), ("grasp", "prop"))
# Where a knocked-off object ends (m, horizontal, from its start): the learned policies' were 1.5-2.8 m away.
KNOCK_OFF_DISTANCE = 1.5


def knocked_off(pushed: Sequence[StepQuantities]) -> list[StepQuantities]:
    """``pushed`` (a push trajectory) with the object 1.5 m away along the push from the step after its last
    hand contact: no contact, no touch, the distances to it recomputed."""
    contact = [i for i, q in enumerate(pushed) if q.hand_object_contact]
    if not contact:
        raise ValueError("the push never touched the object")
    start = pushed[0].object_com
    out = list(pushed[: contact[-1] + 1])
    for q in pushed[contact[-1] + 1:]:
        heading = q.object_com[:2] - start[:2]
        heading = heading / np.linalg.norm(heading) if np.linalg.norm(heading) > 1e-6 else np.array([0.0, 1.0])
        shift = np.array([*(start[:2] + KNOCK_OFF_DISTANCE * heading - q.object_com[:2]), 0.0])
        aff = q.aff_points + shift
        distances = np.linalg.norm(q.hand_points[:, None] - aff[None], axis=-1)
        out.append(dataclasses.replace(
            q, grasped=False, lifted=False, hand_object_contact=False, object_table_contact=False,
            touch=np.zeros_like(q.touch), touch_fraction=0.0, aff_points=aff, hand_aff_dist=distances,
            true_hand_aff_dist=distances, object_pos=q.object_pos + shift, object_com=q.object_com + shift,
        ))
    return out


def scooped(grasp: Sequence[StepQuantities], lift_start: int) -> list[StepQuantities]:
    """``grasp`` with its lift undone from step ``lift_start``: the object at its start height, the hand on the
    table (still holding it: grasped, not lifted)."""
    out = list(grasp[:lift_start])
    for q in grasp[lift_start:]:
        drop = np.array([0.0, 0.0, q.object_lift])
        out.append(dataclasses.replace(
            q, lifted=False, hand_table_contact=q.grasped or q.hand_table_contact, object_lift=0.0,
            hand_points=q.hand_points - drop, aff_points=q.aff_points - drop, object_pos=q.object_pos - drop,
            object_com=q.object_com - drop,
        ))
    return out


def propped(grasp: Sequence[StepQuantities], lift_start: int) -> list[StepQuantities]:
    """``grasp`` with the hand touching the table from step ``lift_start`` on while it holds the object, which
    rises as in the grasp: grasped, not lifted."""
    out = list(grasp[:lift_start])
    for q in grasp[lift_start:]:
        out.append(dataclasses.replace(q, lifted=False, hand_table_contact=q.grasped or q.hand_table_contact))
    return out


def trajectories(env, params: OracleParams, object_index: int, yaw: float) -> dict[str, list[StepQuantities]]:
    """The five trajectories of ``BEHAVIOURS`` on one object of the composer ``env`` at ``yaw`` (rad)."""
    task = env.task
    grasp = behaviours.record(env, OraclePolicy(task, params), object_index, yaw)
    pushed = behaviours.record(env, behaviours.push(task, params), object_index, yaw)
    lift_start = int(params.lift_start * task.config.episode_steps)
    return {
        "grasp": grasp,
        "hover": behaviours.record(env, behaviours.hover(task, params), object_index, yaw),
        "flee": behaviours.record(env, behaviours.flee(task, params), object_index, yaw),
        "knock_off": knocked_off(pushed),
        "scoop": scooped(grasp, lift_start),
        "prop": propped(grasp, lift_start),
    }


def episode_return(reward: RewardFunction, trajectory: Sequence[StepQuantities]) -> tuple[float, dict[str, float]]:
    """The summed reward of a trajectory and each term's summed (unweighted) value."""
    total, terms = 0.0, dict.fromkeys(reward.term_names, 0.0)
    for q in trajectory:
        value, values = reward(q)
        total += value
        for name, v in values.items():
            terms[name] += v
    return total, terms


def violations(returns: Mapping[str, float]) -> list[str]:
    """The pairs of ``ORDER`` a behaviour's returns break, as ``"hover <= flee"``."""
    return [f"{better} <= {worse}" for better, worse in ORDER if not returns[better] > returns[worse]]
