"""The scripted oracle (``dexvip.sim.oracle``) evaluated as a policy with the paper's protocol and metrics:
the reference a learned policy's Functionality and Posture are read against, since the oracle grasps at the
affordance region by construction.

    python -m dexvip.evaluation.oracle [training overrides] [--episodes-per-object 10] [--out DIR] [--workers 2]

The world is the training config's that the overrides give (``python -m dexvip.train``'s groups and keys, e.g.
``objects=all env.action_mode=absolute``), without noise or observation normalisation (the oracle reads the
simulator); the oracle's parameters are ``conf/oracle.yaml``'s. Results are written as a checkpoint's
evaluation is (``results.json``, ``per_object.csv``, ``episodes.csv``) to ``--out`` (default
``outputs/oracle_eval``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dexvip.errors import UserError
from dexvip.evaluation.policies import WorldPolicy
from dexvip.evaluation.posture import PostureJudge
from dexvip.evaluation.protocol import episode_schedule, evaluation_protocol, run_object_names
from dexvip.evaluation.rollout import Evaluation, evaluate_episodes
from dexvip.evaluation.tables import report_evaluation, summary_line
from dexvip.evaluation.worlds import WorldSettings
from dexvip.evaluation.writers import write_evaluation
from dexvip.sim.world import action_mode_name
from dexvip.validation import check_run_config, positive_int


class OracleFactory:
    """``task -> OraclePolicy`` with fixed parameters; a class (not a lambda) so it pickles to worker processes."""

    def __init__(self, params: dict):
        self.params = params

    def __call__(self, task):
        from dexvip.sim.oracle import OracleParams, OraclePolicy

        return OraclePolicy(task, OracleParams.from_config(self.params))


def oracle_world_config(cfg: DictConfig) -> DictConfig:
    """The training config ``cfg`` with no noise and no observation normalisation: the oracle's world."""
    world = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for key in ("proprio_std", "action_std", "pixel_amplitude", "tracking_std", "freeze_prob"):
        world.noise[key] = 0
    world.noise.name = "none"
    world.collector.normalize_observations = False
    return world


def evaluate_oracle(cfg: DictConfig, oracle_params: dict, episodes_per_object: int, out_dir: Path,
                    workers: int = 1, worlds: int = 10) -> Evaluation:
    """The oracle on ``episodes_per_object`` episodes of each object of ``cfg`` (a training config), with the
    stability test and ``cfg.eval``'s protocol; writes and prints the results."""
    world = oracle_world_config(cfg)
    names = run_object_names(world)
    specs = episode_schedule(names, episodes_per_object)
    protocol = evaluation_protocol(world, world.eval, stability=True)
    posture = PostureJudge.of_run(world)
    settings = WorldSettings(OmegaConf.to_container(world), None)
    evaluation = evaluate_episodes(settings, WorldPolicy(OracleFactory(oracle_params)), specs, protocol, posture,
                                   worlds, workers)
    run = {"policy": "oracle", "objects": list(names), "action_mode": action_mode_name(world.env),
           "priors": posture.priors_path, "episodes_per_object": episodes_per_object}
    write_evaluation(out_dir, evaluation, run)
    report_evaluation(evaluation, out_dir)
    return evaluation


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dexvip.evaluation.oracle", description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="training config overrides (group=option, key=value)")
    parser.add_argument("--episodes-per-object", type=positive_int, default=10)
    parser.add_argument("--out", type=Path, default=Path("outputs/oracle_eval"))
    parser.add_argument("--workers", type=positive_int, default=1)
    args = parser.parse_args(argv)
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from dexvip import paths
    from dexvip.config import register_configs

    register_configs()
    try:
        with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
            cfg = compose("config", overrides=list(args.overrides))
        check_run_config(cfg)
        paths.prepare_output(args.out, "--out", folder=True)
        params = OmegaConf.to_container(OmegaConf.load(paths.conf_dir() / "oracle.yaml").oracle)
        evaluation = evaluate_oracle(cfg, params, args.episodes_per_object, args.out, args.workers)
    except (HydraException, OmegaConfBaseException) as error:
        raise SystemExit(f"error: {str(error).splitlines()[0]}") from None
    except UserError as error:
        raise SystemExit(f"error: {error}") from None
    print(summary_line(evaluation.overall))


if __name__ == "__main__":
    main()
