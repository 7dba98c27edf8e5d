"""A sweep's pictures: a heatmap of a metric over two settings, and each setting's
learning curve (the mean over seeds with a 95% band)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from qlearn.errors import UserError
from qlearn.plots import band, figure, save_figure


def heatmap(
    summary: list[dict[str, Any]], x: str, y: str, metric: str, path: str | os.PathLike[str]
) -> np.ndarray:
    """``metric``'s mean over seeds for every (x, y) of the grid, as a PNG with the
    values written in; returns the table (rows: y, columns: x)."""
    xs = sorted({s[x] for s in summary})
    ys = sorted({s[y] for s in summary})
    table = np.full((len(ys), len(xs)), np.nan)
    for s in summary:
        if s[metric] is not None:
            table[ys.index(s[y]), xs.index(s[x])] = s[metric]
    if np.isnan(table).all():
        raise UserError(f"the sweep has no {metric} to draw")
    fig, ax = figure(figsize=(1.2 * len(xs) + 3, 0.8 * len(ys) + 2.5), dpi=100)
    image = ax.imshow(table, cmap="viridis", origin="lower", aspect="auto")
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
    for i in range(len(ys)):
        for j in range(len(xs)):
            if np.isfinite(table[i, j]):
                ax.text(
                    j, i, f"{table[i, j]:.3g}", ha="center", va="center", color="white", fontsize=8
                )
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{metric}, mean over seeds")
    fig.colorbar(image, ax=ax)
    save_figure(fig, path)
    return table


def curves(result: Any, path: str | os.PathLike[str]) -> int:
    """Each setting's learning curve over its seeds (mean and 95% band), a PNG;
    returns how many settings are drawn."""
    names = result.spec.varied
    groups: dict[tuple[Any, ...], list[list[float]]] = {}
    for r in result.rows:
        c = result.curves.get(r["key"])
        if c:
            groups.setdefault(tuple(r[k] for k in names), []).append(c)
    fig, ax = figure(figsize=(8, 4.8), dpi=100)
    for values, members in sorted(groups.items(), key=lambda kv: str(kv[0])):
        n = min(len(c) for c in members)
        runs = np.array([c[:n] for c in members])
        label = ", ".join(f"{k}={v}" for k, v in zip(names, values, strict=True)) or "all"
        band(ax, np.linspace(0, 1, n) * result.spec.budget, runs, label=label)
    ax.set_xlabel("episode" if not result.spec.is_dqn else "episode end (share of the steps)")
    ax.set_ylabel("training return")
    ax.set_title("learning curves: the mean over seeds, 95% band")
    ax.grid(alpha=0.3)
    if len(groups) <= 12:
        ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, path)
    return len(groups)
