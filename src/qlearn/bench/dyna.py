"""``qlearn bench dyna``: Dyna-Q (n = 50) and prioritized sweeping on the Dyna maze,
qlearn's kernel against the plain-Python loop of the book's companion code
(chapter08/maze.py), side by side in one process, in updates per second.

The companion code is not ours to ship; ``BookStyleMaze``, ``BookStyleModel`` and the
two episode functions below do what it does the way it does it, operation for
operation: states as [row, col] lists copied on every model access, a dict of dicts
as the model, ``np.random``'s choice and binomial for every draw, the greedy action
found by a list comprehension over ``np.max`` of the row, walls checked by list
membership, and for prioritized sweeping a heapq queue with an entry finder and a
set of predecessors per state. Each update there is what qlearn's kernel counts as
one (``DynaAgent.updates``).
"""

from __future__ import annotations

import heapq
import time
from copy import deepcopy
from typing import Any

import numpy as np

from qlearn.agents.dyna import DynaAgent, DynaQ, PrioritizedSweeping
from qlearn.envs.mazes import DYNA_MAZE, maze_mdp
from qlearn.errors import RANDOM_STATE_SEEDS, integer_in

ACTIONS = [0, 1, 2, 3]  # up, down, left, right


class BookStyleMaze:
    """The Dyna maze as the companion code holds it: [row, col] lists, wall lists.

    Examples
    --------
    >>> BookStyleMaze().step([2, 0], 3)
    ([2, 1], 0.0)
    """

    def __init__(self) -> None:
        cells = [(r, c, ch) for r, row in enumerate(DYNA_MAZE) for c, ch in enumerate(row)]
        self.height, self.width = len(DYNA_MAZE), len(DYNA_MAZE[0])
        self.start = next([r, c] for r, c, ch in cells if ch == "S")
        self.goals = [[r, c] for r, c, ch in cells if ch == "G"]
        self.walls = [[r, c] for r, c, ch in cells if ch == "#"]

    def step(self, state: list[int], action: int) -> tuple[list[int], float]:
        """The next [row, col] and the reward (1 on the goal)."""
        x, y = state
        if action == 0:
            x = max(x - 1, 0)
        elif action == 1:
            x = min(x + 1, self.height - 1)
        elif action == 2:
            y = max(y - 1, 0)
        else:
            y = min(y + 1, self.width - 1)
        if [x, y] in self.walls:
            x, y = state
        return [x, y], 1.0 if [x, y] in self.goals else 0.0


def book_style_action(
    state: list[int], q: np.ndarray, epsilon: float, rng: np.random.RandomState
) -> int:
    """Epsilon-greedy as the companion code draws it (ties broken at random).

    Examples
    --------
    >>> book_style_action([0, 0], np.zeros((6, 9, 4)), 0.0, np.random.RandomState(0)) in ACTIONS
    True
    """
    if rng.binomial(1, epsilon) == 1:
        return int(rng.choice(ACTIONS))
    values = q[state[0], state[1], :]
    return int(rng.choice([a for a, v in enumerate(values) if v == np.max(values)]))


