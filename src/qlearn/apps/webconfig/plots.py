"""Web configuration pictures: Q-learning's exact long-run reward as it learns, against
the optimum and the baselines; and the settings the optimum keeps at each load."""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.webconfig.report import WebConfigReport
from qlearn.longrun import stationary_distribution
from qlearn.plots import figure, save_figure


def settings_by_load(report: WebConfigReport) -> NDArray[np.float64]:
    """(loads, settings): under the optimal policy, the long-run share of periods in
    each setting (workers x keep-alive, row by row) given the load."""
    p = report.problem
    policy = report.controllers["optimal"].policy
    assert policy is not None
    mu = stationary_distribution(p.mdp(), policy).reshape(len(p.load_levels), p.n_settings)
    return mu / mu.sum(axis=1, keepdims=True)


def webconfig_figure(report: WebConfigReport, path: str | os.PathLike[str]) -> None:
    """Two panels as a PNG: the learning curve (exact long-run reward of Q-learning's
    greedy policy after each stretch of decisions) and the optimum's settings per load."""
    p = report.problem
    fig, (left, right) = figure(1, 2, figsize=(13, 4.8), dpi=100)
    c = report.controllers
    left.plot(report.curve[:, 0], report.curve[:, 1], lw=1.5, label="Q-learning (greedy, exact)")
    for name, style in (("optimal", "-"), ("best_static", "--")):
        left.axhline(c[name].value, color="black", ls=style, lw=1, label=name.replace("_", " "))
    hill = c["hill_climbing"].value
    low = max(min(hill, float(report.curve[:, 1].min()), c["best_static"].value), -0.5) - 0.02
    shown = "" if hill >= low else f" ({hill:.2f}, below the scale)"
    left.axhline(max(hill, low), color="tab:red", ls=":", lw=1.5, label="hill climbing" + shown)
    left.set_ylim(low, c["optimal"].value + 0.03)
    left.set_xlabel("decisions")
    left.set_ylabel("long-run reward per period (SLA - response time)")
    left.set_title("web configuration: learning online")
    left.grid(alpha=0.3)
    left.legend(loc="lower right")
    share = settings_by_load(report)
    image = right.imshow(share, aspect="auto", cmap="Blues", vmin=0, vmax=1)
    right.set_yticks(range(len(p.load_levels)), [f"{x:g} req/s" for x in p.load_levels])
    labels = [f"{w}w/{k:g}s" for w in p.workers for k in p.keep_alive]
    right.set_xticks(range(len(labels)), labels, rotation=60, ha="right")
    right.set_xlabel("setting (workers / keep-alive)")
    right.set_title("the optimum's settings at each load (share of periods)")
    fig.colorbar(image, ax=right)
    save_figure(fig, path)
