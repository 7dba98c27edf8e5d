"""Sutton and Barto's chapter 8 figures (2nd edition), from qlearn's Dyna agents on the
book's mazes, with the book's settings (its companion code's, chapter08/maze.py,
where the book does not print them).

- Figure 8.2: steps per episode on the Dyna maze for 0, 5 and 50 planning steps
  (alpha 0.1, gamma 0.95, epsilon 0.1; 50 episodes; the book averages 30 runs).
- Figure 8.4: cumulative reward on the blocking maze over 3,000 steps, the wall
  moving after 1,000, Dyna-Q against Dyna-Q+ (alpha 1, 10 planning steps, kappa
  1e-4, the book's last-outcome model).
- Figure 8.5: the shortcut maze over 6,000 steps, the shortcut opening after 3,000
  (50 planning steps, kappa 1e-3).
- Example 8.4: the updates until the greedy policy is optimal on the Dyna maze at
  growing resolutions, prioritized sweeping against Dyna-Q (5 planning steps, alpha
  0.5, theta 1e-4; "optimal" as the companion code checks it: the greedy path from
  the start within 1.2 times the shortest).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qlearn.agents.dyna import DynaAgent, DynaQ, DynaQPlus, PrioritizedSweeping
from qlearn.agents.tabular import TrainingRun
from qlearn.envs.mazes import DYNA_MAZE, MAZES, maze_mdp, scaled
from qlearn.errors import UserError, is_integer
from qlearn.mdp import FiniteMDP
from qlearn.progress import TrialBar


@dataclass(frozen=True)
class Series:
    """One line of a figure: its mean over runs, and each run's values."""

    mean: list[float]
    runs: list[list[float]]


