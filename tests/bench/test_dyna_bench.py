"""``qlearn bench dyna``'s book-style side is the same task as qlearn's: the same maze,
the same algorithms (checked here on what they do, not on how fast)."""

from __future__ import annotations

import json

import numpy as np

from cli_runner import run_cli
from qlearn.bench.dyna import (
    BookStyleMaze,
    BookStyleModel,
    book_style_dyna_q_episode,
    book_style_sweeping_episode,
)
from qlearn.envs.mazes import maze_mdp


def test_the_book_style_maze_is_the_dyna_maze():
    maze, mdp = BookStyleMaze(), maze_mdp()
    for s in range(54):
        r, c = divmod(s, 9)
        if [r, c] in maze.walls or [r, c] in maze.goals:
            continue
        for a in range(4):
            (r2, c2), reward = maze.step([r, c], a)
            assert r2 * 9 + c2 == mdp.next_state[s, a, 0] and reward == mdp.reward[s, a, 0]
    assert maze.start == [2, 0] and maze.goals == [[0, 8]]


def test_the_book_style_queue_keeps_the_latest_priority_and_first_come():
    m = BookStyleModel(np.random.RandomState(0), queue=True)
    for s, p in (([0, 0], 0.5), ([0, 1], 2.0), ([0, 2], 0.5)):
        m.feed(s, 0, [1, 1], 0.0)
        m.insert(p, s, 0)
    m.insert(0.25, [0, 0], 0)  # re-queued: its new priority, the back of the line
    order = [m.pop()[0] for _ in range(3)]
    assert order == [[0, 1], [0, 2], [0, 0]] and not m.entries
    assert sorted(x[0] for x in m.predecessor([1, 1])) == [[0, 0], [0, 1], [0, 2]]


def test_the_book_style_learners_learn_the_maze():
    """Both book-style loops reach the goal and back its value up: after a few
    episodes the start's best value is that of a path to the goal (gamma**k, k >= 13)."""
    for episode, n in ((book_style_dyna_q_episode, 5), (book_style_sweeping_episode, 5)):
        rng = np.random.RandomState(1)
        q = np.zeros((6, 9, 4))
        model = BookStyleModel(rng, queue=episode is book_style_sweeping_episode)
        updates = [episode(q, model, BookStyleMaze(), n, rng) for _ in range(5)]
        assert min(updates) > 0
        assert 0 < q[2, 0].max() <= 0.95**13 + 1e-12


def test_bench_dyna_json_names_each_side(tmp_path):
    r = run_cli("bench", "dyna", "--episodes", "1", "--repeats", "1", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for name, n in (("dyna_q", 50), ("prioritized_sweeping", 5)):
        side = d[name]
        assert side["planning_steps"] == n and side["ratio"] > 0
        assert side["book_style"]["updates"] > 0 and side["qlearn"]["updates"] > 0
