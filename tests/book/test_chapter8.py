"""The chapter 8 figures against the book (Sutton and Barto, 2nd edition): each
claim below is read off the book's figure or its text, as each test says, and
checked on the mean over runs, with margins for the noise of that many runs."""

from __future__ import annotations

import numpy as np
import pytest

from qlearn.book.chapter8 import (
    cumulative_reward,
    example_8_4,
    figure_8_2,
    figure_8_4,
    figure_8_5,
    greedy_path_length,
)
from qlearn.envs.mazes import maze_mdp


@pytest.fixture(scope="module")
def fig_8_2():
    return figure_8_2(runs=30, seed=0)  # the book averages 30 runs


def test_figure_8_2_planning_finds_the_short_path_in_a_few_episodes(fig_8_2):
    """Figure 8.2 and its text: with n = 50 the agent is near the 14-step shortest path
    by the third episode; n = 5 takes a few more; without planning (n = 0) each
    episode backs the value up one step, and it is far from the path for many
    episodes (the book's curve comes down near 14 only after some 25 episodes)."""
    mean = {k: np.asarray(s.mean) for k, s in fig_8_2.series.items()}
    assert mean["50"][2] <= 14 + 6  # episode 3 (epsilon 0.1 adds steps on the way)
    assert mean["5"][2] > mean["50"][2] and mean["5"][9] <= 14 + 6  # by episode 10
    assert mean["0"][2] > 200 and mean["0"][9] > 60  # episodes 3 and 10: still far
    for k in ("0", "5", "50"):  # all end near the path, epsilon-greedy: 14 and a few
        assert 14 <= mean[k][-10:].mean() <= 14 + 6, k
    # the first episode: a random walk to the goal for every n (several hundred steps)
    assert all(300 < mean[k][0] < 3_000 for k in mean)


def test_figure_8_2_json_has_each_series_by_name(fig_8_2):
    d = fig_8_2.to_dict()
    assert sorted(d["series"]) == ["0", "5", "50"] and d["runs"] == 30
    assert d["seeds"] == list(range(30)) and len(d["series"]["5"]["runs"]) == 30
    run = np.asarray(d["series"]["50"]["runs"])
    assert run.shape == (30, 50) and np.allclose(run.mean(axis=0), d["series"]["50"]["mean"])


def test_figure_8_4_dyna_q_plus_finds_the_new_way_sooner():
    """Figure 8.4: both curves flatten after the wall moves at step 1,000 (the old way
    is blocked); Dyna-Q+ finds the new one sooner and ends with more reward."""
    fig = figure_8_4(runs=20, seed=0)
    q, plus = (np.asarray(fig.series[k].mean) for k in ("Dyna-Q", "Dyna-Q+"))
    assert q[999] > 20 and plus[999] > 20  # both learned the first way
    for curve in (q, plus):  # flatter just after the change than just before it
        assert curve[1299] - curve[999] < curve[999] - curve[699]
    assert plus[-1] > q[-1] + 30
    assert plus[-1] - plus[1999] > q[-1] - q[1999]  # faster at the end


def test_figure_8_5_only_dyna_q_plus_takes_the_shortcut():
    """Figure 8.5: after step 3,000 a shorter way opens; Dyna-Q+ finds it, Dyna-Q keeps
    the long way. The long way is 16 steps and the shortcut 10 (plus epsilon's
    detours): reward per step over the last 1,500 steps above 1/13 for Dyna-Q+,
    below 1/15 for Dyna-Q."""
    fig = figure_8_5(runs=20, seed=0)
    q, plus = (np.asarray(fig.series[k].mean) for k in ("Dyna-Q", "Dyna-Q+"))
    assert (plus[-1] - plus[4499]) / 1500 > 1 / 13
    assert (q[-1] - q[4499]) / 1500 < 1 / 15


def test_example_8_4_prioritized_sweeping_needs_fewer_updates():
    """Example 8.4's figure: prioritized sweeping reaches the optimal solution with
    fewer updates than Dyna-Q at every maze size (both grow with the size)."""
    fig = example_8_4(runs=10, seed=0, scales=(1, 2, 3))
    ps, dq = (np.asarray(fig.series[k].mean) for k in ("prioritized sweeping", "Dyna-Q"))
    assert fig.x == [47, 188, 423]
    assert (ps < dq).all() and ps[0] * 3 < dq[0]
    assert (np.diff(ps) > 0).all() and (np.diff(dq) > 0).all()


def test_the_helpers_on_hand_made_runs():
    assert cumulative_reward([3, 2, 4], [1.0, 1.0, 0.0], 8) == [0, 0, 1, 1, 2, 2, 2, 2]
    maze = maze_mdp()
    left = np.full(54, 2)  # always left: never reaches the goal
    assert greedy_path_length(maze, left, 100) is None
