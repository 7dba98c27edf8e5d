"""Taxi as pictures: a greedy episode as a strip of frames, drawn from the state alone
(Gymnasium's own encoding and map)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from gymnasium.envs.toy_text.taxi import MAP
from numpy.typing import NDArray

from qlearn.mdp import FiniteMDP
from qlearn.plots import figure, pyplot, save_figure

LOCATIONS = ((0, 0), (0, 4), (4, 0), (4, 3))  # R, G, Y, B: Gymnasium's Taxi
LETTERS = "RGYB"
ACTIONS = ("south", "north", "east", "west", "pickup", "dropoff")


def decode(s: int) -> tuple[int, int, int, int]:
    """Taxi's state number as (taxi row, taxi column, passenger, destination), as
    Gymnasium encodes it; passenger 4 is in the taxi.

    Examples
    --------
    >>> decode(328)   # Gymnasium's own example: row 3, column 1, at Y, to R
    (3, 1, 2, 0)
    """
    s, destination = divmod(int(s), 4)
    s, passenger = divmod(s, 5)
    row, col = divmod(s, 5)
    return row, col, passenger, destination


def greedy_episode(
    mdp: FiniteMDP, policy: NDArray[np.int64], *, seed: int = 0, limit: int = 200
) -> list[tuple[int, int | None]]:
    """(state, action taken there) along one episode of ``policy`` from a start drawn
    with ``seed``; the last state has no action.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("taxi")
    >>> steps = greedy_episode(mdp, qlearn.value_iteration(mdp, 0.6).policy, seed=1)
    >>> steps[-1][1] is None, steps[-2][1] == 5          # ends with a dropoff
    (True, True)
    """
    rng = np.random.default_rng(seed)
    s = int(rng.choice(mdp.n_states, p=mdp.initial))
    out: list[tuple[int, int | None]] = []
    for _ in range(limit):
        a = int(policy[s])
        out.append((s, a))
        k = int(rng.choice(mdp.n_outcomes, p=mdp.prob[s, a]))
        s_next = int(mdp.next_state[s, a, k])
        if mdp.terminated[s, a, k]:
            out.append((s_next, None))
            break
        s = s_next
    return out


def _frame(ax: Any, s: int, action: int | None, t: int) -> None:
    plt = pyplot()
    row, col, passenger, destination = decode(s)
    ax.set_xlim(-0.5, 4.5)
    ax.set_ylim(4.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for i, (r, c) in enumerate(LOCATIONS):
        ax.text(c, r, LETTERS[i], ha="center", va="center", fontsize=9, color="0.5")
    dr, dc = LOCATIONS[destination]
    ax.add_patch(plt.Rectangle((dc - 0.45, dr - 0.45), 0.9, 0.9, fill=False, ec="tab:red", lw=2))
    for r in range(5):  # walls: the map's "|" between two cells
        for c in range(4):
            if MAP[r + 1][2 * c + 2] == "|":
                ax.plot([c + 0.5, c + 0.5], [r - 0.5, r + 0.5], color="black", lw=2.5)
    loaded = passenger == 4
    colour = "tab:green" if loaded else "gold"
    ax.add_patch(plt.Rectangle((col - 0.35, row - 0.35), 0.7, 0.7, color=colour, alpha=0.9))
    if not loaded:
        pr, pc = LOCATIONS[passenger]
        ax.plot(pc, pr, "o", color="tab:blue", ms=7)
    label = "" if action is None else ACTIONS[action]
    ax.set_title(f"{t}: {label}" if label else f"{t}: done", fontsize=8)


def taxi_strip(
    mdp: FiniteMDP,
    policy: NDArray[np.int64],
    path: str | os.PathLike[str],
    *,
    seed: int = 0,
    title: str = "",
    per_row: int = 8,
) -> int:
    """One episode of ``policy`` as a strip of frames, a PNG: the taxi (yellow, green
    with the passenger aboard), the passenger (blue), the destination (red frame), the
    walls; each frame titled with the action taken. Returns the episode's steps.
    """
    steps = greedy_episode(mdp, policy, seed=seed)
    shown = steps[:48]  # a long (random) episode: its first frames
    rows = (len(shown) + per_row - 1) // per_row
    fig, axes = figure(rows, per_row, figsize=(per_row * 1.6, rows * 1.9), dpi=100, squeeze=False)
    for i, ax in enumerate(axes.ravel()):
        if i < len(shown):
            _frame(ax, *shown[i], i)
        else:
            ax.axis("off")
    fig.suptitle(title or f"Taxi: one episode, {len(steps) - 1} steps (seed {seed})")
    save_figure(fig, path)
    return len(steps) - 1