class BookStyleModel:
    """The companion code's model: the last (s', r) of each tried (s, a), a dict of
    dicts; with ``queue``, prioritized sweeping's queue and predecessors beside it.

    Examples
    --------
    >>> m = BookStyleModel(np.random.RandomState(0))
    >>> m.feed([0, 0], 1, [1, 0], 0.0)
    >>> m.sample()
    ([0, 0], 1, [1, 0], 0.0)
    """

    def __init__(self, rng: np.random.RandomState, queue: bool = False) -> None:
        self.rng = rng
        self.model: dict[tuple[int, ...], dict[int, list[Any]]] = {}
        self.queue: list[list[Any]] = []
        self.entries: dict[Any, list[Any]] = {}
        self.pushes = 0
        self.predecessors: dict[tuple[int, ...], set[Any]] = {}
        self.with_queue = queue

    def feed(self, state: list[int], action: int, next_state: list[int], reward: float) -> None:
        state, next_state = deepcopy(state), deepcopy(next_state)
        self.model.setdefault(tuple(state), {})[action] = [list(next_state), reward]
        if self.with_queue:
            self.predecessors.setdefault(tuple(next_state), set()).add((tuple(state), action))

    def sample(self) -> tuple[list[int], int, list[int], float]:
        """A seen state uniformly, one of its tried actions uniformly."""
        state = list(self.model)[self.rng.choice(range(len(self.model.keys())))]
        action = list(self.model[state])[self.rng.choice(range(len(self.model[state].keys())))]
        next_state, reward = self.model[state][action]
        return list(deepcopy(state)), action, list(deepcopy(next_state)), reward

    def insert(self, priority: float, state: list[int], action: int) -> None:
        item = (tuple(state), action)
        if item in self.entries:
            self.entries.pop(item)[-1] = None  # the old entry, marked removed
        entry = [-priority, self.pushes, item]
        self.pushes += 1
        self.entries[item] = entry
        heapq.heappush(self.queue, entry)

    def pop(self) -> tuple[list[int], int, list[int], float]:
        while True:
            _, _, item = heapq.heappop(self.queue)
            if item is not None:
                del self.entries[item]
                state, action = item
                next_state, reward = self.model[state][action]
                return list(deepcopy(state)), action, list(deepcopy(next_state)), reward

    def predecessor(self, state: list[int]) -> list[tuple[list[int], int, float]]:
        pairs = self.predecessors.get(tuple(state), set())
        return [(list(s), a, self.model[s][a][1]) for s, a in list(pairs)]


def book_style_dyna_q_episode(
    q: np.ndarray, model: BookStyleModel, maze: BookStyleMaze, n: int, rng: Any
) -> int:
    """One episode of the companion code's Dyna-Q (alpha 0.1, gamma 0.95, epsilon
    0.1); returns its updates (one real and n planned a step).

    Examples
    --------
    >>> rng = np.random.RandomState(0)
    >>> m = BookStyleModel(rng)
    >>> book_style_dyna_q_episode(np.zeros((6, 9, 4)), m, BookStyleMaze(), 5, rng) > 0
    True
    """
    alpha, gamma, state, updates = 0.1, 0.95, maze.start, 0
    while state not in maze.goals:
        action = book_style_action(state, q, 0.1, rng)
        next_state, reward = maze.step(state, action)
        target = reward + gamma * np.max(q[next_state[0], next_state[1], :])
        q[state[0], state[1], action] += alpha * (target - q[state[0], state[1], action])
        model.feed(state, action, next_state, reward)
        for _ in range(n):
            s, a, s2, r = model.sample()
            target = r + gamma * np.max(q[s2[0], s2[1], :])
            q[s[0], s[1], a] += alpha * (target - q[s[0], s[1], a])
        state, updates = next_state, updates + 1 + n
    return updates


def book_style_sweeping_episode(
    q: np.ndarray, model: BookStyleModel, maze: BookStyleMaze, n: int, rng: Any
) -> int:
    """One episode of the companion code's prioritized sweeping (alpha 0.5, gamma 0.95,
    theta 1e-4, epsilon 0.1); returns its updates (the planned ones: no update is
    made from the real step itself).

    Examples
    --------
    >>> rng = np.random.RandomState(0)
    >>> m = BookStyleModel(rng, queue=True)
    >>> book_style_sweeping_episode(np.zeros((6, 9, 4)), m, BookStyleMaze(), 5, rng) > 0
    True
    """
    alpha, gamma, theta, state, updates = 0.5, 0.95, 1e-4, maze.start, 0
    while state not in maze.goals:
        action = book_style_action(state, q, 0.1, rng)
        next_state, reward = maze.step(state, action)
        model.feed(state, action, next_state, reward)
        target = reward + gamma * np.max(q[next_state[0], next_state[1], :])
        priority = np.abs(target - q[state[0], state[1], action])
        if priority > theta:
            model.insert(priority, state, action)
        planned = 0
        while planned < n and model.entries:
            s, a, s2, r = model.pop()
            target = r + gamma * np.max(q[s2[0], s2[1], :])
            q[s[0], s[1], a] += alpha * (target - q[s[0], s[1], a])
            for sp, ap, rp in model.predecessor(s):
                target = rp + gamma * np.max(q[s[0], s[1], :])
                priority = np.abs(target - q[sp[0], sp[1], ap])
                if priority > theta:
                    model.insert(priority, sp, ap)
            planned += 1
        state, updates = next_state, updates + planned
    return updates


