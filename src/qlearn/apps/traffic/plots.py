"""Pictures of the intersection: the optimal policy as a map over the two queues, and
the queues over an hour under the optimum and under fixed time."""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.traffic.model import PHASES, Intersection
from qlearn.apps.traffic.report import TrafficReport
from qlearn.mdp import FiniteMDP
from qlearn.plots import figure, save_figure
from qlearn.scores import categorical


def simulate_queues(
    x: Intersection, mdp: FiniteMDP, policy: NDArray[np.int64], *, steps: int = 720, seed: int = 0
) -> NDArray[np.int64]:
    """(steps + 1, 2): both queues at each decision of one run from empty queues
    (north-south green), the outcomes drawn from ``seed``.

    Examples
    --------
    >>> from qlearn.apps.traffic.baselines import fixed_time
    >>> x = Intersection(queue_cap=5)
    >>> simulate_queues(x, x.mdp(), fixed_time(x), steps=3).shape
    (4, 2)
    """
    rng = np.random.default_rng(seed)
    s = x.state(0, 0, 0, 1)
    cdf = np.cumsum(mdp.prob, axis=2)
    out = np.empty((steps + 1, 2), np.int64)
    out[0] = x.states[s, :2]
    for t in range(steps):
        a = int(policy[s])
        k = categorical(cdf[s, a], rng.random())
        s = int(mdp.next_state[s, a, k])
        out[t + 1] = x.states[s, :2]
    return out


def policy_map(x: Intersection, policy: NDArray[np.int64], phase: int, elapsed: int) -> NDArray:
    """(queue_cap + 1, queue_cap + 1): the action at each (q_ns, q_ew) for one phase and
    time in it."""
    n = x.queue_cap + 1
    index = [x.state(q1, q2, phase, elapsed) for q1 in range(n) for q2 in range(n)]
    return np.asarray(policy)[index].reshape(n, n)


def traffic_figure(report: TrafficReport, path: str | os.PathLike[str], *, seed: int = 0) -> None:
    """The optimal policy per phase (at the minimum green, where a switch is first
    allowed) and an hour of queues under the optimum and under fixed time, as a PNG."""
    x = report.intersection
    mdp = x.mdp()
    fig, axes = figure(1, 3, figsize=(15, 4.6), dpi=100)
    e = x.min_intervals
    for phase, ax in enumerate(axes[:2]):
        m = policy_map(x, report.scores["optimal"].actions(), phase, e)
        ax.imshow(m, origin="lower", cmap="coolwarm", vmin=0, vmax=1, interpolation="nearest")
        ax.set_xlabel("east-west queue (vehicles)")
        ax.set_ylabel("north-south queue (vehicles)")
        ax.set_title(
            f"optimal: {PHASES[phase]} green for {e * x.step_seconds:g} s\nred: switch, blue: keep"
        )
    ax = axes[2]
    hours = np.arange(721) * x.step_seconds / 60.0
    for name, color in (("fixed_time", "tab:orange"), ("optimal", "tab:blue")):
        q = simulate_queues(x, mdp, report.scores[name].actions(), seed=seed)
        label = "fixed time" if name == "fixed_time" else "optimal"
        ax.plot(hours, q.sum(axis=1), lw=1.0, color=color, label=label)
    ax.set_xlabel("minute")
    ax.set_ylabel("vehicles queued (both approaches)")
    rates = ", ".join(f"{r:g}" for r in x.arrival_rates)
    ax.set_title(f"one hour, arrivals {rates} vehicles/s (seed {seed})")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    save_figure(fig, path)
