"""Structured configs: the schema of every Hydra config group (the values live in ``conf/``).

OmegaConf checks every override against these dataclasses, so a misspelt key or a value of the wrong
type stops the run at start with one line naming the field. Defaults here are the schema's only; the
paper's constants and the presets are written in the YAML files of ``conf/``.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
from dataclasses import field
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


class FrictionCone(enum.Enum):
    """MuJoCo's friction cone (``dexvip.sim.arena.ContactSolver``)."""

    pyramidal = "pyramidal"
    elliptic = "elliptic"


@dataclasses.dataclass
class PhysicsConfig:
    """Supp. Table E: friction (sliding, torsional, rolling), damping (N m s / rad), object mass (kg); and
    MuJoCo's contact solver (the paper is silent on it; see ``conf/env/adroit_table.yaml``)."""

    friction: list[float] = MISSING
    wrist_damping: float = MISSING
    finger_damping: float = MISSING
    object_rotational_damping: float = MISSING
    object_mass: float = MISSING
    object_condim: int = MISSING
    cone: FrictionCone = MISSING
    impratio: float = MISSING
    noslip_iterations: int = MISSING


class CriticInputs(enum.Enum):
    """What the critic reads (``dexvip.agents.models.make_actor_critic``)."""

    observed = "observed"
    true_state = "true_state"
    true_state_shared_encoder = "true_state_shared_encoder"


class CriticLoss(enum.Enum):
    """The critic's regression loss to the GAE value target (TorchRL's ``loss_critic_type``)."""

    l2 = "l2"
    smooth_l1 = "smooth_l1"


class LRSchedule(enum.Enum):
    """The learning rate over training (``dexvip.agents.ppo.scheduled_lr``)."""

    constant = "constant"
    linear = "linear"
    adaptive = "adaptive"


class ActionMode(enum.Enum):
    """How an action in [-1, 1]^30 sets the actuator targets (see ``dexvip.sim.task.TaskConfig``)."""

    absolute = "absolute"
    relative = "relative"


class EnvBackend(enum.Enum):
    """The simulator of the grasping world (``dexvip.envs.factory.make_base_env``)."""

    # dm_control composer on MuJoCo, worlds stepped one after another on the CPU (``dexvip.envs.grasp_env``).
    composer = "composer"
    # The same composer world on MuJoCo Warp, all worlds batched on one device (``dexvip.envs.mjwarp_env``).
    mjwarp = "mjwarp"


@dataclasses.dataclass
class MJWarpConfig:
    """``env.backend=mjwarp``: Warp's device (``cpu`` or ``cuda``, ``cuda:<i>``) and MJWarp's memory per world."""

    device: str = "cpu"
    contacts_per_world: int = MISSING
    constraints_per_world: int = MISSING


@dataclasses.dataclass
class EnvConfig:
    """The grasping world: timing (s), episode length (control steps), placement, camera (forearm frame, m)."""

    episode_steps: int = MISSING
    control_timestep: float = MISSING
    physics_timestep: float = MISSING
    yaw_range_deg: list[float] = MISSING
    object_position: list[float] = MISSING
    drop_height: float = MISSING
    touch_threshold: float = MISSING
    max_initial_penetration: float = MISSING
    initial_hand_pose: Optional[list[float]] = None
    camera_pos: list[float] = MISSING
    camera_pitch_deg: float = MISSING
    camera_fovy_deg: float = MISSING
    affordance_splat_radius: int = MISSING
    action_mode: ActionMode = ActionMode.absolute
    relative_action_step: float = 0.0
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    backend: EnvBackend = EnvBackend.composer
    mjwarp: MJWarpConfig = field(default_factory=MJWarpConfig)


@dataclasses.dataclass
class ObsConfig:
    """``state``: motor stream only; ``visual``: the paper's RGB + depth + affordance map as well."""

    name: str = MISSING
    visual: bool = MISSING
    image_size: int = MISSING
    # The affordance points the episode tracks (and the map splats, and R_aff measures): the object's own
    # (ground_truth) or sampled from the affordance model's mask of the first frame (predicted, visual only).
    affordance: str = "ground_truth"
    affordance_model: Optional[str] = None  # the model file of ``predicted`` (python -m dexvip.affordance train)


