"""Reward terms of DexVIP and its baselines (paper Eq. 1, Sec. 4, Supp. B).

Each term is one rule over the quantities of ``N`` worlds at once (``batched``: ``dexvip.sim.batch``, world
frame, metres, radians; torch tensors on any device) and returns an unweighted value per world;
``RewardFunction`` weights and sums them. Both backends call it on all their worlds at each step; called on
one world's ``StepQuantities`` (the landscape, tests), a term runs the same rule on a batch of one. The
entropy bonus of Eq. 1 is PPO's entropy coefficient (``agent.ppo.entropy_coeff``), not a term here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import numpy as np
import torch
from scipy.spatial.distance import cdist

from dexvip.sim import adroit_model
from dexvip.sim.batch import BatchQuantities
from dexvip.sim.task import StepQuantities

# The Adroit hand's joints by level of the kinematic tree, for R_pose's hierarchical weights (Supp. B).
# The arm's six joints (its position and azimuth/elevation) are left out: they depend on where the
# object stands and how the video was shot, not on the grasp.
JOINT_LEVELS: Mapping[str, tuple[str, ...]] = {
    "wrist": ("WRJ1", "WRJ0"),
    "knuckle": ("FFJ3", "FFJ2", "MFJ3", "MFJ2", "RFJ3", "RFJ2", "LFJ4", "LFJ3", "LFJ2", "THJ4", "THJ3"),
    "middle": ("FFJ1", "MFJ1", "RFJ1", "LFJ1", "THJ2", "THJ1"),
    "distal": ("FFJ0", "MFJ0", "RFJ0", "LFJ0", "THJ0"),
}


def chamfer_distance(a: np.ndarray, b: np.ndarray, cap: float | None = None) -> float:
    """Supp. Eq. 2: sum over ``a`` of the squared distance to the nearest point of ``b``, plus the same from
    ``b`` to ``a`` (m^2). ``a`` (M, 3), ``b`` (N, 3). With ``cap`` (m), each nearest distance counts at most
    ``cap``."""
    return float(chamfer_from_distances(torch.as_tensor(cdist(a, b))[None], cap)[0])


def chamfer_from_distances(distances: torch.Tensor, cap: float | None = None) -> torch.Tensor:
    """``chamfer_distance`` of ``N`` pairs of point sets from their (N, M, K) pairwise distances (m), (N,) out
    (m^2): the world computes the hand–affordance distances at every step already."""
    nearest = torch.cat([distances.amin(dim=2), distances.amin(dim=1)], dim=1)
    if cap is not None:
        nearest = nearest.clamp(max=cap)
    return (nearest * nearest).sum(dim=1)


def grasp_pay(q: BatchQuantities, on_table: float) -> torch.Tensor:
    """The share of a grasp's pay (R_lift, R_aff's grasp bonus) per world: 1 for a lift, ``on_table`` while the
    grasping hand also touches the table, 0 without a grasp."""
    return torch.where(q.lifted, 1.0, on_table) * q.grasped.to(q.touch_fraction.dtype)


class RewardTerm:
    """A reward term: ``batched`` is its rule; calling it on one world's quantities runs that rule on a batch
    of one (float64, on the CPU)."""

    name: str

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        raise NotImplementedError

    def __call__(self, q: StepQuantities) -> float:
        return float(self.batched(BatchQuantities.from_steps([q], (q.object_name,)))[0])


@dataclasses.dataclass(frozen=True)
class SuccessReward(RewardTerm):
    """R_succ: +1 per step with hand–object contact and no object–table contact."""

    name: str = "succ"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        return q.grasped.to(q.touch_fraction.dtype)


@dataclasses.dataclass(frozen=True)
class AffordanceReward(RewardTerm):
    """R_aff: minus the Chamfer distance (m^2) between the 10 hand points and the object's 20 affordance
    points; 0 once the distance is below ``threshold`` (GRAFF's option; 0 disables it).

    ``distance_cap`` (m, or None) bounds each nearest-point distance: an object knocked off the table would
    otherwise make the penalty grow without bound and swamp every other term (our addition to Supp. Eq. 2;
    it changes nothing while the object is within reach).

    ``grasped_scale`` multiplies it while the object is grasped (ours; 1: the paper's). Summed over an episode,
    R_aff is mostly the approach's: where on the object a held grasp sits moves the return by about 1% under
    the CPU shaping's R_lift, so nothing pays for the affordance region; scaled while grasped, it does, without
    weighing more on the approach.

    ``grasp_bonus`` (ours; 0: the paper's) adds, while the object is grasped, ``grasp_bonus`` times
    ``exp(-max(0, d - grasp_radius) / grasp_falloff)``, where ``d`` (m) is the mean over the hand points of the
    distance to the nearest affordance point (the quantity Functionality compares with its threshold). A
    penalty scaled while grasped charges a grasp for being held at all; the bonus pays it, more the nearer
    it sits to the region, so it adds to what leads a policy to grasp instead of taking from it.
    ``grasp_bonus_on_table``: the fraction of the bonus paid while the hand also touches the table (not
    ``StepQuantities.lifted``), R_lift's ``on_table``: paid in full there, the bonus pays a prop as much as a
    lift, and a seed that props keeps propping.
    """

    threshold: float
    distance_cap: float | None = None
    grasped_scale: float = 1.0
    grasp_bonus: float = 0.0
    grasp_radius: float = 0.03
    grasp_falloff: float = 0.02
    grasp_bonus_on_table: float = 1.0
    name: str = "aff"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        distance = chamfer_from_distances(q.hand_aff_dist, self.distance_cap)
        value = torch.where(distance < self.threshold, 0.0, -distance)
        value = torch.where(q.grasped, value * self.grasped_scale, value)
        if not self.grasp_bonus:
            return value
        mean_distance = q.hand_aff_dist.amin(dim=2).mean(dim=1)
        nearness = torch.exp(-(mean_distance - self.grasp_radius).clamp(min=0.0) / self.grasp_falloff)
        return value + self.grasp_bonus * nearness * grasp_pay(q, self.grasp_bonus_on_table)


@dataclasses.dataclass(frozen=True)
class TouchReward(RewardTerm):
    """R_touch (the Touch baseline and the aff_touch ablation): +1 while at least ``fraction`` of the 21
    touch sensors are active."""

    fraction: float
    name: str = "touch"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        return (q.touch_fraction >= self.fraction).to(q.touch_fraction.dtype)


@dataclasses.dataclass(frozen=True)
class ComReward(RewardTerm):
    """R_com (the CoM baseline): minus the mean distance (m) from the 10 hand points to the object's centre
    of mass."""

    name: str = "com"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        return -torch.linalg.vector_norm(q.hand_points - q.object_com[:, None], dim=2).mean(dim=1)


@dataclasses.dataclass(frozen=True)
class LiftReward(RewardTerm):
    """R_lift, a shaping term of ours (not in the paper): while the object is grasped (R_succ's condition),
    the height its centre of mass has gained since the episode's start as a fraction of ``height`` (m),
    clipped to [0, 1].

    R_succ pays the same +1 for an object scooped onto fingers that lie on the table as for one held in the
    air, and a policy finds the scoop first; R_lift grows with the height, so raising the hand pays more
    at every centimetre.

    ``on_table``: the fraction of it paid while the hand also touches the table (grasped but not
    ``StepQuantities.lifted``, the lift metric's condition); 1 pays every grasp alike, 0 only a lift. Paid in
    full, R_lift pays a hand propped on the table that holds the object 7 cm up 0.7 of its maximum at every
    step, and R_table's -1 is all that tells it from a lift: two of three main-job seeds learned that prop
    (results/learning). Paid nothing, the prop that leads one seed to a grasp is gone and it never grasps.
    """

    height: float
    on_table: float = 1.0
    name: str = "lift"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        return grasp_pay(q, self.on_table) * (q.object_lift / self.height).clamp(0.0, 1.0)


@dataclasses.dataclass(frozen=True)
class TablePenalty(RewardTerm):
    """R_table, a shaping term of ours (not in the paper): -1 while the hand touches the table, or with
    ``while_grasped`` only while it also holds the object off the table (R_succ's condition).

    Pressing the hand onto the table beside the object is a local optimum of R_aff and R_touch (low hand,
    fingers on the object) from which no lift follows, and so is the object scooped onto fingers that lie on
    the table, which R_succ pays in full; a lift needs the hand off the table. Charged at every contact, the
    penalty also pays a hand for keeping away from the table, and so from the object: under heavy noise the
    quickstart can learn to hover. Charged only while grasped, it leaves the reach free and charges the scoop
    alone; under heavy noise the policy then keeps scooping instead of lifting (results/noise_heavy.md).
    """

    while_grasped: bool = False
    name: str = "table"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        charged = q.hand_table_contact & q.grasped if self.while_grasped else q.hand_table_contact
        return -charged.to(q.touch_fraction.dtype)


@dataclasses.dataclass(frozen=True)
class ReachReward(RewardTerm):
    """R_reach, a shaping term of ours (not in the paper): minus how far (m) the mean of the 10 hand points is
    beyond ``radius`` of the object's centre of mass; 0 within it.

    Without it a reward of success alone (noprior, DAPG) pays a hand that hovers by the object exactly as much
    as one that leaves, 0, and with R_table's charge for touching the table on the way leaving is the better
    return; R_touch pays nothing until contact either. Flat within ``radius`` (about an object's size), it says
    "come near" and nothing of where to grasp, which stays the method's own terms' business (unlike R_com,
    which pays for the centre of mass itself).
    """

    radius: float
    name: str = "reach"

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        distance = torch.linalg.vector_norm(q.hand_points.mean(dim=1) - q.object_com, dim=1)
        return -(distance - self.radius).clamp(min=0.0)


class PoseReward(RewardTerm):
    """R_pose: minus the hierarchically weighted mean absolute joint-angle error (rad) between the hand and
    the object's target pose from the priors, applied only while at least ``fraction`` of the touch sensors
    are active (Supp. B); 0 otherwise.

    ``level_weights`` maps the levels of ``JOINT_LEVELS`` to their γ (wrist 1.0, knuckle 0.75, middle 0.5,
    distal 0.25 in the paper). The error is the γ-weighted sum divided by the sum of the weights, so the
    value reads as an angle: -0.5 means half a radian off on (weighted) average.
    """

    name = "pose"

    def __init__(self, target_pose: Callable[[str], np.ndarray], level_weights: Mapping[str, float], fraction: float):
        unknown = set(level_weights) - set(JOINT_LEVELS)
        if unknown:
            raise ValueError(f"reward.pose_weights: unknown joint levels {sorted(unknown)}; known: {list(JOINT_LEVELS)}")
        index = {name: i for i, name in enumerate(adroit_model.JOINTS)}
        self._joint_ids = np.array([index[j] for level in level_weights for j in JOINT_LEVELS[level]])
        weights = np.array([level_weights[level] for level in level_weights for _ in JOINT_LEVELS[level]], float)
        self._weights = weights / weights.sum()
        self._target_pose = target_pose
        self._fraction = fraction
        self._targets: dict[str, np.ndarray] = {}
        self._tensors: dict[tuple, tuple[torch.Tensor, ...]] = {}  # (names, dtype, device) -> targets, ids, weights

    def error(self, joint_pos: np.ndarray, object_name: str) -> float:
        """The weighted mean absolute error (rad) of ``joint_pos`` (30,) against the object's target."""
        joints = torch.as_tensor(np.asarray(joint_pos, float))[None]
        return float(self.batched_error(joints, torch.zeros(1, dtype=torch.int64), (object_name,))[0])

    def batched_error(self, joint_pos: torch.Tensor, object_index: torch.Tensor, names) -> torch.Tensor:
        """``error`` of ``N`` hands: ``joint_pos`` (N, 30), each against the target of ``names[object_index]``."""
        key = (tuple(names), joint_pos.dtype, joint_pos.device)
        if key not in self._tensors:
            targets = np.stack([self._target_of(name) for name in names])
            self._tensors[key] = tuple(torch.as_tensor(a, dtype=dtype, device=joint_pos.device) for a, dtype in (
                (targets, joint_pos.dtype), (self._joint_ids, torch.int64), (self._weights, joint_pos.dtype)))
        targets, ids, weights = self._tensors[key]
        return (joint_pos[:, ids] - targets[object_index]).abs() @ weights

    def _target_of(self, object_name: str) -> np.ndarray:
        """The object's target angles (rad) of the weighted joints."""
        target = self._targets.get(object_name)
        if target is None:
            target = self._targets[object_name] = np.asarray(self._target_pose(object_name), float)[self._joint_ids]
        return target

    def batched(self, q: BatchQuantities) -> torch.Tensor:
        error = self.batched_error(q.joint_pos, q.object_index, q.object_names)
        return torch.where(q.touch_fraction < self._fraction, 0.0, -error)


class RewardFunction:
    """Weighted sum of reward terms: the total and every term's unweighted value, in ``N`` worlds
    (``batched``) or in one (``__call__``)."""

    def __init__(self, weighted_terms: list[tuple[float, RewardTerm]]):
        self._terms = [(float(w), term) for w, term in weighted_terms if w != 0.0]

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(term.name for _, term in self._terms)

    def term(self, name: str) -> RewardTerm:
        (term,) = [term for _, term in self._terms if term.name == name]
        return term

    def set_term(self, name: str, **changes) -> None:
        """Replace the parameters ``changes`` of the term ``name`` (e.g. ``on_table`` of R_lift over training)."""
        self._terms = [(weight, dataclasses.replace(term, **changes) if term.name == name else term)
                       for weight, term in self._terms]

    def __call__(self, q: StepQuantities) -> tuple[float, dict[str, float]]:
        total, values = self.batched(BatchQuantities.from_steps([q], (q.object_name,)))
        return float(total[0]), {name: float(value[0]) for name, value in values.items()}

    def batched(self, q: BatchQuantities) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The total and every term's unweighted value in each of ``N`` worlds ((N,) tensors)."""
        values = {term.name: term.batched(q) for _, term in self._terms}
        total = torch.zeros_like(q.touch_fraction)
        for w, term in self._terms:
            total = total + w * values[term.name]
        return total, values