@dataclass(frozen=True)
class Figure:
    """A reproduced figure: what is on each axis, each series by name, and how it was
    made (``settings``, ``runs``, ``seeds``); ``book`` says what the book shows.

    Examples
    --------
    >>> fig = figure_8_2(runs=2, episodes=3)
    >>> sorted(fig.series), fig.x
    (['0', '5', '50'], [1, 2, 3])
    """

    name: str
    title: str
    x_label: str
    y_label: str
    x: list[Any]  # (episodes, steps or sizes: whole numbers)
    series: dict[str, Series]
    runs: int
    seeds: list[int]
    settings: dict[str, Any]
    book: str
    log_y: bool = False
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The figure as JSON: each series' mean and runs by name, runs and seeds.

        Returns
        -------
        dict

        Examples
        --------
        >>> figure_8_2(runs=1, episodes=2).to_dict()["series"]["50"]["mean"][0] > 14
        True
        """
        return {
            "figure": self.name,
            "title": self.title,
            "x_label": self.x_label,
            "y_label": self.y_label,
            "x": self.x,
            "series": {k: {"mean": s.mean, "runs": s.runs} for k, s in self.series.items()},
            "runs": self.runs,
            "seeds": self.seeds,
            "settings": self.settings,
            "book": self.book,
            "notes": self.notes,
        }


def series_of(runs: Any) -> Series:
    """A series from each run's values (rows): their mean and the runs.

    Examples
    --------
    >>> series_of([[1, 2], [3, 4]]).mean
    [2.0, 3.0]
    """
    values = np.asarray(runs, dtype=float)
    return Series(values.mean(axis=0).tolist(), values.tolist())


def run_seeds(runs: int, seed: int) -> list[int]:
    """The seeds of ``runs`` runs from ``seed`` on, both checked.

    Examples
    --------
    >>> run_seeds(3, 10)
    [10, 11, 12]
    """
    if not is_integer(runs) or not 1 <= runs <= 10_000:
        raise UserError(f"runs must be a whole number in 1..10,000, got {runs!r}")
    if not is_integer(seed) or not 0 <= seed < 2**63 - 10_000:
        raise UserError(f"seed must be a whole number >= 0, got {seed!r}")
    return list(range(seed, seed + runs))


def figure_8_2(
    *, runs: int = 30, seed: int = 0, episodes: int = 50, progress: bool | None = None
) -> Figure:
    """Figure 8.2: Dyna-Q's steps per episode on the Dyna maze for n = 0, 5 and 50
    planning steps, the mean over ``runs`` runs (the same seeds for each n).

    Parameters
    ----------
    runs : int, default 30
        The book's 30.
    seed : int, default 0
        Run i has seed ``seed + i``.
    episodes : int, default 50
    progress : bool or None
        A bar past about 2 s (None), always, or never.

    Returns
    -------
    Figure

    Examples
    --------
    >>> fig = figure_8_2(runs=3)
    >>> fig.series["50"].mean[2] < fig.series["0"].mean[2]
    True
    """
    seeds = run_seeds(runs, seed)
    settings = {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1, "episodes": episodes}
    mdp = maze_mdp(DYNA_MAZE)
    series = {}
    with TrialBar(3 * runs, progress, "Figure 8.2") as bar:
        for n in (0, 5, 50):
            lengths = []
            for s in seeds:
                agent = DynaQ(planning_steps=n, alpha=0.1, gamma=0.95, epsilon=0.1)
                lengths.append(agent.fit(mdp, episodes=episodes, seed=s, progress=False).lengths)
                bar.advance(1)
            series[str(n)] = series_of(lengths)
    return Figure(
        "8.2",
        "Dyna-Q on the Dyna maze: steps per episode",
        "episode",
        "steps per episode",
        list(range(1, episodes + 1)),
        series,
        runs,
        seeds,
        settings,
        "the book (Figure 8.2, 30 runs): n = 50 near the 14-step path by the third "
        "episode, n = 5 by about the fifth, n = 0 only after some 25 episodes",
    )


def cumulative_reward(lengths: ArrayLike, returns: ArrayLike, steps: int) -> list[float]:
    """The reward gathered by each step 1..steps of a run, from its episodes' lengths
    and returns (a maze pays on the episode's last step).

    Parameters
    ----------
    lengths : array_like of int
    returns : array_like of float
    steps : int

    Returns
    -------
    list of float

    Examples
    --------
    >>> cumulative_reward([2, 3], [1.0, 1.0], 6)
    [0.0, 1.0, 1.0, 1.0, 2.0, 2.0]
    """
    per_step = np.zeros(steps)
    ends = np.cumsum(np.asarray(lengths, dtype=np.int64)) - 1
    inside = ends < steps
    np.add.at(per_step, ends[inside], np.asarray(returns, dtype=float)[inside])
    return np.cumsum(per_step).tolist()


def _changing(
    name: str,
    maze: str,
    steps: int,
    planning: int,
    kappa: float,
    runs: int,
    seed: int,
    progress: bool | None,
) -> Figure:
    """Figures 8.4 and 8.5: Dyna-Q and Dyna-Q+ on a maze whose wall moves."""
    seeds = run_seeds(runs, seed)
    settings = {"alpha": 1.0, "gamma": 0.95, "epsilon": 0.1, "planning_steps": planning,
                "kappa": kappa, "model": "last", "steps": steps,
                "change_at": MAZES[maze][2]}  # fmt: skip
    makers: dict[str, Callable[[], DynaAgent]] = {
        "Dyna-Q": lambda: DynaQ(planning_steps=planning, alpha=1.0, gamma=0.95, model="last"),
        "Dyna-Q+": lambda: DynaQPlus(
            planning_steps=planning, kappa=kappa, alpha=1.0, gamma=0.95, model="last"
        ),
    }
    series = {}
    with TrialBar(2 * runs, progress, f"Figure {name}") as bar:
        for label, make in makers.items():
            curves = []
            for s in seeds:
                env = f"qlearn/{maze.capitalize()}Maze-v0"
                r = make().fit(env, steps=steps, seed=s, progress=False)
                curves.append(cumulative_reward(r.lengths, r.returns, steps))
                bar.advance(1)
            series[label] = series_of(curves)
    book = {
        "8.4": "the book (Figure 8.4): both level off after the wall moves at step 1,000; "
        "Dyna-Q+ finds the new way sooner and ends above Dyna-Q",
        "8.5": "the book (Figure 8.5): after step 3,000 Dyna-Q+ finds the shortcut and "
        "gathers reward faster; Dyna-Q never finds it",
    }[name]
    return Figure(
        name,
        f"Dyna-Q and Dyna-Q+ on the {maze} maze: cumulative reward",
        "time step",
        "cumulative reward",
        list(range(1, steps + 1)),
        series,
        runs,
        seeds,
        settings,
        book,
    )


def figure_8_4(*, runs: int = 20, seed: int = 0, progress: bool | None = None) -> Figure:
    """Figure 8.4: the blocking maze, Dyna-Q against Dyna-Q+ (the companion code's 20
    runs), cumulative reward over 3,000 steps.

    Parameters
    ----------
    runs : int, default 20
    seed : int, default 0
    progress : bool or None

    Returns
    -------
    Figure

    Examples
    --------
    >>> fig = figure_8_4(runs=2)
    >>> len(fig.x), sorted(fig.series)
    (3000, ['Dyna-Q', 'Dyna-Q+'])
    """
    return _changing("8.4", "blocking", 3_000, 10, 1e-4, runs, seed, progress)


def figure_8_5(*, runs: int = 20, seed: int = 0, progress: bool | None = None) -> Figure:
    """Figure 8.5: the shortcut maze, Dyna-Q against Dyna-Q+, cumulative reward over
    6,000 steps.

    Parameters
    ----------
    runs : int, default 20
    seed : int, default 0
    progress : bool or None

    Returns
    -------
    Figure

    Examples
    --------
    >>> figure_8_5(runs=1).settings["planning_steps"]
    50
    """
    return _changing("8.5", "shortcut", 6_000, 50, 1e-3, runs, seed, progress)


def greedy_path_length(mdp: FiniteMDP, policy: Any, limit: int) -> int | None:
    """The steps the deterministic greedy ``policy`` takes from the start of the
    deterministic ``mdp`` to an ending, or None past ``limit`` steps.

    Parameters
    ----------
    mdp : FiniteMDP
    policy : array_like of int
    limit : int

    Returns
    -------
    int or None

    Examples
    --------
    >>> import qlearn
    >>> maze = maze_mdp()
    >>> greedy_path_length(maze, qlearn.value_iteration(maze, 0.95).policy, 100)
    14
    """
    s = int(np.argmax(mdp.initial))
    for t in range(1, limit + 1):
        a = int(policy[s])
        if mdp.terminated[s, a, 0]:
            return t
        s = int(mdp.next_state[s, a, 0])
    return None


def example_8_4(
    *,
    runs: int = 10,
    seed: int = 0,
    scales: Sequence[int] = (1, 2, 3, 4, 5),
    progress: bool | None = None,
) -> Figure:
    """Example 8.4: the updates until the greedy policy is (nearly) optimal on the Dyna
    maze at ``scales`` times the resolution, prioritized sweeping against Dyna-Q.

    Parameters
    ----------
    runs : int, default 10
        Twice the companion code's 5 (the updates vary much from run to run).
    seed : int, default 0
    scales : sequence of int, default (1, 2, 3, 4, 5)
    progress : bool or None

    Returns
    -------
    Figure
        x: the mazes' floor cells (their states an agent can be in).

    Examples
    --------
    >>> fig = example_8_4(runs=1, scales=(1,))
    >>> fig.series["prioritized sweeping"].mean[0] < fig.series["Dyna-Q"].mean[0]
    True
    """
    seeds = run_seeds(runs, seed)
    mazes = [maze_mdp(DYNA_MAZE, scale=k) for k in scales]
    makers: dict[str, Callable[[], DynaAgent]] = {
        "prioritized sweeping": lambda: PrioritizedSweeping(
            planning_steps=5, alpha=0.5, gamma=0.95, theta=1e-4
        ),
        "Dyna-Q": lambda: DynaQ(planning_steps=5, alpha=0.5, gamma=0.95),
    }
    series = _updates_by_size(makers, mazes, scales, seeds, progress)
    floor = [sum(len(r) - r.count("#") for r in scaled(DYNA_MAZE, k)) for k in scales]
    return Figure(
        "example-8.4",
        "Updates until the greedy policy is optimal, by maze size",
        "states (floor cells)",
        "updates until optimal",
        floor,
        series,
        runs,
        seeds,
        {
            "planning_steps": 5,
            "alpha": 0.5,
            "gamma": 0.95,
            "epsilon": 0.1,
            "theta": 1e-4,
            "scales": list(scales),
            "optimal": "greedy path within 1.2 x the shortest",
        },  # fmt: skip
        "the book (Example 8.4's figure): prioritized sweeping below Dyna-Q at every "
        "size, on a log scale",
        log_y=True,
    )


def _updates_by_size(
    makers: dict[str, Callable[[], DynaAgent]],
    mazes: list[FiniteMDP],
    scales: Sequence[int],
    seeds: list[int],
    progress: bool | None,
) -> dict[str, Series]:
    """Example 8.4's series: for each agent, each seed's updates on each maze."""
    series = {}
    with TrialBar(len(makers) * len(seeds) * len(mazes), progress, "Example 8.4") as bar:
        for label, make in makers.items():
            rows = []
            for s in seeds:
                row = []
                for m, k in zip(mazes, scales, strict=True):
                    row.append(_updates_until_optimal(make(), m, 14 * k, s))
                    bar.advance(1)
                rows.append(row)
            series[label] = series_of(rows)
    return series


def _updates_until_optimal(agent: DynaAgent, mdp: FiniteMDP, shortest: int, seed: int) -> int:
    """Episodes one at a time until the greedy path is within 1.2 x ``shortest``; the
    updates made by then (at most 10,000 episodes)."""
    run = TrainingRun(agent, mdp, seed=seed)
    limit = int(1.2 * shortest)
    for _ in range(10_000):
        run.run(1)
        if greedy_path_length(mdp, agent.policy(), limit) is not None:
            return agent.updates
    raise UserError(f"{type(agent).__name__} found no near-optimal path in 10,000 episodes")


FIGURES: dict[str, Callable[..., Figure]] = {
    "8.2": figure_8_2,
    "8.4": figure_8_4,
    "8.5": figure_8_5,
    "example-8.4": example_8_4,
}