@dataclasses.dataclass
class ObjectsConfig:
    """Which objects to train on: a named set of the library, plus user folders and mesh files."""

    set: Optional[str] = None
    names: list[str] = field(default_factory=list)
    contactdb_dirs: list[str] = field(default_factory=list)
    mesh_files: list[str] = field(default_factory=list)
    # Folders and mesh files are moved so their lowest point rests on the table; true keeps the file's frame.
    keep_frame: bool = False


@dataclasses.dataclass
class NoiseConfig:
    """Supp. A noise models; 0 disables a source. Stds in the observation's units (rad, rad/s, m), the
    action's in action units ([-1, 1]); pixel amplitude in intensity levels."""

    name: str = MISSING
    proprio_std: float = 0.0
    action_std: float = 0.0
    pixel_amplitude: int = 0
    tracking_std: float = 0.0
    freeze_frames: int = 0
    freeze_prob: float = 0.0
    # Training only: [start, end] frames over which every source rises from 0 to its value (null: full
    # noise from the first frame, the paper's). Evaluation always applies the full noise.
    ramp_frames: Optional[list[int]] = None
    # Training only, instead: [low, high] training success rates over which every source rises from 0 to its
    # value (an exponential mean over ramp_success_episodes episodes; never falls back). Null: off.
    ramp_success: Optional[list[float]] = None
    ramp_success_episodes: int = 200
    # With ramp_success: the rate that opens the noise is the lowest of the objects' own (each an exponential
    # mean over ramp_success_episodes of that object's episodes): the noise waits until every object is grasped.
    ramp_success_every_object: bool = False
    # With ramp_success: [start, end] training frames over which the noise rises at the latest, whatever the
    # success (null: only the success opens it; a policy that never reaches the low rate trains noise-free).
    ramp_success_deadline: Optional[list[int]] = None


@dataclasses.dataclass
class RewardConfig:
    """Weights of the reward terms (Eq. 1 and Supp. B) and their parameters."""

    name: str = MISSING
    succ: float = 0.0
    aff: float = 0.0
    pose: float = 0.0
    touch: float = 0.0
    com: float = 0.0
    lift: float = 0.0
    lift_height: float = 0.1
    # The fraction of R_lift (and of R_aff's grasp bonus) paid while the grasping hand also touches the table
    # (1: as off it; 0: a lift only).
    lift_on_table: float = 1.0
    # From this many training frames on (null: from the first); before them R_lift is paid in full on the table.
    lift_on_table_from: Optional[int] = None
    # Over this many training frames after lift_on_table_from the pay falls linearly from 1 to lift_on_table
    # (0: at once).
    lift_on_table_fade: int = 0
    table: float = 0.0
    # true: R_table only while the object is grasped (the scoop), not at every touch of the table.
    table_while_grasped: bool = False
    # R_reach: minus how far (m) the hand is beyond reach_radius of the object's centre of mass.
    reach: float = 0.0
    reach_radius: float = 0.1
    aff_threshold: float = 0.0
    aff_distance_cap: Optional[float] = None
    # R_aff is multiplied by this while the object is grasped (1: the paper's).
    aff_grasped_scale: float = 1.0
    # R_aff's bonus while grasped: aff_grasp_bonus * exp(-max(0, d - aff_grasp_radius) / aff_grasp_falloff),
    # d (m) the mean hand point's distance to the affordance region (0: the paper's, no bonus).
    aff_grasp_bonus: float = 0.0
    aff_grasp_radius: float = 0.03
    aff_grasp_falloff: float = 0.02
    touch_fraction_threshold: float = 0.3
    pose_weights: dict[str, float] = field(default_factory=dict)


@dataclasses.dataclass
class NoiseScheduleConfig:
    """How the noise starts in training (``conf/noise_schedule/``; the values it sets are in ``noise``)."""

    name: str = MISSING


@dataclasses.dataclass
class ObjectSamplingConfig:
    """Which object each training episode gets (``conf/object_sampling/``): ``uniform`` or ``balanced``
    (drawn with weight ``1 - success + smoothing``, the success an exponential mean over ``episodes`` episodes).
    A run from before the group existed drew uniformly: the default."""

    name: str = "uniform"
    episodes: int = 100
    smoothing: float = 0.5


@dataclasses.dataclass
class ShapingConfig:
    """Which shaping the run adds to its method's reward (``conf/shaping/``; the weights it sets are in ``reward``)."""

    name: str = MISSING


