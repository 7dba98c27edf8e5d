"""The factory as a picture: the locations, the corridors, Q on each corridor both ways,
and the route drawn over them."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.factory.layout import LOCATIONS
from qlearn.apps.factory.report import RouteResult
from qlearn.plots import figure, save_figure


def positions(locations: tuple[str, ...]) -> NDArray[np.float64]:
    """(n, 2): where each location is drawn. The seminar's nine in a 3 x 3 block, row
    by row (L1 top left); any other layout on a circle.

    Examples
    --------
    >>> positions(LOCATIONS)[4].tolist(), positions(("A", "B")).shape
    ([1.0, -1.0], (2, 2))
    """
    n = len(locations)
    if tuple(locations) == LOCATIONS:
        return np.array([[i % 3, -(i // 3)] for i in range(9)], dtype=np.float64)
    angle = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


def route_figure(result: RouteResult, path: str | os.PathLike[str]) -> None:
    """The layout with every corridor, Q(from, to) written near each end, the route's
    moves as red arrows and staying at the goal as Q written under it; a PNG."""
    names, q = result.locations, result.q
    moves = result.moves if result.moves is not None else q != 0
    xy = positions(names)
    fig, ax = figure(figsize=(7.5, 7), dpi=100)
    _corridors(ax, xy, moves, q)
    index = {name: k for k, name in enumerate(names)}
    steps = [index[x] for x in result.route]
    _route(ax, xy, steps, q)
    for k, name in enumerate(names):
        on = k in steps
        ax.scatter(*xy[k], s=900, color="tab:red" if on else "tab:blue", zorder=6)
        ax.text(*xy[k], name, ha="center", va="center", color="white", weight="bold", zorder=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.margins(0.15)
    ax.set_title("route " + " -> ".join(result.route) + "\nQ(from, to) written near 'from'")
    save_figure(fig, path)


def _corridors(ax: Any, xy: NDArray[np.float64], moves: Any, q: NDArray[np.float64]) -> None:
    """Each corridor as a grey band, Q(from, to) written a third of the way from 'from'."""
    n = len(xy)
    for i in range(n):
        for j in range(i + 1, n):
            if not (moves[i, j] or moves[j, i]):
                continue
            ax.plot(*xy[[i, j]].T, color="0.75", lw=6, zorder=1, solid_capstyle="round")
            for a, b in ((i, j), (j, i)):
                if moves[a, b]:
                    x, y = xy[a] + (xy[b] - xy[a]) * 0.3
                    box = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "0.8"}
                    ax.text(
                        x, y, f"{q[a, b]:.0f}", fontsize=8, ha="center", va="center",
                        bbox=box, zorder=5,
                    )  # fmt: skip


def _route(ax: Any, xy: NDArray[np.float64], steps: list[int], q: NDArray[np.float64]) -> None:
    """The route's moves as red arrows, and Q of staying at its end written under it."""
    arrow = {"arrowstyle": "-|>", "color": "tab:red", "lw": 2.5, "shrinkA": 16, "shrinkB": 16}
    for a, b in zip(steps, steps[1:], strict=False):
        if a != b:
            ax.annotate("", xy=xy[b], xytext=xy[a], zorder=4, arrowprops=arrow)
    end = steps[-1]
    ax.text(
        xy[end, 0],
        xy[end, 1] - 0.22,
        f"stay: {q[end, end]:.0f}",
        ha="center",
        va="top",
        fontsize=8,
        color="tab:red",
    )
