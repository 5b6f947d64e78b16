"""Statistics over seeds against cases worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dexvip.reporting.statistics import hierarchical_bootstrap, iqm_over_seeds


def test_two_seeds_that_always_fail_and_always_succeed_span_the_whole_range():
    """Seed means 0 and 100 with no spread within a seed: a resample of 2 seeds holds both (p = 1/2, mean 50),
    or one of them twice (p = 1/4 each, means 0 and 100), so the 95% interval is [0, 100] around 50."""
    result = hierarchical_bootstrap([[0.0] * 20, [100.0] * 20], 0.95, 4000, seed=0)
    assert result["mean"] == 50.0 and (result["ci_low"], result["ci_high"]) == (0.0, 100.0)
    assert (result["seeds"], result["episodes"]) == (2, 40)
    narrow = hierarchical_bootstrap([[0.0] * 20, [100.0] * 20], 0.40, 4000, seed=0)
    assert (narrow["ci_low"], narrow["ci_high"]) == (50.0, 50.0)  # the middle 40% all draw both seeds


def test_one_seed_is_the_bootstrap_of_its_episodes():
    """One seed of 2 episodes, 0 and 100: each resample's mean is 0, 50 or 100 with p = 1/4, 1/2, 1/4."""
    result = hierarchical_bootstrap([[0.0, 100.0]], 0.95, 4000, seed=1)
    assert result["mean"] == 50.0 and (result["ci_low"], result["ci_high"]) == (0.0, 100.0)
    assert (hierarchical_bootstrap([[0.0, 100.0]], 0.40, 4000, seed=1)["ci_low"]) == 50.0


def test_seeds_of_equal_means_give_an_interval_of_the_episode_spread_alone():
    """Four seeds whose episodes are each half 0, half 100: every seed's mean is 50, so only the episodes'
    resampling moves the statistic; its spread is that of a mean of 4 x 20 coin flips (sd 50 / sqrt(80))."""
    result = hierarchical_bootstrap([[0.0, 100.0] * 10] * 4, 0.95, 4000, seed=2)
    assert result["mean"] == 50.0
    half_width = (result["ci_high"] - result["ci_low"]) / 2
    assert half_width == pytest.approx(1.96 * 50 / math.sqrt(80), rel=0.15)


def test_missing_values_and_empty_seeds_are_left_out():
    result = hierarchical_bootstrap([[None, float("nan")], [100.0, None]], 0.95, 200, seed=0)
    assert (result["mean"], result["seeds"], result["episodes"]) == (100.0, 1, 1)
    assert math.isnan(hierarchical_bootstrap([[None]], 0.95, 200, seed=0)["mean"])


def test_the_interquartile_mean_of_four_seeds_is_the_mean_of_the_middle_two():
    """IQM trims a quarter from each end: of 0, 10, 20 and 100 it keeps 10 and 20."""
    result = iqm_over_seeds([100.0, 0.0, 20.0, 10.0], 0.95, 2000, seed=0)
    assert result["iqm"] == 15.0 and result["seeds"] == 4
    assert result["ci_low"] <= 15.0 <= result["ci_high"] and result["ci_low"] >= 0.0 and result["ci_high"] <= 100.0
    assert iqm_over_seeds([100.0, 0.0, 20.0, 10.0], 0.95, 2000, seed=0) == result
    same = iqm_over_seeds([40.0] * 4, 0.95, 500, seed=0)
    assert (same["iqm"], same["ci_low"], same["ci_high"]) == (40.0, 40.0, 40.0)
    assert np.isnan(iqm_over_seeds([None], 0.95, 100, seed=0)["iqm"])