@dataclasses.dataclass
class CriticConfig:
    """Which critic and update bound the run uses (``conf/critic/``; the values it sets are in ``agent.model``
    and ``agent.ppo``)."""

    # A label only: the values are agent.model.critic_inputs and agent.ppo.max_kl, printed beside it (the command
    # line may change either). The default lets configs saved before this group load.
    name: str = "paper"


@dataclasses.dataclass
class SpeedConfig:
    """Which result-changing shortcuts the run takes (``conf/speed/``; the values it sets are in ``env.physics``
    and ``agent.ppo``)."""

    # A label only, the values being in env.physics and agent.ppo: checkpoints from before this group trained
    # with plain's values, and still load.
    name: str = "plain"


@dataclasses.dataclass
class MethodConfig:
    name: str = MISSING
    # The reward option the method is defined with; a run under another reward is a variant of the method.
    reward: str = ""
    description: str = ""
    # false: no reinforcement learning, the behaviour-cloned policy is the result (method=bc).
    policy_gradient: bool = True
    # DAPG's augmented term, weight bc_weight_initial * bc_weight_decay^k * max A (0: none); k counts DAPG
    # iterations of dapg_iteration_frames collected frames.
    bc_weight_initial: float = 0.0
    bc_weight_decay: float = 1.0
    dapg_iteration_frames: int = 40000
    # Behaviour-cloning epochs over the demonstrations before reinforcement learning starts (0: none).
    bc_pretrain_epochs: int = 0
    bc_pretrain_batch_size: int = 32
    bc_pretrain_lr: float = 1.0e-3
    # After cloning, a learned action std is set to the demonstrated actions' (DAPG's published code).
    bc_std_from_demos: bool = True
    # Demonstration file; None records the oracle's on first use (cached; dexvip.training.demos).
    demos: Optional[str] = None
    demos_per_object: int = 25


# Keys that older runs' configs hold and this schema no longer has: dropped when a checkpoint's config is read.
RETIRED_KEYS = (("method", "bc_pretrain_steps"),)


def without_retired_keys(container: dict) -> dict:
    """A saved run config (plain containers) without ``RETIRED_KEYS``, so that it merges onto the current schema."""
    out = copy.deepcopy(container)
    for *parents, leaf in RETIRED_KEYS:
        node = out
        for key in parents:
            node = node.get(key) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(leaf, None)
    return out


@dataclasses.dataclass
class ModelConfig:
    """Actor-critic sizes (paper Sec. 4 implementation details)."""

    cnn_channels: list[int] = MISSING
    cnn_kernels: list[int] = MISSING
    cnn_strides: list[int] = MISSING
    visual_embedding: int = MISSING
    motor_hidden: list[int] = MISSING
    # Observation keys f_M reads; the paper's four unless a preset adds ``ctrl_target``.
    motor_inputs: list[str] = field(default_factory=lambda: ["joint_pos", "joint_vel", "hand_aff_dist", "touch"])
    head_hidden: list[int] = field(default_factory=list)
    learned_std: bool = MISSING
    init_std: float = MISSING
    # The paper's mean is unbounded; a tanh keeps it inside the [-1, 1] action box.
    bounded_mean: bool = False
    # observed: the paper's critic, the actor's encoder over the same (noisy) observations; true_state: a
    # critic of its own over the noise-free values of the noised observations; true_state_shared_encoder:
    # the actor's encoder (same parameters) over those noise-free values.
    critic_inputs: CriticInputs = CriticInputs.observed


@dataclasses.dataclass
class PPOConfig:
    gamma: float = MISSING
    lmbda: float = MISSING
    clip_epsilon: float = MISSING
    epochs: int = MISSING
    minibatches: int = MISSING
    lr: float = MISSING
    entropy_coeff: float = MISSING
    critic_coeff: float = MISSING
    max_grad_norm: float = MISSING
    normalize_advantage: bool = True
    # true: GAE recomputed with the current critic at every epoch (TorchRL's reference); false: once per batch.
    advantage_per_epoch: bool = True
    # Rewards are multiplied by this before GAE: keeps value targets O(1-10) for the critic.
    reward_scale: float = 1.0
    # None (the paper's): every planned minibatch step; a bound: an update ends at the first minibatch (after the
    # first) whose approximate KL from the collecting policy exceeds it (dexvip.agents.ppo.ppo_update).
    max_kl: Optional[float] = None
    critic_loss: CriticLoss = CriticLoss.l2
    lr_schedule: LRSchedule = LRSchedule.constant
    # lr_schedule=adaptive (dexvip.agents.ppo.lr_after_update): the KL it steers by, its step factor, its floor.
    lr_kl_target: float = MISSING
    lr_factor: float = MISSING
    lr_min: float = MISSING


