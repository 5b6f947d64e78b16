"""Demonstrations for the DAPG baseline: record them with the scripted oracle, load and check them.

File format (``.npz``, ``version`` 1), N demonstrations of T steps each, observations before each action in
their raw units (the env's keys, see ``dexvip.envs.grasp_env``):

    version        ()            int, 1
    objects        (N,)          str, object name of each demonstration
    yaws           (N,)          float, the object's yaw (rad)
    lifted         (N,)          bool, whether the demonstration ended with the object lifted
    joint_pos      (N, T, 30)    float32, rad / m
    joint_vel      (N, T, 30)    float32
    touch          (N, T, 21)    float32, 0/1
    hand_aff_dist  (N, T, 200)   float32, m
    ctrl_target    (N, T, 30)    float32, rad / m, the actuator targets (optional)
    aff_points     (N, T, 60)    float32, m, world frame, the 20 affordance points flattened (optional)
    action         (N, T, 30)    float32, in [-1, 1]
    action_mode    ()            str, optional: the ``env.action_mode`` the actions are for ("absolute" if absent)

Any file in this format works (e.g. converted VR or teleoperation demonstrations; none ship here: the paper's
mocap demonstrations were recorded by GRAFF's authors in VR). Objects without demonstrations borrow those of
the most similar object that has some (the paper's rule, made concrete): the object whose sorted bounding-box
extents are nearest in log scale, with the same affordance-region label preferred (a mismatch adds 1).

    python -m dexvip.training.demos record [--objects all] [--per-object 25] [--out oracle_demos.npz]

``method=dapg`` without a ``method.demos`` file records the oracle's demonstrations of the run's objects on
first use (``method.demos_per_object`` each, in the run's world and action mode; only those that lift are kept)
and caches them in ``<cache>/demos/`` under a key of everything they depend on: the world's config, the
oracle's parameters (``conf/oracle.yaml``) and code, the objects' geometry and the count.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import hashlib
import json
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from dexvip.errors import UserError
from dexvip.npz import read_arrays
from dexvip.validation import check_run_config, positive_int

DEMO_VERSION = 1
OBSERVATION_KEYS = ("joint_pos", "joint_vel", "touch", "hand_aff_dist")
# Recorded by ``record`` but optional in a file (a policy that reads it needs it in its demonstrations).
OPTIONAL_KEYS = ("ctrl_target", "aff_points")
# Frames keep the env's shape of these keys (the files hold them flattened).
FRAME_SHAPES = {"aff_points": (20, 3)}
WIDTHS = {
    "joint_pos": 30, "joint_vel": 30, "touch": 21, "hand_aff_dist": 200, "ctrl_target": 30, "aff_points": 60, "action": 30,
}


class DemoError(UserError):
    """A demonstration file that is missing or does not have the documented shapes."""


@dataclasses.dataclass(frozen=True)
class Demos:
    """Demonstrations grouped as flat frames: ``frames`` (TensorDict [M]) and which object each came from."""

    frames: TensorDict
    source_of: dict[str, str]  # training object -> the object whose demonstrations it uses

    def sample(self, size: int, generator: torch.Generator | None = None) -> TensorDict:
        index = torch.randint(len(self.frames), (size,), generator=generator)
        return self.frames[index]

    def epoch(self, batch_size: int, generator: torch.Generator | None = None) -> list[TensorDict]:
        """Every frame once, shuffled, in minibatches of ``batch_size`` (the last one smaller if need be)."""
        order = torch.randperm(len(self.frames), generator=generator)
        return [self.frames[index] for index in order.split(batch_size)]


def _descriptor(asset):
    return np.log(np.sort(asset.size)), asset.affordance_region


def most_similar(target, candidates: Sequence[str]) -> str:
    """The library object among ``candidates`` nearest to the asset ``target`` (module docstring's rule)."""
    from dexvip.sim.objects import load_object

    extents, region = _descriptor(target)

    def distance(name: str) -> float:
        other_extents, other_region = _descriptor(load_object(name))
        return float(np.linalg.norm(extents - other_extents)) + (0.0 if other_region == region else 1.0)

    return min(candidates, key=distance)


def read_demo_file(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a demonstration file, checked against the documented format (one-line errors)."""
    path = Path(path)
    arrays = read_arrays(path, "demonstrations", f"record them: python -m dexvip.training.demos record --out {path}", DemoError)
    if arrays.get("version", np.array(-1)).tolist() != DEMO_VERSION:  # tolist: any shape or dtype compares
        raise DemoError(f"demonstrations {path}: 'version' must be {DEMO_VERSION}")
    missing = [k for k in ("objects", "action", *OBSERVATION_KEYS) if k not in arrays]
    if missing:
        raise DemoError(f"demonstrations {path}: missing arrays {missing}")
    n, t = arrays["action"].shape[:2] if arrays["action"].ndim == 3 else (None, None)
    for key, width in WIDTHS.items():
        if key in OPTIONAL_KEYS and key not in arrays:
            continue
        shape = arrays[key].shape
        if n is None or shape != (n, t, width):
            raise DemoError(f"demonstrations {path}: '{key}' has shape {shape}, expected (N, T, {width})")
    if arrays["objects"].shape != (n,):
        raise DemoError(f"demonstrations {path}: 'objects' has shape {arrays['objects'].shape}, expected ({n},)")
    return arrays


def load_demos(path: str | os.PathLike, assets: Sequence, action_mode: str = "absolute") -> Demos:
    """The frames of the demonstrations for the objects ``assets`` (``ObjectAsset``s), borrowing by similarity
    where an object has none. Their actions must be for ``action_mode`` (``env.action_mode``)."""
    arrays = read_demo_file(path)
    recorded_mode = str(arrays["action_mode"]) if "action_mode" in arrays else "absolute"
    if recorded_mode != action_mode:
        raise DemoError(
            f"demonstrations {path} hold {recorded_mode} actions but env.action_mode={action_mode}: record them "
            f"with env.action_mode={action_mode}"
        )
    names = arrays["objects"].astype(str)
    available = sorted(set(names))
    if not available:
        raise DemoError(f"demonstrations {path} hold no demonstration")
    source_of = {a.name: (a.name if a.name in available else most_similar(a, available)) for a in assets}
    chosen = np.isin(names, list(set(source_of.values())))
    frames = TensorDict(
        {
            key: torch.from_numpy(arrays[key][chosen].reshape(-1, *FRAME_SHAPES.get(key, (WIDTHS[key],))).astype(np.float32))
            for key in WIDTHS
            if key in arrays
        },
        batch_size=[int(chosen.sum()) * arrays["action"].shape[1]],
    )
    return Demos(frames=frames, source_of=source_of)


def normalized(frames: TensorDict, vecnorm) -> TensorDict:
    """``frames`` with observations normalised by a ``VecNormV2``'s current statistics (it is not updated)."""
    out = frames.clone()
    loc, scale = vecnorm.loc, vecnorm.scale
    for key in loc.keys():
        if key in out.keys():
            shape = out[key].shape[1:]
            out[key] = (out[key] - loc[key].reshape(shape)) / scale[key].reshape(shape)
    return out


def record(cfg, assets: Sequence, per_object: int, out: Path, keep_failed: bool, report=print) -> dict[str, int]:
    """Run the oracle ``per_object`` times on each object (``ObjectAsset``s) at evenly spaced yaws and write the
    demo file; ``cfg`` holds the world (``env``, ``obs``) and the oracle's parameters (``oracle``). Returns how
    many demonstrations were kept per object, and reports each object's count as it goes."""
    from dexvip.sim.oracle import OracleParams, OraclePolicy
    from dexvip.sim.world import action_mode_name, make_world

    params = OracleParams.from_config(cfg.oracle)
    buffers: dict[str, list] = {k: [] for k in (*WIDTHS, "objects", "yaws", "lifted")}
    kept: dict[str, int] = {}
    low, high = np.deg2rad(cfg.env.yaw_range_deg)
    for asset in assets:
        name = asset.name
        world = make_world(cfg.env, cfg.obs, [asset], seed=0)
        oracle = OraclePolicy(world.task, params)
        kept[name] = 0
        for k in range(per_object):
            yaw = low + (high - low) * k / per_object
            world.task.select_next_episode(0, yaw)
            timestep = world.reset()
            episode = {key: [] for key in WIDTHS}
            while not timestep.last():
                action = oracle(world.physics)
                for key in (*OBSERVATION_KEYS, *OPTIONAL_KEYS):
                    episode[key].append(np.asarray(timestep.observation[key], np.float32).reshape(-1))
                episode["action"].append(action.astype(np.float32))
                timestep = world.step(action)
            lifted = bool(world.task.quantities.lifted)
            if lifted or keep_failed:
                for key in WIDTHS:
                    buffers[key].append(np.stack(episode[key]))
                buffers["objects"].append(name)
                buffers["yaws"].append(yaw)
                buffers["lifted"].append(lifted)
                kept[name] += 1
        report(f"{name:<20} {kept[name]}/{per_object} demonstrations {'kept' if keep_failed else 'lifted the object'}")
    arrays = {key: np.stack(buffers[key]) if buffers[key] else np.zeros((0, 0, WIDTHS[key]), np.float32) for key in WIDTHS}
    arrays.update(
        version=np.array(DEMO_VERSION), objects=np.array(buffers["objects"], dtype=str),
        action_mode=np.array(action_mode_name(cfg.env)),
        yaws=np.array(buffers["yaws"], float), lifted=np.array(buffers["lifted"], bool),
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(suffix=".npz", dir=out.parent)
    os.close(handle)
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, out)
    return kept


def _oracle_source_digest() -> str:
    """Digest of the oracle's code: demonstrations recorded by another version of it are recorded anew."""
    import dexvip.sim.oracle as oracle

    root = Path(oracle.__file__)
    files = sorted(root.parent.glob("*.py")) if root.name == "__init__.py" else [root]
    return hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()


def _asset_digest(asset) -> str:
    parts = [asset.name.encode(), asset.affordance_points.tobytes(), *(p.tobytes() for p in asset.pieces)]
    return hashlib.sha256(b"".join(parts)).hexdigest()


def cached_oracle_demos(env_cfg, assets: Sequence, per_object: int, report=print) -> Path:
    """The oracle's demonstrations of ``assets`` in the world of ``env_cfg`` (state observations), recorded on
    first use into ``<cache>/demos/<key>.npz`` (module docstring) and read from there afterwards."""
    from dexvip import paths
    from dexvip.sim.world import action_mode_name

    oracle_cfg = OmegaConf.load(paths.conf_dir() / "oracle.yaml").oracle
    key_fields = {
        "version": DEMO_VERSION,
        "env": OmegaConf.to_container(env_cfg, resolve=True),
        "oracle": OmegaConf.to_container(oracle_cfg, resolve=True),
        "oracle_code": _oracle_source_digest(),
        "objects": [_asset_digest(a) for a in assets],
        "per_object": per_object,
    }
    key = hashlib.sha256(json.dumps(key_fields, sort_keys=True, default=str).encode()).hexdigest()[:16]
    path = paths.cache_dir() / "demos" / f"oracle_{key}.npz"
    if not path.is_file():
        report(f"DAPG: recording the oracle's demonstrations ({per_object} per object) into {path}")
        state_obs = OmegaConf.load(paths.conf_dir() / "obs" / "state.yaml")  # what demonstrations record
        cfg = OmegaConf.create({"env": env_cfg, "obs": state_obs, "oracle": oracle_cfg})
        kept = record(cfg, assets, per_object, path, keep_failed=False, report=report)
        if not any(kept.values()):
            path.unlink()
            raise DemoError(
                f"DAPG: the oracle lifted none of {', '.join(kept)} in {per_object} attempts each in this world "
                f"(env.episode_steps={env_cfg.episode_steps}, env.action_mode={action_mode_name(env_cfg)}): "
                "give a demonstration file with method.demos=<file>"
            )
    return path


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dexvip.training.demos", description="DAPG demonstrations from the oracle")
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser(
        "record", help="record oracle demonstrations",
        description="Record the oracle's demonstrations in the world of a training config: the overrides are "
        "those of python -m dexvip.train (e.g. experiment=quickstart env.action_mode=absolute).",
    )
    rec.add_argument("overrides", nargs="*", help="training config overrides (group=option, key=value)")
    rec.add_argument("--objects", help="object set (conf/objects) or comma-separated names; default: the config's objects")
    rec.add_argument("--per-object", type=positive_int, default=25)
    rec.add_argument("--out", type=Path, default=Path("oracle_demos.npz"))
    rec.add_argument("--keep-failed", action="store_true", help="keep demonstrations that did not lift")
    args = parser.parse_args(argv)
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from dexvip import paths
    from dexvip.config import register_configs
    from dexvip.sim.objects import LIBRARY, load_object, object_set
    from dexvip.sim.world import action_mode_name, load_assets

    register_configs()
    try:
        with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
            train_cfg = compose("config", overrides=list(args.overrides))
    except (HydraException, OmegaConfBaseException) as error:
        raise SystemExit(f"error: {str(error).splitlines()[0]}") from None
    # The training world (env) with state observations, which demonstrations record, and the oracle's
    # parameters (conf/oracle.yaml).
    cfg = OmegaConf.create({
        "env": train_cfg.env,
        "obs": OmegaConf.load(paths.conf_dir() / "obs" / "state.yaml"),
        "oracle": OmegaConf.load(paths.conf_dir() / "oracle.yaml").oracle,
    })
    try:
        paths.prepare_output(args.out, "--out")
        check_run_config(train_cfg)
        if args.objects is None:
            assets = list(load_assets(train_cfg.objects))
        else:
            names = args.objects.split(",") if "," in args.objects or args.objects in LIBRARY else list(object_set(args.objects))
            assets = [load_object(name) for name in names]
        kept = record(cfg, assets, args.per_object, args.out, args.keep_failed)
    except UserError as error:
        raise SystemExit(f"error: {error}") from None
    print(f"demos: {sum(kept.values())} kept for {sum(1 for v in kept.values() if v)}/{len(kept)} objects "
          f"({action_mode_name(cfg.env)} actions) -> {args.out}")


if __name__ == "__main__":
    main()
