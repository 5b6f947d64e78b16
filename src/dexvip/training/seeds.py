"""The seeds of the numbered parts of a seeded job: a training run's iterations, an evaluation's batches."""

from __future__ import annotations

# Added to an evaluation's seeds, so that its batch k is not seeded like iteration k of a run with the same seed.
EVALUATION_SEED_OFFSET = 12_345
# Added to the seeds of a resumed run's collector processes, so that they differ from any iteration's seed.
RESUMED_COLLECTORS_SEED_OFFSET = 54_321


def derived_seed(seed: int, index: int, offset: int = 0) -> int:
    """The seed of part ``index`` of a job seeded with ``seed`` (distinct across both), plus ``offset``."""
    return (seed * 1_000_003 + index * 7_919 + offset) % (2**31 - 1)
