"""The affordance dataset: the egocentric RGB-D frame of an episode's first step and the binary mask of the
object's affordance region in it (the paper's I_0 and the target of its affordance model, Sec. 3.2).

Each sample is one object at one yaw under one light scale, the hand's 30 joints jittered around the episode's
start pose (uniform, ``hand_jitter`` of each joint's range). The mask is the pixels where one of the
object's region pieces (``ObjectAsset.region_pieces``: the pieces that carry the affordance region, for
ContactDB objects those the human contact points lie on) is the nearest surface, rendered by segmentation
of the same camera, so occlusion by the hand counts. Yaws are evenly spaced over the world's yaw range
(``yaw_index`` k of n at ``low + (high - low) * k / n``); the same config and seed give the same file.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dexvip.errors import UserError
from dexvip.npz import read_arrays

# Bumped when the file's arrays or their meaning change; ``load_dataset`` refuses other versions.
DATASET_VERSION = 1


class AffordanceDataError(UserError):
    """An affordance dataset file that cannot be read."""


@dataclass(frozen=True)
class DatasetSettings:
    """yaws_per_object: evenly spaced yaws per object; light_scales: factors on the world's light intensities
    (one sample per yaw and factor); hand_jitter: uniform joint jitter, as a fraction of each joint's range."""

    yaws_per_object: int
    light_scales: tuple[float, ...]
    hand_jitter: float


def generate(env_cfg, obs_cfg, objects_cfg, settings: DatasetSettings, seed: int) -> dict[str, np.ndarray]:
    """The dataset's arrays: ``rgb`` (N, 3, H, W) uint8, ``depth`` (N, 1, H, W) float32 metres, ``mask``
    (N, 1, H, W) uint8 in {0, 1}, ``object_index`` (N,) into ``object_names``, ``yaw`` (N,) rad,
    ``yaw_index`` (N,), ``light_scale`` (N,)."""
    from dexvip.sim.world import load_assets, make_world

    assets = load_assets(objects_cfg)
    env = make_world(env_cfg, obs_cfg, assets, seed=seed)
    task, physics = env.task, env.physics
    vision = task.vision
    if vision is None:
        raise UserError("the affordance dataset needs a visual world (obs=visual)")
    rng = np.random.default_rng(seed)
    joints = physics.bind(task.hand.joints)
    joint_range = np.asarray(joints.range)
    lights = _Lights(physics)
    low, high = np.deg2rad(env_cfg.yaw_range_deg)
    columns: dict[str, list] = {k: [] for k in ("rgb", "depth", "mask", "object_index", "yaw", "yaw_index", "light_scale")}
    for index, asset in enumerate(assets):
        for yaw_index in range(settings.yaws_per_object):
            yaw = low + (high - low) * yaw_index / settings.yaws_per_object
            for scale in settings.light_scales:
                task.select_next_episode(index, yaw)
                env.reset()
                span = joint_range[:, 1] - joint_range[:, 0]
                jitter = rng.uniform(-1.0, 1.0, len(span)) * settings.hand_jitter * span
                joints.qpos = np.clip(joints.qpos + jitter, joint_range[:, 0], joint_range[:, 1])
                physics.forward()
                lights.scale(scale)
                # The object has not moved since the reset: its affordance points are the reset's.
                vision.update(physics, task.quantities.aff_points)
                region = task.objects.geom_ids(physics)[list(asset.region_pieces)]
                columns["rgb"].append(vision.rgb.copy())
                columns["depth"].append(vision.depth.copy())
                columns["mask"].append(vision.region_mask(physics, region).astype(np.uint8))
                columns["object_index"].append(index)
                columns["yaw"].append(yaw)
                columns["yaw_index"].append(yaw_index)
                columns["light_scale"].append(scale)
    lights.scale(1.0)
    env.close()
    arrays = {k: np.stack(v) if k in ("rgb", "depth", "mask") else np.asarray(v) for k, v in columns.items()}
    arrays["object_names"] = np.asarray([a.name for a in assets])
    return arrays


class _Lights:
    """Scales the world's light intensities (the directional lights' and the headlight's) from their
    compiled values."""

    def __init__(self, physics):
        self._model = physics.model
        self._diffuse = self._model.light_diffuse.copy()
        self._head = (self._model.vis.headlight.ambient.copy(), self._model.vis.headlight.diffuse.copy())

    def scale(self, factor: float) -> None:
        self._model.light_diffuse[:] = np.clip(self._diffuse * factor, 0.0, 1.0)
        self._model.vis.headlight.ambient[:] = np.clip(self._head[0] * factor, 0.0, 1.0)
        self._model.vis.headlight.diffuse[:] = np.clip(self._head[1] * factor, 0.0, 1.0)


def save_dataset(path: Path, arrays: dict[str, np.ndarray], generation_config: dict) -> None:
    """Write ``arrays`` and the config that generated them (JSON) to ``path`` (.npz), atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial.npz")
    meta = {"version": DATASET_VERSION, "config": generation_config}
    np.savez_compressed(partial, meta=np.asarray(json.dumps(meta)), **arrays)
    partial.replace(path)


def load_dataset(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays of a dataset file and its metadata (``version``, ``config``); one-line errors for a missing,
    unreadable or other-version file."""
    path = Path(path)
    arrays = read_arrays(path, "affordance dataset", "python -m dexvip.affordance generate", AffordanceDataError)
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (KeyError, ValueError):
        raise AffordanceDataError(f"affordance dataset {path} cannot be read (no metadata)") from None
    if meta.get("version") != DATASET_VERSION:
        raise AffordanceDataError(
            f"affordance dataset {path} has version {meta.get('version')}, this dexvip reads {DATASET_VERSION}: "
            "generate it again")
    return arrays, meta


def settings_dict(settings: DatasetSettings) -> dict:
    return {**asdict(settings), "light_scales": list(settings.light_scales)}
