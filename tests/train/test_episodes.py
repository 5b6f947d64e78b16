import numpy as np
import pytest

from dexvip.training.episodes import EpisodeStats, per_object_rates


def _stats(success, lifted, objects) -> EpisodeStats:
    n = len(success)
    return EpisodeStats(success=np.array(success, bool), lifted=np.array(lifted, bool), reward=np.zeros(n),
                        length=np.full(n, 200), diverged=np.zeros(n, bool), object_index=np.array(objects, int),
                        terms={})


def test_per_object_rates_split_success_and_lift_by_the_episodes_object():
    stats = _stats(success=[1, 0, 1, 1, 0], lifted=[1, 0, 0, 1, 0], objects=[0, 0, 2, 2, 2])
    rates = per_object_rates(stats, ["cup", "knob", "bulb"])
    assert rates == {"success_rate/cup": 0.5, "lift_rate/cup": 0.5, "episode_share/cup": 0.4,
                     "success_rate/bulb": pytest.approx(2 / 3), "lift_rate/bulb": pytest.approx(1 / 3),
                     "episode_share/bulb": 0.6}


def test_per_object_rates_of_a_batch_without_finished_episodes_are_empty():
    assert per_object_rates(_stats([], [], []), ["cup"]) == {}
