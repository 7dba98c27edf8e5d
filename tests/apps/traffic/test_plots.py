"""The traffic figure against its baseline image, and the numbers behind it."""

import numpy as np
import pytest

from figures import assert_looks_like
from qlearn.apps.traffic import Intersection
from qlearn.apps.traffic.plots import policy_map, simulate_queues, traffic_figure
from qlearn.apps.traffic.report import compare_controllers


@pytest.fixture(scope="module")
def report():
    return compare_controllers(Intersection(arrival_rates=(0.15, 0.1), queue_cap=6), episodes=300)


def test_the_figure_looks_as_it_did(report, tmp_path):
    traffic_figure(report, tmp_path / "traffic.png", seed=1)
    assert_looks_like(tmp_path / "traffic.png", "traffic.png")


def test_the_policy_map_is_the_policy(report):
    x = report.intersection
    pi = report.scores["optimal"].policy
    m = policy_map(x, pi, 1, x.min_intervals)
    assert m.shape == (7, 7)
    assert m[2, 5] == pi[x.state(2, 5, 1, x.min_intervals)]
    assert m[6, 0] == 1 and m[0, 6] == 0  # EW green, NS long: switch; EW long: keep


def test_the_simulated_queues_follow_the_model(report):
    x = report.intersection
    mdp = x.mdp()
    pi = report.scores["fixed_time"].policy
    q = simulate_queues(x, mdp, pi, steps=200, seed=5)
    assert np.array_equal(q, simulate_queues(x, mdp, pi, steps=200, seed=5))
    assert not np.array_equal(q, simulate_queues(x, mdp, pi, steps=200, seed=6))
    assert (q >= 0).all() and (q <= x.queue_cap).all() and (q[0] == 0).all()
    # a green approach loses at most 3 vehicles an interval (capacity 2.5, rounded up)
    assert (np.diff(q, axis=0) >= -3).all()
