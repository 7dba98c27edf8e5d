"""Plots people would rather look at than read (matplotlib, the ``plot`` extra).

This module is the one place matplotlib is imported (``pyplot()``), and holds what
every figure shares (``figure``, ``save_figure``, ``band``) and the learning curves;
grids.py draws policies on grid worlds and the Q-table, taxi.py Taxi's episodes.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError
from qlearn.io import atomic_write_bytes
from qlearn.scores import Z95


def pyplot() -> Any:
    """matplotlib's pyplot on the file-only Agg backend; the one place it is imported."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UserError("plots need matplotlib: pip install 'qlearn[plot]'") from None
    return plt


def learning_curve(
    result: Any, path: str | os.PathLike[str], *, title: str = "", steps: bool = False
) -> None:
    """Episode return against environment step, with a moving average, as a PNG
    (``steps``: each episode's steps instead, on a log scale: the book's curve for a
    task such as Mountain Car, where every step costs -1).

    ``result`` is a DQNResult (``end_steps``, ``returns``) or a TrainResult
    (``returns``, plotted against the episode).
    """
    returns = np.asarray(result.lengths if steps else result.returns, dtype=float)
    x = np.asarray(getattr(result, "end_steps", np.arange(1, len(returns) + 1)), dtype=float)
    fig, ax = figure(figsize=(8, 4.5), dpi=100)
    what = "steps per episode" if steps else "episode return"
    ax.plot(x, returns, lw=0.8, alpha=0.45, label=what)
    if len(returns) >= 2:
        w = max(1, min(20, len(returns) // 5))
        smooth = np.convolve(returns, np.ones(w) / w, mode="valid")
        ax.plot(x[w - 1 :], smooth, lw=2, label=f"mean of the last {w}")
    ax.set_xlabel("environment step" if hasattr(result, "end_steps") else "episode")
    ax.set_ylabel(what)
    if steps:
        ax.set_yscale("log")
    ax.set_title(title or "learning curve")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right" if steps else "lower right")
    save_figure(fig, path)


def moving_average(x: Any, window: int) -> NDArray[np.float64]:
    """Means of ``window`` consecutive values along the last axis ("valid" part only).

    Examples
    --------
    >>> moving_average([1.0, 2.0, 3.0, 4.0], 2).tolist()
    [1.5, 2.5, 3.5]
    """
    a = np.asarray(x, dtype=np.float64)
    c = np.cumsum(a, axis=-1)
    c = np.concatenate([np.zeros(a.shape[:-1] + (1,)), c], axis=-1)
    return (c[..., window:] - c[..., :-window]) / window


def learning_curves(
    results: Sequence[Any],
    path: str | os.PathLike[str],
    *,
    optimum: float | None = None,
    title: str = "",
    window: int | None = None,
) -> NDArray[np.float64]:
    """Many seeds' episode returns (TrainResults of equal length, from fit_many): the
    mean of their moving averages with a 95% band over seeds, and the optimum's
    expected return as a line, as a PNG. Returns the smoothed curves (seeds x points).
    """
    returns = np.stack([np.asarray(r.returns, dtype=np.float64) for r in results])
    n = returns.shape[1]
    w = window or max(1, min(1000, n // 50))
    smooth = moving_average(returns, w)
    fig, ax = figure(figsize=(8, 4.5), dpi=100)
    x = np.arange(w, n + 1)
    band(ax, x, smooth, label=f"mean of {len(results)} seeds (moving average of {w})")
    if optimum is not None:
        label = f"the optimal policy, exact ({optimum:.3g})"
        ax.axhline(optimum, color="black", ls="--", lw=1, label=label)
    ax.set_xlabel("episode")
    ax.set_ylabel("return of the training episodes (exploring)")
    ax.set_title(title or "learning curves")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    save_figure(fig, path)
    return smooth


def band(ax: Any, x: Any, runs: Any, *, label: str, z: float = Z95) -> None:
    """The mean of ``runs`` (runs x points) as a line, with a band of z standard errors
    (95% for the default z, ``scores.Z95``) over the runs."""
    runs = np.asarray(runs, dtype=float)
    mean = runs.mean(axis=0)
    se = runs.std(axis=0, ddof=1) / np.sqrt(len(runs)) if len(runs) > 1 else 0 * mean
    (line,) = ax.plot(x, mean, lw=1.6, label=label)
    ax.fill_between(x, mean - z * se, mean + z * se, color=line.get_color(), alpha=0.2, lw=0)


def figure(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """``pyplot.subplots`` on the file-only backend (matplotlib imported here, lazily)."""
    return pyplot().subplots(*args, **kwargs)


def save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` to ``path`` as a PNG, atomically, and close it."""
    plt = pyplot()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})  # no version: stable bytes
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
