"""The mazes of Sutton and Barto's chapter 8: the book's layouts (checked against the
obstacle lists of its companion code, chapter08/maze.py), their shortest paths (a
breadth-first search here, independent of the planner, and value iteration), and
the walls that move after a number of steps."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn.envs.grids import grid_of
from qlearn.envs.mazes import MAZES, UP_DOWN_LEFT_RIGHT, MazeEnv, maze_mdp, scaled
from qlearn.envs.registry import resolve
from qlearn.envs.toytext import p_table

# chapter08/maze.py: (start, goal, obstacles) of each maze, and after the change.
BOOK = {
    "dyna": ((2, 0), (0, 8), {(1, 2), (2, 2), (3, 2), (0, 7), (1, 7), (2, 7), (4, 5)}),
    "blocking": ((5, 3), (0, 8), {(3, i) for i in range(0, 8)}),
    "blocking after": ((5, 3), (0, 8), {(3, i) for i in range(1, 9)}),
    "shortcut": ((5, 3), (0, 8), {(3, i) for i in range(1, 9)}),
    "shortcut after": ((5, 3), (0, 8), {(3, i) for i in range(1, 8)}),
}


def _cells(layout: tuple[str, ...], letter: str) -> set[tuple[int, int]]:
    return {(r, c) for r, row in enumerate(layout) for c, x in enumerate(row) if x == letter}


def _bfs_steps(layout: tuple[str, ...]) -> int:
    """The shortest path from S to G, by breadth-first search over the cells."""
    (start,), (goal,) = _cells(layout, "S"), _cells(layout, "G")
    seen, queue = {start: 0}, deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in UP_DOWN_LEFT_RIGHT:
            nxt = (r + dr, c + dc)
            inside = 0 <= nxt[0] < len(layout) and 0 <= nxt[1] < len(layout[0])
            if inside and layout[nxt[0]][nxt[1]] != "#" and nxt not in seen:
                seen[nxt] = seen[(r, c)] + 1
                queue.append(nxt)
    return seen[goal]


def _planned_steps(mdp: qlearn.FiniteMDP, gamma: float = 0.95) -> float:
    """The steps to the goal value iteration's V(S) implies: V(S) = gamma^(n-1)."""
    plan = qlearn.value_iteration(mdp, gamma, tol=1e-13)
    return 1 + float(np.log(plan.V[int(np.argmax(mdp.initial))]) / np.log(gamma))


@pytest.mark.parametrize("name", sorted(BOOK))
def test_the_layouts_are_the_book_s(name):
    maze, _, after = name.partition(" ")
    layout = MAZES[maze][1 if after else 0]
    assert layout is not None and (len(layout), len(layout[0])) == (6, 9)
    start, goal, walls = BOOK[name]
    assert _cells(layout, "S") == {start} and _cells(layout, "G") == {goal}
    assert _cells(layout, "#") == walls


@pytest.mark.parametrize(
    "name,steps",
    [
        ("dyna", 14),
        ("blocking", 10),
        ("blocking after", 16),
        ("shortcut", 16),
        ("shortcut after", 10),
    ],
)
def test_shortest_paths_by_search_and_by_planning(name, steps):
    maze, _, after = name.partition(" ")
    layout = MAZES[maze][1 if after else 0]
    assert layout is not None
    assert _bfs_steps(layout) == steps  # Figure 8.2: "the shortest path, 14 steps"
    assert _planned_steps(maze_mdp(layout)) == pytest.approx(steps, abs=1e-9)


@pytest.mark.parametrize("scale", [2, 3])
def test_larger_mazes_of_example_8_4(scale):
    layout = scaled(MAZES["dyna"][0], scale)
    assert (len(layout), len(layout[0])) == (6 * scale, 9 * scale)
    assert len(_cells(layout, "#")) == 7 * scale**2
    assert _cells(layout, "S") == {(2 * scale, 0)} and _cells(layout, "G") == {(0, 8 * scale)}
    mdp = maze_mdp(scale=scale)
    assert mdp.n_states == 54 * scale**2
    assert _planned_steps(mdp) == pytest.approx(_bfs_steps(layout), abs=1e-9)
    assert _bfs_steps(layout) == 14 * scale


