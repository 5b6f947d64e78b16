"""The reward landscape of every method (``dexvip.rewards.landscape``): each method's return, and each term's,
for the oracle's grasp, a hover, a flight, a knock-off and a scoop on each object of a set, under the shaping
and preset the overrides give. Violations of grasp > hover > flee, grasp > knock-off, grasp > scoop are listed;
the last line is ``landscape violations=<n> methods=<n> objects=<n>``.

    python bench/reward_landscape.py [--methods dexvip,graff,...] [--yaw 0.3] [--terms] [hydra overrides ...]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.config import register_configs
from dexvip.envs.factory import make_reward
from dexvip.evaluation.metrics import hand_affordance_distance
from dexvip.evaluation.oracle_lift import register_configs as register_oracle_configs
from dexvip.rewards.landscape import BEHAVIOURS, episode_return, trajectories, violations
from dexvip.sim.oracle import OracleParams
from dexvip.sim.world import load_assets, make_world

METHODS = ("dexvip", "graff", "aff_touch", "touch", "com", "noprior", "dapg")


def method_overrides(method: str) -> list[str]:
    """``aff_touch`` is the ablation dexvip with reward=aff_touch; every other name a method option."""
    return ["method=dexvip", "reward=aff_touch"] if method == "aff_touch" else [f"method={method}"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # Comma-separated, so that the Hydra overrides after it stay overrides.
    parser.add_argument("--methods", type=lambda text: text.split(","), default=list(METHODS),
                        help="comma-separated, e.g. dexvip,graff")
    parser.add_argument("--yaw", type=float, default=0.3, help="the objects' yaw (rad)")
    parser.add_argument("--terms", action="store_true", help="also print each term's summed value")
    args, overrides = parser.parse_known_args()
    register_configs()
    register_oracle_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        oracle_cfg = compose("oracle")
        configs = {m: compose("config", overrides=[*method_overrides(m), *overrides]) for m in args.methods}
    cfg = next(iter(configs.values()))
    env = make_world(cfg.env, cfg.obs, load_assets(cfg.objects), seed=0)
    params = OracleParams.from_config(oracle_cfg.oracle)
    names = env.task.objects.names
    print(f"shaping={cfg.shaping.name} objects={','.join(names)} yaw={args.yaw}")
    found = 0
    for index, name in enumerate(names):
        runs = trajectories(env, params, index, args.yaw)
        last = runs["grasp"][-1]
        print(f"\n{name}: oracle's grasp {'lifted' if last.lifted else 'not lifted'} at the end, hand-affordance "
              f"distance {hand_affordance_distance(last.true_hand_aff_dist):.3f} m (Functionality's threshold: "
              f"{cfg.eval.functionality_threshold} m)")
        print(f"  {'returns':<10} " + " ".join(f"{b:>9}" for b in BEHAVIOURS))
        for method, mcfg in configs.items():
            reward = make_reward(mcfg, names)
            results = {b: episode_return(reward, runs[b]) for b in BEHAVIOURS}
            broken = violations({b: total for b, (total, _) in results.items()})
            found += len(broken)
            row = " ".join(f"{results[b][0]:9.1f}" for b in BEHAVIOURS)
            print(f"  {method:<10} {row}   {'; '.join(broken) or 'ok'}")
            if args.terms:
                for b in BEHAVIOURS:
                    print(f"      {b:<10} " + " ".join(f"{t}={v:.1f}" for t, v in results[b][1].items()))
    print(f"landscape violations={found} methods={len(configs)} objects={len(names)}")


if __name__ == "__main__":
    main()
