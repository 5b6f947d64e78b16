"""R_lift's pay for a hand on the table over training (reward.lift_on_table_from)."""

from __future__ import annotations

import pytest
import torch

from dexvip.envs.factory import make_env, make_env_transforms
from dexvip.envs.reward_schedule import LiftOnTableSwitch
from tests.conftest import compose_config

WORLDS = 2


def _switch(env) -> LiftOnTableSwitch:
    (switch,) = [t for t in env.transform if isinstance(t, LiftOnTableSwitch)]
    return switch


def _on_table(env) -> float:
    return env.base_env.reward_function.term("lift").on_table


def _bonus_on_table(env) -> float:
    return env.base_env.reward_function.term("aff").grasp_bonus_on_table


def _step(env, steps: int) -> None:
    td = env.reset()
    for _ in range(steps):
        td["action"] = torch.zeros(WORLDS, 30)
        td = env.step(td)["next"]


@pytest.mark.slow
def test_r_lift_is_paid_in_full_on_the_table_until_the_frame_then_at_its_fraction_and_a_resume_keeps_it():
    # One collector process of WORLDS worlds (smoke: one process): a step is WORLDS training frames.
    cfg = compose_config("experiment=smoke", "shaping=cpu", "collector.workers=1", "reward.lift_on_table=0.25",
                         f"reward.lift_on_table_from={5 * WORLDS}", "reward.aff_grasp_bonus=20")
    env = make_env(cfg, WORLDS, seed=0, normalize=True)
    _step(env, 4)
    assert _on_table(env) == 1.0 and _bonus_on_table(env) == 1.0
    _step(env, 1)
    assert _switch(env).steps == 5 and _on_table(env) == 0.25 and _bonus_on_table(env) == 0.25
    # The step count is in the env's state (checkpoints): a resumed env pays at the fraction from its first reset.
    resumed = make_env(cfg, WORLDS, seed=1, normalize=True, transform_state=env.transform.state_dict())
    _step(resumed, 0)
    assert _on_table(resumed) == 0.25


def test_without_training_frames_or_a_frame_r_lift_is_paid_as_the_config_says():
    cfg = compose_config("experiment=smoke", "shaping=cpu", "reward.lift_on_table=0.25", "reward.lift_on_table_from=100")
    assert [t for t in make_env_transforms(cfg, normalize=False, training_frames_per_step=WORLDS)
            if isinstance(t, LiftOnTableSwitch)]
    # Evaluation builds its transforms without training frames: the term's own fraction, no switch.
    assert not [t for t in make_env_transforms(cfg, normalize=False) if isinstance(t, LiftOnTableSwitch)]
    assert not [t for t in make_env_transforms(compose_config("experiment=smoke", "shaping=cpu", "reward.lift_on_table=0.25",
                                                              "reward.lift_on_table_from=null"),
                                               normalize=False, training_frames_per_step=WORLDS)
                if isinstance(t, LiftOnTableSwitch)]


@pytest.mark.parametrize("steps, paid", [(0, 1.0), (9, 1.0), (10, 1.0), (12, 0.625), (14, 0.25), (30, 0.25)])
def test_with_a_fade_r_lift_s_pay_on_the_table_falls_linearly_to_its_fraction(steps, paid):
    # 10 frames a step: in full until 100 frames, then from 1 to 0.25 over the next 40 frames.
    switch = LiftOnTableSwitch(100, 10, 0.25, fade_frames=40)
    switch.steps.fill_(steps)
    assert switch.paid_on_table == pytest.approx(paid)


def test_the_fade_reaches_the_env_s_terms_through_the_config():
    cfg = compose_config("experiment=smoke", "shaping=cpu", "reward.lift_on_table=0", "reward.lift_on_table_from=100",
                         "reward.lift_on_table_fade=300")
    (switch,) = [t for t in make_env_transforms(cfg, normalize=False, training_frames_per_step=WORLDS)
                 if isinstance(t, LiftOnTableSwitch)]
    assert (switch.from_frames, switch.fade_frames, switch.fraction) == (100, 300, 0.0)
