"""Cost of a world step with the real ContactDB objects against their generated stand-ins, in one run.

For each object of both sets (and, with ``--hull-vertices N``, the real objects with every convex piece cut to
its N farthest-point hull vertices) the scripted oracle's grasp is recorded once, untimed, at ``--yaws`` yaws:
the hand reaches, closes on and lifts the object, so contacts with hand and table are in the figure. Then, in
interleaved blocks, each set's recorded actuator targets are replayed on bare ``mujoco.mj_step(model, data, 5)``
(the world's own compiled model, one thread) and through the composer environment's step. Rates are control
steps per second, medians over blocks; ratios are medians of per-block ratios. Per object it prints the raw
rate and the mean number of contacts per step. The last line is
``real/standin_mj_step=<r> real/standin_env=<r>`` (and ``reduced/real_mj_step=<r>`` with ``--hull-vertices``).

    python bench/object_step_cost.py [--blocks 5] [--yaws 2] [--hull-vertices 64] [hydra overrides ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.evaluation.oracle_lift import register_configs
from dexvip.sim.objects import load_object, object_set
from dexvip.sim.objects.asset import convex_piece
from dexvip.sim.oracle import OracleParams, OraclePolicy
from dexvip.sim.world import make_world


@dataclasses.dataclass
class Recording:
    """One world and, per episode (object index, yaw rad), the actions the oracle gave at each control step."""

    env: object
    episodes: list[tuple[int, float]]
    actions: list[np.ndarray]


def record(assets, cfg, yaws: int) -> Recording:
    env = make_world(cfg.env, cfg.obs, assets, seed=0)
    oracle = OraclePolicy(env.task, OracleParams(**dataclasses.asdict(OracleParams()) | dict(cfg.oracle)))
    episodes, actions = [], []
    for index in range(len(assets)):
        for k in range(yaws):
            yaw = float(np.deg2rad(180.0 * k / yaws))
            env.task.select_next_episode(index, yaw)
            timestep, episode = env.reset(), []
            while not timestep.last():
                episode.append(oracle(env.physics))
                timestep = env.step(episode[-1])
            episodes.append((index, yaw))
            actions.append(np.array(episode))
    return Recording(env, episodes, actions)


def time_raw(rec: Recording) -> tuple[float, dict[int, tuple[float, float]]]:
    """Steps/s of bare mj_step over all episodes, and per object (steps/s, mean contacts per step)."""
    model, data, task = rec.env.physics.model.ptr, rec.env.physics.data.ptr, rec.env.task
    per_object: dict[int, list[float]] = {}
    total_time = total_steps = 0
    for (index, yaw), actions in zip(rec.episodes, rec.actions):
        task.select_next_episode(index, yaw)
        rec.env.reset()
        ctrls = task.ctrl_targets(actions)
        contacts = 0
        start = time.perf_counter()
        for ctrl in ctrls:
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, 5)
            contacts += data.ncon
        elapsed = time.perf_counter() - start
        total_time, total_steps = total_time + elapsed, total_steps + len(ctrls)
        times = per_object.setdefault(index, [0.0, 0, 0])
        times[0] += elapsed
        times[1] += len(ctrls)
        times[2] += contacts
    return total_steps / total_time, {i: (n / t, c / n) for i, (t, n, c) in per_object.items()}


def time_env(rec: Recording) -> float:
    """Steps/s of the composer environment's step over all episodes (resets untimed)."""
    elapsed = steps = 0
    for (index, yaw), actions in zip(rec.episodes, rec.actions):
        rec.env.task.select_next_episode(index, yaw)
        rec.env.reset()
        start = time.perf_counter()
        for action in actions:
            rec.env.step(action)
        elapsed += time.perf_counter() - start
        steps += len(actions)
    return steps / elapsed


def reduced(asset, vertices: int):
    pieces = tuple(convex_piece(p, f"{asset.name} piece {i}", max_vertices=vertices) for i, p in enumerate(asset.pieces))
    return dataclasses.replace(asset, pieces=pieces)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=5)
    parser.add_argument("--yaws", type=int, default=2, help="recorded oracle episodes per object")
    parser.add_argument("--hull-vertices", type=int, default=None, help="also time the real set cut to N vertices")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/oracle.yaml")
    args = parser.parse_args()
    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        cfg = compose("oracle", overrides=args.overrides)
    real = [load_object(name) for name in object_set("contactdb")]
    sets = {"real": real, "standin": [load_object(name) for name in object_set("standins")]}
    if args.hull_vertices:
        sets["reduced"] = [reduced(a, args.hull_vertices) for a in real]
    recordings = {name: record(assets, cfg, args.yaws) for name, assets in sets.items()}
    raw: dict[str, list[float]] = {name: [] for name in sets}
    env: dict[str, list[float]] = {name: [] for name in sets}
    per_object: dict[str, list[dict]] = {name: [] for name in sets}
    for _ in range(args.blocks):
        for name, rec in recordings.items():
            rate, objects = time_raw(rec)
            raw[name].append(rate)
            per_object[name].append(objects)
            env[name].append(time_env(rec))
    print(f"{'object':<14}" + "".join(f"{name + ' steps/s':>16}{'contacts':>10}" for name in sets))
    for i, asset in enumerate(real):
        cells = "".join(
            f"{np.median([block[i][0] for block in per_object[name]]):16.0f}{per_object[name][0][i][1]:10.1f}"
            for name in sets
        )
        print(f"{asset.name:<14}{cells}")
    for name in sets:
        print(f"{name:<8} mj_step {np.median(raw[name]):7.0f} steps/s   env {np.median(env[name]):7.0f} steps/s")

    def ratio(rows: dict, a: str, b: str) -> float:
        return float(np.median(np.array(rows[a]) / np.array(rows[b])))

    line = f"real/standin_mj_step={ratio(raw, 'real', 'standin'):.3f} real/standin_env={ratio(env, 'real', 'standin'):.3f}"
    if args.hull_vertices:
        line += f" reduced/real_mj_step={ratio(raw, 'reduced', 'real'):.3f}"
    print(line)


if __name__ == "__main__":
    main()
