"""Per-episode statistics from collected TensorDicts (time as the last batch dimension)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from tensordict import TensorDictBase

from dexvip.sim.grasp_success import grasp_success


@dataclasses.dataclass(frozen=True)
class EpisodeStats:
    """Completed episodes of a batch: success (``dexvip.sim.grasp_success`` over ``window`` steps), lifted at the
    last step, episode reward (sum), length, divergence, object index, per-term reward sums."""

    success: np.ndarray
    lifted: np.ndarray
    reward: np.ndarray
    length: np.ndarray
    diverged: np.ndarray
    object_index: np.ndarray
    terms: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.success)


def episode_stats(batch: TensorDictBase, window: int) -> EpisodeStats:
    """Split ``batch`` ([..., T]) at its ``("next", "done")`` flags; episodes cut by the batch end are left out."""
    flat = batch.reshape(-1, batch.shape[-1]) if batch.ndim > 1 else batch.unsqueeze(0)
    nxt = flat["next"]
    done = nxt["done"].squeeze(-1).numpy()
    grasped = nxt["grasped"].squeeze(-1).numpy()
    lifted = nxt["lifted"].squeeze(-1).numpy()
    # RewardSum's running total is the reward as defined (before any scaling for the critic).
    summed = "episode_reward" in nxt.keys()
    reward = (nxt["episode_reward"] if summed else nxt["reward"]).squeeze(-1).numpy()
    diverged = nxt["diverged"].squeeze(-1).numpy()
    objects = flat["object_index"].squeeze(-1).numpy()
    step_count = nxt["step_count"].squeeze(-1).numpy() if "step_count" in nxt.keys() else None
    term_keys = list(nxt["reward_terms"].keys()) if "reward_terms" in nxt.keys() else []
    term_values = {k: nxt["reward_terms", k].squeeze(-1).numpy() for k in term_keys}
    rows: dict[str, list] = {k: [] for k in ("success", "lifted", "reward", "length", "diverged", "object_index")}
    terms: dict[str, list] = {k: [] for k in term_keys}
    for row in range(done.shape[0]):
        ends = np.flatnonzero(done[row])
        for end in ends:
            length = int(step_count[row, end]) if step_count is not None else None
            start = end + 1 - length if length is not None else (ends[ends < end].max() + 1 if (ends < end).any() else 0)
            if start < 0:
                continue  # began in a previous batch
            segment = slice(start, end + 1)
            rows["success"].append(grasp_success(grasped[row, segment], diverged[row, segment], window))
            rows["lifted"].append(bool(lifted[row, end]))
            rows["reward"].append(float(reward[row, end] if summed else reward[row, segment].sum()))
            rows["length"].append(end + 1 - start)
            rows["diverged"].append(bool(diverged[row, end]))
            rows["object_index"].append(int(objects[row, start]))
            for k in term_keys:
                terms[k].append(float(term_values[k][row, segment].sum()))
    return EpisodeStats(
        success=np.array(rows["success"], bool),
        lifted=np.array(rows["lifted"], bool),
        reward=np.array(rows["reward"], float),
        length=np.array(rows["length"], int),
        diverged=np.array(rows["diverged"], bool),
        object_index=np.array(rows["object_index"], int),
        terms={k: np.array(v, float) for k, v in terms.items()},
    )


def per_object_rates(stats: EpisodeStats, object_names: Sequence[str]) -> dict[str, float]:
    """Success and lift rate (fractions) of each object that completed an episode in ``stats``, keyed
    ``success_rate/<object>`` and ``lift_rate/<object>``, and its share of the completed episodes
    (``episode_share/<object>``: a third each on three objects drawn uniformly, more for those
    ``object_sampling=balanced`` favours); ``object_names`` in the env's object order. On a set of several
    objects the overall rate hides which objects the policy grasps."""
    rates = {}
    for index, name in enumerate(object_names):
        mine = stats.object_index == index
        if mine.any():
            rates[f"success_rate/{name}"] = float(stats.success[mine].mean())
            rates[f"lift_rate/{name}"] = float(stats.lifted[mine].mean())
            rates[f"episode_share/{name}"] = float(mine.mean())
    return rates
