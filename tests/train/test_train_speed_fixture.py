"""``bench/train_speed.py`` starts its rows from ``bench/data/quickstart_policy.pt``: that checkpoint must keep
loading into the quickstart's env as the quickstart's settings change (its normaliser statistics in place, the
state it predates the env's own)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[2]


def load_bench_module():
    spec = importlib.util.spec_from_file_location("train_speed", REPO / "bench" / "train_speed.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_fixture_policy_loads_into_the_quickstarts_env_with_its_statistics():
    from dexvip.agents.models import make_actor_critic
    from dexvip.envs.factory import make_env

    bench = load_bench_module()
    cfg = bench.compose([])
    fixture = REPO / "bench" / "data" / "quickstart_policy.pt"
    saved = torch.load(fixture, map_location="cpu", weights_only=False)
    env = make_env(cfg, 1, seed=0, normalize=True)
    try:
        actor, critic = make_actor_critic(cfg.agent.model, cfg.obs.name, 30, cfg.obs.image_size)
        state = bench.load_policy(actor, critic, fixture, env.transform)
        env.transform.load_state_dict(state)
        loaded = env.transform.state_dict()
        for name, value in saved["env_transform"].items():
            if isinstance(value, dict):
                assert value.keys() == loaded[name].keys()
                assert all(torch.equal(value[k], loaded[name][k]) for k in value)
            else:
                assert torch.equal(value, loaded[name]), name
        # The quickstart's hold counts steps; the fixture predates it and starts the count at 0.
        extra = set(loaded) - set(saved["env_transform"])
        assert extra == {n for n in loaded if n.endswith(".steps")} and extra
        assert all(int(loaded[n]) == 0 for n in extra)
        prefix = "actor_network_params."
        actor_state = actor.state_dict()
        assert all(torch.equal(v, actor_state[k[len(prefix):]]) for k, v in saved["loss"].items() if k.startswith(prefix))
    finally:
        env.close()
