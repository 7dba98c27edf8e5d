"""``qlearn.fit_many``: many independent runs at once, of tables or of networks.

Tabular agents train on threads, one kernel each (``tabular.fit_many``); DQN agents
train as batches, one per config, each a single batched computation
(``dqn.fit_batch``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from qlearn.agents import dqn as dqn_extra
from qlearn.agents import tabular
from qlearn.errors import UserError, positive_int, shown


def fit_many(
    agents: Sequence[Any],
    env: Any,
    *,
    seeds: Sequence[int],
    episodes: int | None = None,
    steps: int | None = None,
    workers: int | None = None,
    progress: bool | None = None,
) -> list[Any]:
    """Fit many independent runs (seeds, hyperparameter points), agent ``i`` with
    seed ``seeds[i]``, each ending as its own ``fit`` would leave it.

    Tabular agents take ``episodes`` and run on ``workers`` threads (the kernels
    release the GIL) and end exactly as ``agent.fit`` would. DQN agents take
    ``steps`` and train as one batch per config (stacked networks, a vector env, a
    buffer per seed: ``DQN.fit_many``), each seed the same learner as alone in
    distribution.

    Parameters
    ----------
    agents : sequence of TabularAgent or of DQN
        One agent a run, all tabular or all DQN.
    env : FiniteMDP, gymnasium.Env or str
        A model (tabular), or a Gymnasium id or env made from one (DQN).
    seeds : sequence of int
        One seed a run.
    episodes : int, optional
        Each tabular run's episodes.
    steps : int, optional
        Each DQN run's environment steps at most.
    workers : int, optional
        Threads for tabular runs (default: every core).
    progress : bool or None
        DQN: a bar per batch (None: past 20,000 seed-steps).

    Returns
    -------
    list of TrainResult or of DQNResult
        In the agents' order.

    Raises
    ------
    UserError
        Mixed kinds, the wrong budget for the kind, or what ``tabular.fit_many``
        and ``DQN.fit_many`` refuse.

    Examples
    --------
    >>> from qlearn.agents.tabular import QLearning
    >>> results = fit_many([QLearning(), QLearning()], "taxi", episodes=500, seeds=[0, 1])
    >>> len(results)
    2
    >>> nets = [dqn_extra.DQN(hidden=(16,), learning_starts=100) for _ in range(2)]
    >>> [r.steps for r in fit_many(nets, "CartPole-v1", steps=300, seeds=[0, 1])]
    [300, 300]
    """
    agents = _distinct_agents(agents)
    if workers is not None:
        workers = positive_int("workers", workers)
    kinds = {"dqn" if getattr(a, "algorithm", None) == "dqn" else "table" for a in agents}
    if len(kinds) > 1:
        raise UserError("fit_many trains tabular agents or DQN agents, not both at once")
    if kinds != {"dqn"}:
        if steps is not None:
            raise UserError("tabular agents train for episodes: give episodes, not steps")
        if episodes is None:
            raise UserError("tabular agents need episodes (each run's episodes)")
        return tabular.fit_many(agents, env, episodes=episodes, seeds=seeds, workers=workers)
    if episodes is not None or steps is None:
        raise UserError("DQN agents train for steps: give steps (each run's at most)")
    return _fit_dqn_batches(agents, env, seeds, steps, progress)


def _distinct_agents(agents: Any) -> list[Any]:
    """``agents`` as a list of distinct agent objects, else a UserError: one object
    twice would be trained by two runs at once, each overwriting the other's table."""
    if isinstance(agents, (str, bytes)) or not isinstance(agents, Sequence):
        raise UserError(f"agents must be a list of agents, got {shown(agents)}")
    listed = list(agents)
    strays = [a for a in listed if not callable(getattr(a, "fit", None))]
    if strays:
        raise UserError(f"agents must be qlearn agents, got {shown(strays[0])}")
    if len({id(a) for a in listed}) != len(listed):
        raise UserError("one agent object is given twice: make one agent for each run")
    return listed


def _fit_dqn_batches(
    agents: Sequence[Any], env: Any, seeds: Sequence[int], steps: int, progress: bool | None
) -> list[Any]:
    """DQN agents as one batch per config; the results in the agents' order."""
    if len(agents) != len(seeds):
        raise UserError(f"{len(agents)} agents but {len(seeds)} seeds")
    env_id, env_kwargs = dqn_extra.vector_source(env)
    groups: dict[Any, list[int]] = {}
    for i, agent in enumerate(agents):
        groups.setdefault(agent.config, []).append(i)
    results: list[Any] = [None] * len(agents)
    for members in groups.values():
        done = dqn_extra.fit_batch(
            [agents[i] for i in members], env_id, env_kwargs, [seeds[i] for i in members],
            steps=steps, progress=progress,
        )  # fmt: skip
        for i, result in zip(members, done, strict=True):
            results[i] = result
    return results
