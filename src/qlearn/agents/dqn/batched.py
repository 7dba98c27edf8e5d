"""Many seeds of one DQN trained at once, as one batched computation (PureJaxRL's idea,
on a CPU): ``training.Training`` with N seeds on one vector env with a copy per seed
(``vector.vector_env``), each layer's weights stacked over the seeds (``QNetwork``),
one replay buffer per seed in one array (``ReplayBuffer``), and one ``Learner`` whose
step is every seed's step. What is a seed's own and what the batch shares is
``training``'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.dqn.network import QNetwork
from qlearn.agents.dqn.training import DQNResult, Training, progress_of, stacked_greedy
from qlearn.agents.dqn.vector import play_greedy, vector_env
from qlearn.errors import UserError, is_integer

MOST_SEEDS = 4_096


def seed_list(seeds: Any) -> tuple[int, ...]:
    """``seeds`` as a tuple of distinct non-negative integers, or a UserError naming
    the bad value.

    Parameters
    ----------
    seeds : iterable of int
        One seed a run.

    Returns
    -------
    tuple of int

    Raises
    ------
    UserError
        Empty, not integers, negative, a seed given twice, or more than
        ``MOST_SEEDS`` (4,096).

    Examples
    --------
    >>> seed_list(range(3))
    (0, 1, 2)
    >>> seed_list([4, 4])
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: seeds must be distinct: 4 is given twice
    """
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise UserError(f"seeds must be a list of integers such as range(20), got {seeds!r}")
    out = tuple(seeds)
    if not out:
        raise UserError("seeds is empty: give at least one seed, such as range(20)")
    if len(out) > MOST_SEEDS:
        raise UserError(
            f"{len(out):,} seeds in one batch: at most {MOST_SEEDS:,} (each seed is an env "
            "copy and a network stacked with the others' and set up one by one); train "
            "more seeds as several batches"
        )
    seen: set[int] = set()
    for s in out:
        if not is_integer(s) or s < 0:
            raise UserError(f"seeds must be non-negative integers, got {s!r}")
        if int(s) in seen:
            raise UserError(f"seeds must be distinct: {int(s)} is given twice")
        seen.add(int(s))
    return tuple(int(s) for s in out)


# The most seeds one batch trains: 4,096 small CartPole seeds set up in about 12 s and
# 200 MB here; 100,000 took minutes before the first step.


def evaluate_batch(
    agents: Sequence[Any], env_id: str, env_kwargs: dict[str, Any], *, episodes: int, seed: int
) -> NDArray[np.float64]:
    """Each trained agent's greedy returns on ``episodes`` episodes, all played at once
    on one vector env (its copies reset from seeds derived from ``seed``).

    Parameters
    ----------
    agents : sequence of DQN
        Trained, of one network shape.
    env_id : str
        A Gymnasium id with a vector version.
    env_kwargs : dict
        Its keyword arguments.
    episodes : int
        Episodes of each agent.
    seed : int
        Where the episodes' start states come from.

    Returns
    -------
    ndarray of float64, shape (len(agents), episodes)

    Examples
    --------
    >>> from qlearn.agents.dqn import DQN
    >>> agents, _ = DQN(hidden=(8,), learning_starts=100).fit_many(
    ...     "CartPole-v1", seeds=[0, 1], steps=200)
    >>> evaluate_batch(agents, "CartPole-v1", {}, episodes=3, seed=0).shape
    (2, 3)
    """
    n = len(agents)
    net = QNetwork.from_states(
        [a.online.state_of(0) for a in agents],
        one_hot=agents[0].spec["one_hot"],
        dueling=agents[0].config.dueling,
    ).cpu()  # a copy: acting in NumPy
    use_mask = agents[0].config.use_action_mask
    venv = vector_env(env_id, env_kwargs, n * episodes)
    seeds = [
        int(np.random.SeedSequence([seed, i, k]).generate_state(1)[0])
        for i in range(n)
        for k in range(episodes)
    ]
    cpu = torch.device("cpu")

    def act(x: NDArray[Any], mask: NDArray[np.bool_] | None) -> NDArray[np.int64]:
        return stacked_greedy(net, x, mask if use_mask else None, cpu)

    try:
        G, _ = play_greedy(venv, seeds, np.arange(n), n, act)
    finally:
        venv.close()
    return G


def fit_batch(
    agents: Sequence[Any],
    env_id: str,
    env_kwargs: dict[str, Any],
    seeds: Any,
    *,
    steps: int,
    progress: bool | None = None,
    threads: int | None = None,
    vectorization: str | None = None,
) -> list[DQNResult]:
    """Train ``agents`` (DQNs of one config), agent ``i`` on seed ``seeds[i]``, as one
    batch; each agent is left with its kept weights, as its ``fit`` leaves it.

    Parameters
    ----------
    agents : sequence of DQN
        One a seed, all of the same config.
    env_id : str
        A Gymnasium id with a vector version (``vector.vector_env``).
    env_kwargs : dict
        Its keyword arguments.
    seeds : sequence of int
        Distinct and non-negative.
    steps : int
        Environment steps of each seed at most.
    progress : bool or None
        A bar: None for a batch past 20,000 seed-steps.
    threads : int or None
        torch threads for the run, put back after (None: torch's own setting,
        every core unless OMP_NUM_THREADS says fewer).
    vectorization : str or None
        ``vector.vector_env``'s mode: None for Gymnasium's NumPy vector env where there
        is one; "sync" for separate copies, each reset from its seed's own stream, so
        that a seed's numbers are its own whatever batch it is in.

    Returns
    -------
    list of DQNResult
        In the seeds' order.

    Raises
    ------
    UserError
        Bad seeds, agents of different configs, an env without a vector version, or
        more memory than the machine has.

    Examples
    --------
    >>> from qlearn.agents.dqn import DQN
    >>> agents = [DQN(hidden=(16,), learning_starts=100) for _ in range(2)]
    >>> results = fit_batch(agents, "CartPole-v1", {}, [0, 1], steps=400, progress=False)
    >>> [r.steps for r in results], agents[1].act(np.zeros(4, np.float32)) in (0, 1)
    ([400, 400], True)
    """
    seeds = seed_list(seeds)
    if len(agents) != len(seeds):
        raise UserError(f"{len(agents)} agents but {len(seeds)} seeds")
    if any(a.config != agents[0].config for a in agents):
        raise UserError("a batch trains agents of one config: group them by config first")
    c = agents[0].config
    env = vector_env(env_id, env_kwargs, len(seeds), vectorization)
    threshold = gym.spec(env_id).reward_threshold if c.stop_at_threshold else None
    log = {"progress": progress_of(progress, steps, len(seeds)), "label": f"DQN x{len(seeds)}"}
    before = torch.get_num_threads()
    torch.set_num_threads(threads or torch.get_num_threads())
    run = None
    try:
        for agent in agents:
            agent.adopt(None, {}, env=(env_id, env_kwargs))
        run = Training(
            agents, env, seeds, steps=steps, threshold=threshold, log=log,
            eval_env=lambda k: vector_env(env_id, env_kwargs, k, vectorization),
        )  # fmt: skip
        return run.run()
    finally:
        if run is not None:
            run.close()
        env.close()
        torch.set_num_threads(before)
