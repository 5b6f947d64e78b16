"""Whether the scripted oracle (``dexvip.sim.oracle``) lifts each object of a set, over evenly spaced yaws:
the proof that every object is graspable in this world.

    python -m dexvip.evaluation.oracle_lift [objects=quick] [yaws=4] [oracle.lift_height=0.2]

Config ``conf/oracle.yaml`` (schema ``OracleRunConfig``), Hydra overrides on the command line; prints each
object's lift rate and lifted steps, then how many objects were lifted at least once.
"""

from __future__ import annotations

import dataclasses

from dexvip import config
from dexvip.cli import register_schemas, run_hydra
from dexvip.sim.oracle import OracleEpisode, OracleParams, OraclePolicy, evaluate, summary_line
from dexvip.sim.world import load_assets, make_world
from dexvip.validation import check_oracle_config


@dataclasses.dataclass
class OracleRunConfig:
    """Schema of ``conf/oracle.yaml``: the world (env, obs, objects groups), the oracle's parameters, the
    number of evenly spaced yaws in [0, 180) degrees per object, and the world's seed."""

    env: config.EnvConfig = dataclasses.field(default_factory=config.EnvConfig)
    obs: config.ObsConfig = dataclasses.field(default_factory=config.ObsConfig)
    objects: config.ObjectsConfig = dataclasses.field(default_factory=config.ObjectsConfig)
    oracle: OracleParams = dataclasses.field(default_factory=OracleParams)
    yaws: int = 10
    seed: int = 0


def run(cfg) -> dict[str, list[OracleEpisode]]:
    """Evaluate the oracle on ``cfg.objects`` (an ``OracleRunConfig``) and print per-object rates, then the summary."""
    check_oracle_config(cfg)
    params = OracleParams.from_config(cfg.oracle)
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=cfg.seed)
    results = evaluate(env, OraclePolicy(env.task, params), cfg.yaws)
    print(summary_line(results))
    return results


SCHEMAS = {"oracle_schema": OracleRunConfig}


def register_configs() -> None:
    """Register the schema of ``conf/oracle.yaml`` (``defaults: [oracle_schema, ...]``)."""
    register_schemas(SCHEMAS)


def main() -> None:
    run_hydra("oracle", run, SCHEMAS)


if __name__ == "__main__":
    main()
