"""Derived seeds: a training run's iterations and an evaluation's batches."""

from __future__ import annotations

from dexvip.training.seeds import EVALUATION_SEED_OFFSET, derived_seed


def test_derived_seeds_are_those_existing_runs_and_evaluations_were_seeded_with():
    # The formulas of train.iteration_seed and evaluate.batch_seed before they became one function.
    assert [derived_seed(3, k) for k in range(3)] == [3_000_009, 3_007_928, 3_015_847]
    assert derived_seed(3, 2, EVALUATION_SEED_OFFSET) == 3_028_192
    assert derived_seed(2_000, 1) == (2_000 * 1_000_003 + 7_919) % (2**31 - 1)


def test_derived_seeds_differ_across_seeds_indices_and_jobs():
    training = {derived_seed(seed, k) for seed in range(10) for k in range(100)}
    evaluation = {derived_seed(seed, k, EVALUATION_SEED_OFFSET) for seed in range(10) for k in range(100)}
    assert len(training) == len(evaluation) == 1_000
    assert not training & evaluation
