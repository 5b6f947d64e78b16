"""Statistics whose unit of replication is the seed: a training run is one draw of the method, its evaluation
episodes are draws of that run, so an interval over pooled episodes treats one seed's luck as the method's.

- ``hierarchical_bootstrap``: resample the seeds, then the episodes within each resampled seed; the statistic is
  the mean over seeds of the mean over a seed's episodes. Hand-written: rliable and TorchRL resample one level
  (runs, or samples) only.
- ``iqm_over_seeds``: the interquartile mean of per-seed scores with rliable's stratified bootstrap interval, as
  rliable reports it (Agarwal et al., NeurIPS 2021).
- Paired comparisons pair seeds (``evaluation.metrics.paired_difference`` on per-seed values), not episodes.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np


def _finite(values: Sequence[float | None]) -> np.ndarray:
    return np.array([float(v) for v in values if v is not None and math.isfinite(float(v))], dtype=float)


def hierarchical_bootstrap(per_seed: Sequence[Sequence[float | None]], confidence: float, resamples: int,
                           seed: int) -> dict[str, float | int]:
    """The mean over seeds of each seed's episode mean, with a percentile interval from ``resamples`` draws of
    ``len(per_seed)`` seeds with replacement, each seed's episodes then drawn with replacement. ``per_seed``: one
    sequence of episode values per seed (None and NaN are left out; a seed with none is left out)."""
    seeds = [values for values in map(_finite, per_seed) if len(values)]
    if not seeds:
        return {"mean": math.nan, "ci_low": math.nan, "ci_high": math.nan, "seeds": 0, "episodes": 0}
    rng = np.random.default_rng(seed)
    k = len(seeds)
    chosen = rng.integers(0, k, size=(resamples, k))  # which seed fills each of the k places of a resample
    # Each seed's episode means, resampled at every place of every resample: (seeds, resamples, k).
    means = np.stack([values[rng.integers(0, len(values), size=(resamples, k, len(values)))].mean(axis=2)
                      for values in seeds])
    statistic = np.take_along_axis(means, chosen[None], axis=0)[0].mean(axis=1)
    tail = (1.0 - confidence) / 2.0 * 100.0
    low, high = np.percentile(statistic, [tail, 100.0 - tail])
    return {"mean": float(np.mean([values.mean() for values in seeds])), "ci_low": float(low), "ci_high": float(high),
            "seeds": k, "episodes": int(sum(len(values) for values in seeds))}


def iqm_over_seeds(scores: Sequence[float | None], confidence: float, resamples: int, seed: int) -> dict[str, float | int]:
    """The interquartile mean of per-seed ``scores`` (rliable's ``aggregate_iqm``: the mean of the middle 50%,
    a quarter trimmed from each end) with rliable's stratified bootstrap interval over the seeds."""
    from rliable import library, metrics

    values = _finite(scores)
    if not len(values):
        return {"iqm": math.nan, "ci_low": math.nan, "ci_high": math.nan, "seeds": 0}
    with warnings.catch_warnings():  # rliable 1.2 passes arch the random_state that arch 7 deprecates
        warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
        point, interval = library.get_interval_estimates(
            {"scores": values[:, None]}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=resamples,
            confidence_interval_size=confidence, random_state=np.random.RandomState(seed))
    return {"iqm": float(point["scores"][0]), "ci_low": float(interval["scores"][0, 0]),
            "ci_high": float(interval["scores"][1, 0]), "seeds": len(values)}
