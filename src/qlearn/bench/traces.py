"""``qlearn bench traces``: semi-gradient SARSA with tile coding, and Sarsa(lambda)
with replacing traces, on the book's Mountain Car: qlearn's kernel against the
plain-Python loop of the book's companion code (chapter10/mountain_car.py and
chapter12/mountain_car.py), side by side in one process, in steps per second.

The companion code is not ours to ship; ``BookStyleValue`` and ``book_style_episode``
do what it does the way it does it, operation for operation: tiles3's ``tiles``
over a dict IHT of 2048 with the action as an int, ``np.sum`` of the weights of the
active tiles for each action's value, ``np.random``'s binomial and choice for the
epsilon-greedy pick, the car's step in Python floats, and for Sarsa(lambda) a dense
trace of 2048 decayed and added to the weights in whole-array NumPy operations
every step.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from qlearn.book.chapter10 import book_agent, book_car
from qlearn.errors import RANDOM_STATE_SEEDS, integer_in

POSITION_MIN, POSITION_MAX = -1.2, 0.5
VELOCITY_MIN, VELOCITY_MAX = -0.07, 0.07
ACTIONS = [-1, 0, 1]


def book_style_tiles(table: dict[tuple[int, ...], int], size: int, tilings: int,
                     floats: list[float], ints: list[int]) -> list[int]:  # fmt: skip
    """tiles3's ``tiles`` over a dict IHT, as the companion code calls it.

    Examples
    --------
    >>> book_style_tiles({}, 1024, 8, [3.6, 7.21], [])
    [0, 1, 2, 3, 4, 5, 6, 7]
    """
    qfloats = [math.floor(f * tilings) for f in floats]
    out = []
    for tiling in range(tilings):
        coords, b = [tiling], tiling
        for q in qfloats:
            coords.append((q + b) // tilings)
            b += tiling * 2
        coords.extend(ints)
        key = tuple(coords)
        if key not in table:
            table[key] = len(table) if len(table) < size else hash(key) % size
        out.append(table[key])
    return out


class BookStyleValue:
    """The companion code's ValueFunction (chapter 10) and, with ``lam``, its
    chapter 12 Sarsa(lambda) learner: 8 tilings, an IHT of 2048, step size alpha/8.

    Examples
    --------
    >>> BookStyleValue(0.5).value(-0.5, 0.0, 1)
    0.0
    """

    def __init__(self, alpha: float, lam: float | None = None, tilings: int = 8) -> None:
        self.size, self.tilings, self.lam = 2048, tilings, lam
        self.step_size = alpha / tilings
        self.table: dict[tuple[int, ...], int] = {}
        self.weights = np.zeros(self.size)
        self.trace = np.zeros(self.size)
        self.position_scale = tilings / (POSITION_MAX - POSITION_MIN)
        self.velocity_scale = tilings / (VELOCITY_MAX - VELOCITY_MIN)

    def active(self, position: float, velocity: float, action: int) -> list[int]:
        """The tiles of (position, velocity, action)."""
        floats = [self.position_scale * position, self.velocity_scale * velocity]
        return book_style_tiles(self.table, self.size, self.tilings, floats, [action])

    def value(self, position: float, velocity: float, action: int) -> float:
        """q(s, a): 0 at the goal."""
        if position == POSITION_MAX:
            return 0.0
        return float(np.sum(self.weights[self.active(position, velocity, action)]))

    def learn(self, position: float, velocity: float, action: int, target: float) -> None:
        """One update toward ``target``: semi-gradient, or through the trace."""
        tiles = self.active(position, velocity, action)
        delta = target - np.sum(self.weights[tiles])
        if self.lam is None:
            for tile in tiles:
                self.weights[tile] += self.step_size * delta
        else:
            self.trace *= self.lam  # (gamma 1)
            self.trace[tiles] = 1.0  # replacing
            self.weights += self.step_size * delta * self.trace


def book_style_step(position: float, velocity: float, action: int) -> tuple[float, float]:
    """The companion code's car: velocity then position, each clipped, stopped at the wall.

    Examples
    --------
    >>> book_style_step(-0.5, 0.0, 1)[0] < -0.49
    True
    """
    velocity = velocity + 0.001 * action - 0.0025 * math.cos(3 * position)
    velocity = min(max(VELOCITY_MIN, velocity), VELOCITY_MAX)
    position = min(max(POSITION_MIN, position + velocity), POSITION_MAX)
    if position == POSITION_MIN:
        velocity = 0.0
    return position, velocity


def _pick(value: BookStyleValue, position: float, velocity: float, rng: Any) -> int:
    if rng.binomial(1, 0.0) == 1:  # the companion code's epsilon 0, still drawn
        return int(rng.choice(ACTIONS))
    values = [value.value(position, velocity, a) for a in ACTIONS]
    return int(rng.choice([a for a, v in zip(ACTIONS, values, strict=True) if v == np.max(values)]))


def book_style_episode(value: BookStyleValue, rng: Any, limit: int = 10_000) -> int:
    """One episode of one-step semi-gradient SARSA (or Sarsa(lambda)); its steps.

    Examples
    --------
    >>> book_style_episode(BookStyleValue(0.5), np.random.RandomState(0), limit=5)
    5
    """
    position, velocity = rng.uniform(-0.6, -0.4), 0.0
    action = _pick(value, position, velocity, rng)
    steps = 0
    while position != POSITION_MAX and steps < limit:
        new_position, new_velocity = book_style_step(position, velocity, action)
        new_action = _pick(value, new_position, new_velocity, rng)
        target = -1.0 + value.value(new_position, new_velocity, new_action)
        value.learn(position, velocity, action, target)
        position, velocity, action = new_position, new_velocity, new_action
        steps += 1
    return steps


def _book_side(lam: float | None, episodes: int, seed: int) -> tuple[int, float]:
    rng, value = np.random.RandomState(seed), BookStyleValue(0.5, lam)
    t0 = time.perf_counter()
    steps = sum(book_style_episode(value, rng) for _ in range(episodes))
    return steps, time.perf_counter() - t0


def _qlearn_side(lam: float, episodes: int, seed: int, at_least: float) -> tuple[int, float]:
    book_agent(0.5 / 8, lam).fit(book_car(), episodes=1, seed=seed, progress=False)  # loaded
    steps, seconds, s = 0, 0.0, seed
    while seconds < at_least:
        result = book_agent(0.5 / 8, lam).fit(book_car(), episodes=episodes, seed=s, progress=False)
        steps, seconds, s = steps + result.steps, seconds + result.seconds, s + 1
    return steps, seconds


def run_traces_benchmark(
    *, episodes: int = 5, seed: int = 0, repeats: int = 3, at_least: float = 0.3
) -> dict[str, Any]:
    """Steps per second of semi-gradient SARSA (lambda 0) and Sarsa(lambda = 0.9,
    replacing) on Mountain Car (alpha 0.5/8, 8 tilings), ``episodes`` episodes from
    scratch a run, the book-style loop against qlearn's kernel; each side's fastest of
    ``repeats`` runs, taken in turn.

    Parameters
    ----------
    episodes : int, default 5
    seed : int, default 0
    repeats : int, default 3
    at_least : float, default 0.3
        Seconds of kernel time a measurement of qlearn's side sums (over seeds).

    Returns
    -------
    dict
        ``semi_gradient_sarsa`` and ``sarsa_lambda``: each side's steps and steps per
        second, and ``ratio`` (qlearn's over the book-style loop's).

    Examples
    --------
    >>> d = run_traces_benchmark(episodes=1, repeats=1, at_least=0.01)
    >>> d["sarsa_lambda"]["ratio"] > 1
    True
    """
    seed = integer_in("seed", seed, 0, RANDOM_STATE_SEEDS)  # the book side's RandomState
    out: dict[str, Any] = {"episodes": episodes, "seed": seed, "repeats": repeats}
    for name, lam in (("semi_gradient_sarsa", None), ("sarsa_lambda", 0.9)):
        book, ours = [], []
        for _ in range(repeats):
            book.append(_book_side(lam, episodes, seed))
            ours.append(_qlearn_side(lam or 0.0, episodes, seed, at_least))
        b = max(n / s for n, s in book)
        k = max(n / s for n, s in ours)
        out[name] = {
            "lam": lam or 0.0,
            "book_style": {"steps": book[0][0], "steps_per_second": b},
            "qlearn": {"steps": ours[0][0], "steps_per_second": k},
            "ratio": k / b,
        }
    return out