def _book_side(sweeping: bool, episodes: int, n: int, seed: int) -> tuple[int, float]:
    rng = np.random.RandomState(seed)
    maze, q = BookStyleMaze(), np.zeros((6, 9, 4))
    model = BookStyleModel(rng, queue=sweeping)
    episode = book_style_sweeping_episode if sweeping else book_style_dyna_q_episode
    t0 = time.perf_counter()
    updates = sum(episode(q, model, maze, n, rng) for _ in range(episodes))
    return updates, time.perf_counter() - t0


def _qlearn_side(make: Any, episodes: int, seed: int, at_least: float) -> tuple[int, float]:
    """The same runs in the kernel, over more seeds until ``at_least`` seconds."""
    mdp = maze_mdp()
    make().fit(mdp, episodes=1, seed=seed, progress=False)  # the kernel loaded first
    updates, seconds, s = 0, 0.0, seed
    while seconds < at_least:
        agent: DynaAgent = make()
        result = agent.fit(mdp, episodes=episodes, seed=s, progress=False)
        updates, seconds, s = updates + agent.updates, seconds + result.seconds, s + 1
    return updates, seconds


def run_dyna_benchmark(
    *, episodes: int = 10, seed: int = 0, repeats: int = 3, at_least: float = 0.3
) -> dict[str, Any]:
    """Updates per second of Dyna-Q (n = 50, Figure 8.2's) and prioritized sweeping
    (n = 5, Example 8.4's) on the Dyna maze, ``episodes`` episodes from scratch a run,
    the book-style loop against qlearn's kernel; each side's fastest of ``repeats``
    runs, taken in turn.

    Parameters
    ----------
    episodes : int, default 10
    seed : int, default 0
    repeats : int, default 3
    at_least : float, default 0.3
        Seconds of kernel time a measurement of qlearn's side sums (over seeds).

    Returns
    -------
    dict
        ``dyna_q`` and ``prioritized_sweeping``: each side's updates, seconds and
        updates per second, and ``ratio`` (qlearn's over the book-style loop's).

    Examples
    --------
    >>> d = run_dyna_benchmark(episodes=1, repeats=1, at_least=0.01)
    >>> d["dyna_q"]["ratio"] > 1
    True
    """
    cases = {
        "dyna_q": (False, 50, lambda: DynaQ(planning_steps=50, alpha=0.1, gamma=0.95)),
        "prioritized_sweeping": (
            True, 5, lambda: PrioritizedSweeping(planning_steps=5, alpha=0.5, gamma=0.95),
        ),
    }  # fmt: skip
    seed = integer_in("seed", seed, 0, RANDOM_STATE_SEEDS)  # the book side's RandomState
    out: dict[str, Any] = {"episodes": episodes, "seed": seed, "repeats": repeats}
    for name, (sweeping, n, make) in cases.items():
        book, ours = [], []
        for _ in range(repeats):
            book.append(_book_side(sweeping, episodes, n, seed))
            ours.append(_qlearn_side(make, episodes, seed, at_least))
        b = max(u / s for u, s in book)
        k = max(u / s for u, s in ours)
        out[name] = {
            "planning_steps": n,
            "book_style": {"updates": book[0][0], "updates_per_second": b},
            "qlearn": {"updates": ours[0][0], "updates_per_second": k},
            "ratio": k / b,
        }
    return out