def test_the_model_is_deterministic_and_pays_only_the_goal():
    mdp = maze_mdp()
    assert mdp.n_outcomes == 1 and np.all(mdp.prob == 1.0)
    goal = 8
    paid = mdp.reward[:, :, 0] > 0
    # only the move up from (1, 8), and right from (0, 7): a wall cell, never entered
    assert np.argwhere(paid).tolist() == [[7, 3], [17, 0]]
    assert np.array_equal(mdp.terminated[:, :, 0], mdp.next_state[:, :, 0] == goal)
    assert mdp.next_state[18, 2, 0] == 18  # left from S: the edge, stays
    assert mdp.next_state[1 * 9 + 1, 3, 0] == 1 * 9 + 1  # right into the wall (1, 2): stays


def test_the_env_hands_over_the_same_model_and_p_table():
    env = gym.make("qlearn/DynaMaze-v0")
    mdp = qlearn.from_gymnasium("dynamaze")
    ours = maze_mdp()
    for field in ("prob", "next_state", "reward", "terminated", "initial"):
        assert np.array_equal(getattr(mdp, field), getattr(ours, field)), field
    assert env.unwrapped.P == p_table(ours)
    assert resolve("blockingmaze") == "qlearn/BlockingMaze-v0"
    assert resolve("shortcutmaze") == "qlearn/ShortcutMaze-v0"
    assert grid_of("qlearn/DynaMaze-v0").letter(18) == "S"
    assert grid_of("qlearn/DynaMaze-v0", {"scale": 2}).shape == (12, 18)


def _walk(env: MazeEnv, actions: list[int]) -> list[dict]:
    return [env.step(a)[4] for a in actions]


def test_the_wall_moves_after_change_at_steps_over_every_episode():
    env = MazeEnv(maze="blocking", change_at=7)
    env.reset(seed=0)
    infos = _walk(env, [2, 2, 2])  # left along the bottom row
    env.reset(seed=1)  # a new episode: the world's clock goes on
    infos += _walk(env, [0, 0, 0, 0])  # up: the wall at (3, 3) stops the agent at (4, 3)
    assert [i["changed"] for i in infos] == [False] * 6 + [True]
    assert env.finite_mdp() is env.models[1] and env.P == p_table(env.models[1])
    assert _planned_steps(env.finite_mdp()) == pytest.approx(16, abs=1e-9)
    assert MazeEnv(maze="blocking").changed is False  # a new env: the world starts again
    assert MazeEnv(maze="shortcut").change_at == 3_000 and MazeEnv().change_at is None


def test_an_agent_the_moved_wall_lands_on_walks_out():
    env = MazeEnv(maze="blocking", change_at=7)
    env.reset(seed=0)
    # from S (5, 3): right to (5, 8), up to (4, 8), up into the gap (3, 8): 7 steps
    for a in (3, 3, 3, 3, 3, 0, 0):
        env.step(a)
    assert env.changed and divmod(env.s, 9) == (3, 8)  # the gap is a wall now
    s, reward, terminated, *_ = env.step(0)  # up, out of the wall
    assert divmod(s, 9) == (2, 8) and reward == 0.0 and not terminated
    for _ in range(2):
        s, reward, terminated, *_ = env.step(0)
    assert (s, reward, terminated) == (8, 1.0, True)


def test_q_learning_on_the_dyna_maze_finds_the_14_step_path():
    # Off-policy from a uniformly random behaviour: the greedy optimum everywhere.
    # (The book's epsilon 0.1 from zeros settles on a 16-step path here: exploring
    # that little, Q(S, down) is still below the upper route's after 3,000 episodes.)
    agent = qlearn.QLearning(alpha=0.5, gamma=0.95, epsilon=1.0)
    agent.fit("dynamaze", episodes=200, seed=0, progress=False)
    report = agent.evaluate("dynamaze", episodes=1, seed=0)
    assert report.optimality is not None and report.optimality.agreement == 1.0
    assert report.optimality.policy_mean_steps == 14.0 == report.mean_steps


def test_render_shows_the_agent_on_the_walls_in_force():
    env = MazeEnv(render_mode="ansi", maze="shortcut", change_at=1)
    env.reset(seed=0)
    assert env.render().splitlines()[3] == ".########"
    env.step(0)
    assert env.render().splitlines()[3] == ".#######." and env.render().count("A") == 1
