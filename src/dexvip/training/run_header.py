"""What a training run is, in a few lines printed at its start and kept in its ``summary.json``: the method, every
reward term with its weight and gate, the shaping, objects, action mode, observations, noise, critic, the
speed shortcuts (solver and PPO settings that change results), frame budget, what its experiment preset sets
and what the command line changes over it.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Sequence

from omegaconf import DictConfig, OmegaConf

from dexvip import paths
from dexvip.sim.world import action_mode_name, choice_name, load_assets

# The training app's logger: the header is the first lines of a run's train.log.
log = logging.getLogger("dexvip.train")

REWARD_WEIGHTS = ("succ", "aff", "pose", "touch", "com", "lift", "table", "reach")


def override_text(value) -> str:
    """A config value as it is written on Hydra's command line (``true``, ``[a,b]``, an enum's name)."""
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(override_text(v) for v in value) + "]"
    return str(value)


def preset_settings(experiment: str) -> list[str]:
    """What ``conf/experiment/<experiment>.yaml`` sets, as ``key=value`` overrides (its group choices first),
    with what the presets it builds on (its defaults list's own entries) set, its own values last."""
    path = paths.conf_dir() / "experiment" / f"{experiment}.yaml"
    if not path.is_file():
        return []
    preset = OmegaConf.load(path)
    inherited, choices = [], []
    for entry in preset.pop("defaults", []):
        if isinstance(entry, str):
            inherited += preset_settings(entry)
        for key, value in (entry.items() if isinstance(entry, DictConfig) else []):
            choices.append(f"{key.removeprefix('override ').lstrip('/')}={value}")
    flat = OmegaConf.to_container(preset)
    values = []

    def walk(node, prefix):
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}{key}.")
        else:
            values.append(f"{prefix[:-1]}={override_text(node)}")

    walk(flat, "")
    settings = {}
    for setting in inherited + choices + values:
        settings.pop(setting.split("=", 1)[0], None)  # a later value of a key replaces the earlier one
        settings[setting.split("=", 1)[0]] = setting
    return list(settings.values())


def describe_run(cfg: DictConfig, experiment: str | None, overrides: Sequence[str] = ()) -> dict:
    """What this run is: method, reward terms with their weights and gates, shaping, objects, action mode,
    observations, noise, critic, speed shortcuts, frame budget and the command line's overrides (printed at
    start, kept in ``summary.json``)."""
    reward = cfg.reward
    return {
        "method": cfg.method.name,
        "description": cfg.method.description,
        "reward_weights": {name: float(reward[name]) for name in REWARD_WEIGHTS if reward[name]},
        "reach_radius_m": float(reward.reach_radius),
        "table_while_grasped": bool(reward.table_while_grasped),
        "lift_on_table": float(reward.lift_on_table),
        "lift_on_table_from": reward.lift_on_table_from,
        "lift_on_table_fade": int(reward.lift_on_table_fade),
        "touch_gate": float(reward.touch_fraction_threshold),
        "aff_distance_cap_m": reward.aff_distance_cap,
        "aff_grasped_scale": float(reward.aff_grasped_scale),
        "aff_grasp_bonus": {"bonus": float(reward.aff_grasp_bonus), "radius_m": float(reward.aff_grasp_radius),
                            "falloff_m": float(reward.aff_grasp_falloff)} if reward.aff and reward.aff_grasp_bonus else None,
        "shaping": cfg.shaping.name,
        "experiment": experiment,
        "objects": [asset.name for asset in load_assets(cfg.objects)],
        "action_mode": action_mode_name(cfg.env),
        "obs": cfg.obs.name,
        "affordance": cfg.obs.affordance,
        "object_sampling": {key: cfg.object_sampling[key] for key in ("name", "episodes", "smoothing")},
        "noise": cfg.noise.name,
        "noise_ramp_frames": list(cfg.noise.ramp_frames) if cfg.noise.ramp_frames else None,
        "noise_ramp_success": list(cfg.noise.ramp_success) if cfg.noise.ramp_success else None,
        "noise_ramp_every_object": bool(cfg.noise.ramp_success_every_object),
        "noise_ramp_deadline": list(cfg.noise.ramp_success_deadline) if cfg.noise.ramp_success_deadline else None,
        "normalize_observations": bool(cfg.collector.normalize_observations),
        "normalize_observations_until": cfg.collector.normalize_observations_until,
        "critic": cfg.critic.name,
        "critic_inputs": choice_name(cfg.agent.model.critic_inputs),
        "speed": cfg.speed.name,
        "noslip_iterations": cfg.env.physics.noslip_iterations,
        "ppo_epochs": cfg.agent.ppo.epochs,
        "advantage_per_epoch": bool(cfg.agent.ppo.advantage_per_epoch),
        "max_kl": cfg.agent.ppo.max_kl,
        "critic_loss": choice_name(cfg.agent.ppo.critic_loss),
        "lr": cfg.agent.ppo.lr,
        "lr_schedule": choice_name(cfg.agent.ppo.lr_schedule),
        "lr_adaptive": {key: cfg.agent.ppo[key] for key in ("lr_kl_target", "lr_factor", "lr_min")},
        "seed": cfg.seed,
        "total_frames": cfg.collector.total_frames,
        "init_from": cfg.init_from,
        "overrides": list(overrides),
        "code_version": paths.code_version(),
    }


