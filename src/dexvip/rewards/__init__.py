"""Reward terms and their construction from the ``reward`` config group."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dexvip.rewards.terms import (
    AffordanceReward,
    ComReward,
    LiftReward,
    PoseReward,
    ReachReward,
    RewardFunction,
    SuccessReward,
    TablePenalty,
    TouchReward,
    chamfer_distance,
)

__all__ = [
    "AffordanceReward", "ComReward", "LiftReward", "PoseReward", "ReachReward", "RewardFunction", "SuccessReward", "TablePenalty", "TouchReward",
    "chamfer_distance", "make_reward_function",
]


def make_reward_function(reward_cfg, target_pose: Callable[[str], np.ndarray] | None) -> RewardFunction:
    """The reward of a ``reward`` config (weights ``succ``, ``aff``, ``pose``, ``touch``, ``com``,
    ``lift``, ``table``, ``reach``; ``lift_height`` and ``lift_on_table`` for R_lift (and R_aff's grasp bonus), ``table_while_grasped`` for R_table, ``reach_radius`` for R_reach).

    ``target_pose(object_name) -> (30,)`` comes from the priors file; it is needed only when ``pose`` ≠ 0.
    """
    terms = [
        (reward_cfg.succ, SuccessReward()),
        (reward_cfg.aff, AffordanceReward(threshold=reward_cfg.aff_threshold, distance_cap=reward_cfg.aff_distance_cap,
                                          grasped_scale=reward_cfg.aff_grasped_scale,
                                          grasp_bonus=reward_cfg.aff_grasp_bonus, grasp_radius=reward_cfg.aff_grasp_radius,
                                          grasp_falloff=reward_cfg.aff_grasp_falloff,
                                          grasp_bonus_on_table=float(reward_cfg.lift_on_table))),
        (reward_cfg.touch, TouchReward(fraction=reward_cfg.touch_fraction_threshold)),
        (reward_cfg.com, ComReward()),
        (reward_cfg.lift, LiftReward(height=reward_cfg.lift_height, on_table=float(reward_cfg.lift_on_table))),
        (reward_cfg.table, TablePenalty(while_grasped=bool(reward_cfg.table_while_grasped))),
        (reward_cfg.reach, ReachReward(radius=reward_cfg.reach_radius)),
    ]
    if reward_cfg.pose:
        if target_pose is None:
            raise ValueError("reward.pose is non-zero but no priors file is configured (priors.path)")
        terms.append(
            (reward_cfg.pose, PoseReward(target_pose, dict(reward_cfg.pose_weights), reward_cfg.touch_fraction_threshold))
        )
    return RewardFunction(terms)
