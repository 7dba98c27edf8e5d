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
    plt = _pyplot()
    returns = np.asarray(result.returns, dtype=float)
    x = np.asarray(getattr(result, "end_steps", np.arange(1, len(returns) + 1)), dtype=float)
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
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
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
