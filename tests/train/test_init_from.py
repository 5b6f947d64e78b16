"""``init_from``: a new run that starts from another run's checkpoint, under other noise or another critic."""

from __future__ import annotations

import re

import pytest
import torch

from dexvip.errors import UserError
from dexvip.evaluation.worlds import observation_stats
from dexvip.training.checkpoint import load_checkpoint
from dexvip.training.loop import Trainer
from tests.conftest import compose_config

SMOKE = ("experiment=smoke", "eval.after_training=false")
# noise=heavy with the quickstart's critic: the value reads noise-free copies of the noised observations.
HEAVY_TRUE_CRITIC = ("noise=heavy", "agent.model.critic_inputs=true_state_shared_encoder")


def _trained_looking_run(run_dir, *overrides: str) -> Trainer:
    """A run whose weights, learning rate and statistics differ from a new run's, checkpointed at 200 frames."""
    trainer = Trainer(compose_config(*SMOKE, *overrides), run_dir)
    torch.manual_seed(1)
    with torch.no_grad():
        for parameter in trainer.loss.parameters():
            parameter.add_(torch.randn_like(parameter))
    trainer.optimizer.param_groups[0]["lr"] = 1.23e-5  # as an adaptive rate leaves it
    trainer.env.rollout(3)  # the normaliser sees a few observations
    trainer.frames = 200
    trainer.save()
    return trainer


def _value_head(trainer: Trainer) -> dict[str, torch.Tensor]:
    critic = trainer.loss.critic_network
    head = getattr(critic, "value_head", critic)
    return {key: value.clone() for key, value in head.state_dict().items()}


@pytest.mark.parametrize("source, target", [((), HEAVY_TRUE_CRITIC), (HEAVY_TRUE_CRITIC, ())])
def test_a_new_run_starts_from_the_weights_optimiser_and_statistics_of_another(tmp_path, source, target):
    before = _trained_looking_run(tmp_path / "source", *source)
    checkpoint = tmp_path / "source" / "checkpoints" / "last.pt"
    after = Trainer(compose_config(*SMOKE, *target, f"init_from={checkpoint}"), tmp_path / "target")
    assert after.frames == 0 and after.iteration == 0
    actor_before, actor_after = before.actor.state_dict(), after.actor.state_dict()
    assert actor_before.keys() == actor_after.keys()
    assert all(torch.equal(actor_before[key], actor_after[key]) for key in actor_before)
    assert _value_head(before).keys() == _value_head(after).keys()
    assert all(torch.equal(value, _value_head(after)[key]) for key, value in _value_head(before).items())
    assert after.optimizer.param_groups[0]["lr"] == 1.23e-5
    assert after.optimizer.state_dict()["state"].keys() == before.optimizer.state_dict()["state"].keys()
    stats_before = observation_stats(load_checkpoint(checkpoint)["env_transform"])
    stats_after = observation_stats(after.env.transform.state_dict())
    for name, value in stats_after.items():
        # A noise-free copy the source did not keep starts from the observation's own statistics.
        kept = name if name in stats_before else name.replace(".-|-.true_", ".-|-.")
        assert torch.equal(value, stats_before[kept]), name
    if target:
        assert any(".-|-.true_" in name for name in stats_after)
    before.close()
    after.close()


def test_a_run_that_resumes_its_own_checkpoint_ignores_init_from(tmp_path):
    _trained_looking_run(tmp_path / "source").close()
    checkpoint = tmp_path / "source" / "checkpoints" / "last.pt"
    overrides = (*SMOKE, f"init_from={checkpoint}", "resume=auto")
    first = Trainer(compose_config(*overrides), tmp_path / "target")
    first.frames = 400
    first.save()
    first.close()
    resumed = Trainer(compose_config(*overrides), tmp_path / "target")
    assert resumed.frames == 400
    resumed.close()


def test_init_from_a_missing_or_foreign_checkpoint_names_the_key_and_the_file(tmp_path):
    missing = tmp_path / "nowhere.pt"
    with pytest.raises(UserError, match=re.escape(f"init_from: checkpoint not found: {missing}")):
        Trainer(compose_config(*SMOKE, f"init_from={missing}"), tmp_path / "a")
    _trained_looking_run(tmp_path / "source").close()
    checkpoint = tmp_path / "source" / "checkpoints" / "last.pt"
    # Another network size: the weights do not fit.
    with pytest.raises(UserError, match=re.escape(f"init_from={checkpoint}: does not match this run's model")):
        Trainer(compose_config(*SMOKE, f"init_from={checkpoint}", "agent.model.motor_hidden=[32,32]"), tmp_path / "b")