@dataclasses.dataclass
class AgentConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)


class CollectorBackend(enum.Enum):
    """Where the collector workers run (``dexvip.training.collectors.make_collector``)."""

    # Processes of this machine (TorchRL's MultiSyncCollector; 1 worker: the training process itself).
    processes = "processes"
    # Ray actors on the machines of a Ray cluster (TorchRL's RayCollector; ``dexvip.training.ray_collection``).
    ray = "ray"


@dataclasses.dataclass
class CollectorConfig:
    """Frames are environment steps summed over all worlds. Each of ``workers`` collector processes (1: the
    training process itself) or Ray actors (``backend=ray``) steps ``worlds_per_worker`` worlds in turn, one
    TorchRL step for all of them, and runs a copy of the policy on the CPU (``dexvip.training.collectors.make_collector``)."""

    total_frames: int = MISSING
    frames_per_batch: int = MISSING
    workers: int = MISSING
    worlds_per_worker: int = MISSING
    normalize_observations: bool = True
    # Training frames over which the normaliser's statistics are updated, after which they hold (None: to the end).
    normalize_observations_until: Optional[int] = None
    # Torch threads of the PPO update in the training process (collector processes wait meanwhile).
    update_threads: int = 1
    # Threads that step the physics of one process's worlds (MuJoCo releases the GIL): with one process,
    # one per core uses every core for physics while the policy and the rest run on the main thread.
    physics_threads: int = 1
    backend: CollectorBackend = CollectorBackend.processes
    # backend=ray only. The Ray cluster's address (<head>:6379, or auto: the cluster this machine has joined);
    # None starts a local Ray on this machine for the run.
    address: Optional[str] = None
    # CPUs Ray reserves for each worker, and memory (GiB; None: no reservation).
    num_cpus: float = 1.0
    memory_gb: Optional[float] = None


@dataclasses.dataclass
class LoggerConfig:
    backend: str = MISSING
    project: str = "dexvip"
    wandb_mode: str = "offline"
    progress_bar: bool = True


@dataclasses.dataclass
class PriorsConfig:
    path: Optional[str] = None


@dataclasses.dataclass
class EvalConfig:
    """The evaluation protocol (Sec. 4, Supp. E.2, G)."""

    episodes_per_object: int = MISSING
    success_window: int = MISSING
    perturbation_force: float = MISSING
    perturbation_steps: int = MISSING
    functionality_threshold: float = MISSING
    posture_scale_deg: float = MISSING
    workers: int = 1
    after_training: bool = True
    after_training_episodes_per_object: int = 4
    select_from: int = 1
    selection_episodes_per_object: int = 10


@dataclasses.dataclass
class Config:
    seed: int = 0
    device: str = "cpu"
    # true: continue the run dir's checkpoint (an error if there is none); auto: continue it if there is one,
    # else start a new run (a requeued sweep job); false: a new run. A bool or the string "auto" (the command
    # line's resume=true parses as a bool); dexvip.validation refuses any other string.
    resume: bool | str = False
    # Another run's checkpoint a new run starts from (weights, optimiser, observation statistics); null: none.
    init_from: Optional[str] = None
    checkpoint_interval: int = MISSING
    checkpoints_kept: int = 0
    env: EnvConfig = field(default_factory=EnvConfig)
    obs: ObsConfig = field(default_factory=ObsConfig)
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    noise_schedule: NoiseScheduleConfig = field(default_factory=NoiseScheduleConfig)
    object_sampling: ObjectSamplingConfig = field(default_factory=ObjectSamplingConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    shaping: ShapingConfig = field(default_factory=ShapingConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)
    speed: SpeedConfig = field(default_factory=SpeedConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    priors: PriorsConfig = field(default_factory=PriorsConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)


def register_configs() -> None:
    """Register the schema so ``conf/config.yaml`` can extend it (``defaults: [base_config, ...]``)."""
    ConfigStore.instance().store(name="base_config", node=Config)
