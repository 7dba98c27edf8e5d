"""Plots people would rather look at than read (matplotlib, the ``plot`` extra)."""

from __future__ import annotations

import io
import os
from typing import Any

import numpy as np

from qlearn.errors import UserError
from qlearn.io import atomic_write_bytes


def _pyplot() -> Any:
    """matplotlib's pyplot on the file-only Agg backend; the one place it is imported."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UserError("plots need matplotlib: pip install 'qlearn[plot]'") from None
    return plt


def learning_curve(result: Any, path: str | os.PathLike[str], *, title: str = "") -> None:
    """Episode return against environment step, with a moving average, as a PNG.

    ``result`` is a DQNResult (``end_steps``, ``returns``) or a TrainResult
    (``returns``, plotted against the episode).
    """
    returns = np.asarray(result.returns, dtype=float)
    x = np.asarray(getattr(result, "end_steps", np.arange(1, len(returns) + 1)), dtype=float)
    fig, ax = figure(figsize=(8, 4.5), dpi=100)
    ax.plot(x, returns, lw=0.8, alpha=0.45, label="episode return")
    if len(returns) >= 2:
        w = max(1, min(20, len(returns) // 5))
        smooth = np.convolve(returns, np.ones(w) / w, mode="valid")
        ax.plot(x[w - 1 :], smooth, lw=2, label=f"mean of the last {w}")
    ax.set_xlabel("environment step" if hasattr(result, "end_steps") else "episode")
    ax.set_ylabel("return")
    ax.set_title(title or "learning curve")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    save_figure(fig, path)


def band(ax: Any, x: Any, runs: Any, *, label: str, z: float = 1.96) -> None:
    """The mean of ``runs`` (runs x points) as a line, with a band of z standard errors
    (95% for z = 1.96) over the runs."""
    runs = np.asarray(runs, dtype=float)
    mean = runs.mean(axis=0)
    se = runs.std(axis=0, ddof=1) / np.sqrt(len(runs)) if len(runs) > 1 else 0 * mean
    (line,) = ax.plot(x, mean, lw=1.6, label=label)
    ax.fill_between(x, mean - z * se, mean + z * se, color=line.get_color(), alpha=0.2, lw=0)


def figure(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """``pyplot.subplots`` on the file-only backend (matplotlib imported here, lazily)."""
    return _pyplot().subplots(*args, **kwargs)


def save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` to ``path`` as a PNG, atomically, and close it."""
    plt = _pyplot()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})  # no version: stable bytes
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
