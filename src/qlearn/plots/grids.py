"""A tabular policy as pictures: greedy arrows over V on a grid world, the planned
policy beside the learned one with their disagreements marked, and the Q-table."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.envs.grids import Grid
from qlearn.plots import figure, pyplot, save_figure

ARROWS = {(0, -1): "\u2190", (1, 0): "\u2193", (0, 1): "\u2192", (-1, 0): "\u2191"}
MOVE_NAMES = {(0, -1): "left", (1, 0): "down", (0, 1): "right", (-1, 0): "up"}


def disagreements(
    grid: Grid, optimal: NDArray[np.bool_], policy: NDArray[np.int64]
) -> NDArray[np.bool_]:
    """(S,): the cells where the agent acts and ``policy`` takes an action that is not
    among the optimal ones (``PlanResult.optimal_actions()``).

    Examples
    --------
    >>> from qlearn.envs.grids import grid_of
    >>> g = grid_of("FrozenLake-v1")
    >>> ok = np.ones((16, 4), bool); ok[0, 0] = False
    >>> int(disagreements(g, ok, np.zeros(16, np.int64)).sum())
    1
    """
    S = len(policy)
    acted = np.array([grid.acted(s) for s in range(S)])
    return acted & ~optimal[np.arange(S), policy]


def _grid_panel(
    ax: Any,
    grid: Grid,
    V: NDArray[np.float64],
    policy: NDArray[np.int64],
    marked: NDArray[np.bool_],
    title: str,
) -> None:
    nrow, ncol = grid.shape
    acted = np.array([grid.acted(s) for s in range(nrow * ncol)])
    image = ax.imshow(np.where(acted, V, np.nan).reshape(nrow, ncol), cmap="viridis")
    small = 14 if ncol <= 8 else 9
    for s in range(nrow * ncol):
        r, c = divmod(s, ncol)
        if not acted[s]:
            ax.text(c, r, grid.letter(s), ha="center", va="center", color="0.35", weight="bold")
            continue
        arrow = ARROWS[grid.moves[int(policy[s])]]
        ax.text(c, r, arrow, ha="center", va="center", fontsize=small, color="white")
        if marked[s]:
            square = pyplot().Rectangle((c - 0.46, r - 0.46), 0.92, 0.92, fill=False, ec="red")
            square.set_linewidth(2.2)
            ax.add_patch(square)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="V")


def q_heatmap(ax: Any, Q: NDArray[np.float64], action_names: tuple[str, ...] | None) -> None:
    """The Q-table as an image: a row per state, a column per action."""
    shown = np.where(np.isfinite(Q), Q, np.nan)
    image = ax.imshow(shown, aspect="auto", cmap="magma", interpolation="nearest")
    names = action_names or tuple(str(a) for a in range(Q.shape[1]))
    ax.set_xticks(range(Q.shape[1]), names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("state")
    ax.set_title("learned Q(s, a)", fontsize=10)
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)


def grid_policy_figure(
    grid: Grid,
    plan: Any,
    learned_q: NDArray[np.float64],
    path: str | os.PathLike[str],
    *,
    action_names: tuple[str, ...] | None = None,
    title: str = "",
) -> int:
    """Three panels as a PNG: the planned policy's arrows over V* (``plan``, a
    PlanResult), the learned greedy policy's over max_a Q with the cells where it is
    not optimal framed in red, and the learned Q-table. Returns how many cells are
    framed.
    """
    learned = np.argmax(np.where(np.isfinite(learned_q), learned_q, -np.inf), axis=1)
    marked = disagreements(grid, plan.optimal_actions(), learned)
    nrow, ncol = grid.shape
    wide = ncol / max(nrow, 1) > 2
    fig, axes = figure(1, 3, figsize=(17, 4.2) if wide else (15, 4.8), dpi=100)
    _grid_panel(axes[0], grid, plan.V, plan.policy, np.zeros(len(learned), bool), "planned (V*)")
    _grid_panel(
        axes[1],
        grid,
        learned_q.max(axis=1),
        learned,
        marked,
        f"learned (max Q); not optimal: {int(marked.sum())} framed",
    )
    names = action_names or tuple(MOVE_NAMES[m] for m in grid.moves)
    q_heatmap(axes[2], learned_q, names)
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    return int(marked.sum())