def log_run_header(run: dict) -> None:
    """The run's description in a few lines, what its experiment preset sets and what the command line changes
    (which wins over the preset: e.g. one noise source's sigma set to 0 under ``noise=heavy``)."""
    when = {"table": " (while grasped)"} if run["table_while_grasped"] else {}
    if run["lift_on_table"] != 1:
        when["lift"] = f" (x{run['lift_on_table']:g} with the hand on the table"
        if run["lift_on_table_from"]:
            when["lift"] += f" from {run['lift_on_table_from']} frames"
            if run["lift_on_table_fade"]:
                when["lift"] += f", reached over {run['lift_on_table_fade']} frames"
        when["lift"] += ")"
    if "reach" in run["reward_weights"]:
        when["reach"] = f" (beyond {run['reach_radius_m']:g} m)"
    weights = ", ".join(f"{name} {weight:g}{when.get(name, '')}" for name, weight in run["reward_weights"].items())
    log.info("method=%s (%s), seed %s, %d frames", run["method"], run["description"] or "no description",
             run["seed"], run["total_frames"])
    grasped = f", x{run['aff_grasped_scale']:g} while grasped" if run["aff_grasped_scale"] != 1 else ""
    if run["aff_grasp_bonus"]:
        grasped += ", +{bonus:g} while grasped within {radius_m:g} m of the region (falloff {falloff_m:g} m)".format(
            **run["aff_grasp_bonus"])
        if run["lift_on_table"] != 1:
            grasped += ", on the table as R_lift"
    log.info("reward: %s; touch gate %g of the sensors (R_touch, R_pose); R_aff distance cap %s m%s; shaping=%s",
             weights, run["touch_gate"], run["aff_distance_cap_m"], grasped, run["shaping"])
    noise = run["noise"]
    if noise != "none" and run["noise_ramp_frames"]:
        noise += " (rising from 0 over frames {}-{})".format(*run["noise_ramp_frames"])
    elif noise != "none" and run["noise_ramp_success"]:
        whose = "every object's training success" if run["noise_ramp_every_object"] else "training success"
        noise += " (rising from 0 as {} goes from {:g} to {:g}".format(whose, *run["noise_ramp_success"])
        if run["noise_ramp_deadline"]:
            noise += ", and over frames {}-{} at the latest".format(*run["noise_ramp_deadline"])
        noise += ")"
    sampling = run["object_sampling"]
    objects = "object_sampling=" + sampling["name"]
    if sampling["name"] == "balanced":
        objects += " (each episode's object drawn with weight 1 - its training success (mean of horizon {episodes} " \
                   "episodes) + {smoothing:g})".format(**sampling)
    log.info("world: objects %s, %s; action_mode=%s obs=%s affordance=%s noise=%s", ", ".join(run["objects"]),
             objects, run["action_mode"], run["obs"], run["affordance"], noise)
    if run["normalize_observations"]:
        until = run["normalize_observations_until"]
        log.info("observation normaliser: statistics updated %s", "to the end" if until is None else
                 f"over the first {until} frames, then held (collector.normalize_observations_until)")
    log.info("critic=%s: critic_inputs=%s, max_kl=%s, critic_loss=%s", run["critic"], run["critic_inputs"],
             run["max_kl"], run["critic_loss"])
    steering = ""
    if run["lr_schedule"] == "adaptive":
        adaptive = run["lr_adaptive"]
        steering = (" (divided by {lr_factor:g} after an update of mean KL above {above:g}, multiplied below "
                    "{below:g}, floor {lr_min:g})").format(above=2 * adaptive["lr_kl_target"],
                                                           below=adaptive["lr_kl_target"] / 2, **adaptive)
    log.info("learning rate %g, lr_schedule=%s%s", run["lr"], run["lr_schedule"], steering)
    log.info("speed=%s: noslip_iterations=%d; PPO %d epochs, advantage %s", run["speed"],
             run["noslip_iterations"], run["ppo_epochs"], "at every epoch" if run["advantage_per_epoch"] else "once per batch")
    if run["experiment"]:
        log.info("experiment=%s sets (conf/experiment/%s.yaml): %s", run["experiment"], run["experiment"],
                 " ".join(preset_settings(run["experiment"])) or "nothing")
    log.info("command line (over the preset): %s", " ".join(run["overrides"]) or "nothing")
