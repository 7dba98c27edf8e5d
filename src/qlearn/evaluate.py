"""Run a policy and report; and the certificate: how far from the exact optimum it is.

``evaluate`` takes anything that satisfies the agent contract (``qlearn.Agent``),
a bare policy array, or ``"random"``. On a model (a FiniteMDP, or an env with a
``P`` table) episodes run in a kernel and the report carries the certificate; on
a live env they run through ``env.step``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from qlearn.envs.adapters import as_problem, spaces_of
from qlearn.envs.registry import recommended_gamma
from qlearn.errors import UserError, affordable, positive_int, unit_interval
from qlearn.kernels.codes import Ending
from qlearn.kernels.model import EpisodeLog, episode_log
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.rollout import rollout
from qlearn.mdp import FiniteMDP, steps_to
from qlearn.planning import PlanResult, evaluate_policy, value_iteration
from qlearn.protocol import Agent, TableAgent
from qlearn.seeding import streams, uniform_pick

PENALTY_THRESHOLD = -10.0  # Taxi's illegal pick-up or drop-off pays -10


@dataclass(frozen=True)
class Optimality:
    """The learned greedy policy beside value iteration's, both evaluated exactly.

    ``gap`` is the optimal expected return minus the policy's (undiscounted when
    episodes end or are time-limited, else discounted with ``gamma``);
    ``agreement`` is the share of reachable non-terminal states where the
    policy's action is optimal (ties count as optimal).

    Attributes
    ----------
    gamma : float
        The discount the values are compared with.
    policy_return, optimal_return : float
        The expected returns from the start, exactly.
    gap : float
        optimal_return - policy_return.
    policy_mean_steps, optimal_mean_steps : float
        Expected episode lengths.
    agreement : float
        The share of states checked where the policy's action is optimal.
    states_checked : int
        The reachable non-terminal states.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
    >>> cert = optimality(mdp, qlearn.value_iteration(mdp, 0.9).policy, gamma=0.9)
    >>> cert.gap, cert.states_checked
    (0.0, 11)
    """

    gamma: float
    policy_return: float
    optimal_return: float
    gap: float
    policy_mean_steps: float
    optimal_mean_steps: float
    agreement: float
    states_checked: int

    def to_dict(self) -> dict[str, Any]:
        """The certificate as JSON.

        Returns
        -------
        dict

        Examples
        --------
        >>> import qlearn
        >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
        >>> sorted(optimality(mdp, [0] * 16, gamma=0.9).to_dict())[:3]
        ['agreement', 'gamma', 'gap']
        """
        return asdict(self)


@dataclass(frozen=True)
class EvalReport:
    """Sampled performance over ``episodes`` episodes (and, given a model, the certificate).

    Attributes
    ----------
    episodes : int
    mean_return, std_return, mean_steps, mean_penalties : float
        Over the episodes played.
    success_rate : float or None
        Episodes that ended on the best terminal reward (None on a live env).
    truncation_rate : float
        Episodes cut by the time limit.
    optimality : Optimality or None
        The certificate, on a model.
    model_optimality : Optimality or None
        A Dyna agent's: the certificate of its learned model's optimal policy on the
        true model (in ``to_dict`` only where there is one).
    returns : ndarray, optional
        Every episode's return.

    Examples
    --------
    >>> report = evaluate("random", "FrozenLake-v1", episodes=20, seed=0)
    >>> report.episodes, 0.0 <= report.success_rate <= 1.0
    (20, True)
    """

    episodes: int
    mean_return: float
    std_return: float
    mean_steps: float
    mean_penalties: float
    success_rate: float | None  # None where the env has no notion of success (a live env)
    truncation_rate: float
    optimality: Optimality | None = None
    model_optimality: Optimality | None = None
    # Every episode's return, for those who want more than the mean (not in to_dict).
    returns: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON (without the per-episode returns).

        Returns
        -------
        dict

        Examples
        --------
        >>> evaluate("random", "FrozenLake-v1", episodes=5).to_dict()["episodes"]
        5
        """
        d = asdict(self)
        d.pop("returns")
        d["optimality"] = self.optimality.to_dict() if self.optimality else None
        if self.model_optimality is None:
            d.pop("model_optimality")
        return d


def _check_policy_shape(pi: NDArray[np.int64], mdp: FiniteMDP) -> NDArray[np.int64]:
    if pi.shape != (mdp.n_states,):
        raise UserError(
            f"the policy has shape {pi.shape}: it needs one action per state, and the MDP "
            f"has {mdp.n_states}"
        )
    return pi


def _gamma_of(who: Any, mdp: FiniteMDP, gamma: float | None) -> float:
    """The discount to certify with: the one given, the agent's, or the problem's own."""
    if gamma is not None:
        return unit_interval("gamma", gamma)
    if isinstance(who, Agent):
        return float(who.config.gamma)
    known = recommended_gamma(mdp.env_id)
    if known is None:
        raise UserError(
            f"a bare policy has no discount and {mdp.env_id or 'this MDP'} recommends none: "
            "give gamma=..."
        )
    return known


def evaluate(
    agent_or_policy: Any,
    env: Any,
    *,
    episodes: int = 100,
    seed: int | None = 0,
    epsilon: float = 0.0,
    penalty_threshold: float = PENALTY_THRESHOLD,
    time_limit: bool = True,
    certify: bool = True,
    gamma: float | None = None,
) -> EvalReport:
    """Play ``episodes`` episodes and report mean and std of return, mean steps,
    mean penalties (rewards at or below ``penalty_threshold``), success rate
    (episodes that end on the best terminal reward) and truncation rate.

    ``agent_or_policy`` is an Agent, an array of actions (one per state), or
    ``"random"``. On a model (FiniteMDP or env with P), ``certify`` adds the exact
    optimality certificate, with ``gamma`` (default: the agent's; for a bare
    policy, the environment's recommended discount, else give it).
    ``time_limit=False`` ignores max_steps.

    Parameters
    ----------
    agent_or_policy : Agent, array_like of int, or "random"
        What plays: an agent (its greedy action), one action a state, or uniformly at random.
    env : FiniteMDP, gymnasium.Env or str
        A model (played in the rollout kernel) or a live env (or an id).
    episodes : int, default 100
        Episodes to play.
    seed : int or None, default 0
        The seed of the episodes' randomness.
    epsilon : float, default 0.0
        The chance of a uniformly random action instead.
    penalty_threshold : float, default -10.0
        Rewards at or below it count as penalties.
    time_limit : bool, default True
        False ignores the model's max_steps.
    certify : bool, default True
        On a model, add the exact certificate (``optimality``).
    gamma : float or None
        The certificate's discount (default: the agent's; for a policy, the env's usual).

    Returns
    -------
    EvalReport
        The means, the rates, and on a model the ``optimality`` certificate.

    Raises
    ------
    UserError
        A bad argument, a policy of the wrong shape, or no discount to certify with.

    Examples
    --------
    >>> import qlearn
    >>> agent = qlearn.QLearning()
    >>> _ = agent.fit("taxi", episodes=100_000, seed=0)
    >>> report = evaluate(agent, "taxi", episodes=100, seed=1)
    >>> report.success_rate, report.optimality.agreement > 0.99
    (1.0, True)
    """
    episodes = positive_int("episodes", episodes)
    affordable(32.0 * episodes, f"a log of {episodes:,} episodes")
    epsilon = unit_interval("epsilon", epsilon)
    problem = as_problem(env)
    if not isinstance(problem, FiniteMDP) and getattr(problem.unwrapped, "change_at", None):
        problem = problem.unwrapped.finite_mdp()  # type: ignore[attr-defined]  # (a maze whose wall moves: the walls now)
    who = agent_or_policy
    if isinstance(who, str) and who != "random":
        raise UserError(f"unknown policy {who!r}; valid: an agent, an array of actions, 'random'")
    if not isinstance(problem, FiniteMDP):  # a live env
        act, epsilon = _live_actor(who, problem, epsilon)
        return evaluate_live(
            act,
            problem,
            episodes=episodes,
            seed=seed,
            epsilon=epsilon,
            penalty_threshold=penalty_threshold,
            time_limit=time_limit,
        )
    pi, epsilon = _model_policy(who, problem, epsilon)
    report = _evaluate_mdp(problem, pi, episodes, seed, epsilon, penalty_threshold, time_limit)
    if certify and not isinstance(who, str):
        g = _gamma_of(who, problem, gamma)
        report = replace(report, optimality=optimality(problem, pi, gamma=g))
    return report


def _live_actor(
    who: Any, env: Any, epsilon: float
) -> tuple[Callable[[Any, dict[str, Any]], int], float]:
    """How ``who`` acts on a live env, and the epsilon it plays with ("random": 1)."""
    if isinstance(who, str):
        spaces_of(env)
        return (lambda obs, info: 0), 1.0
    if isinstance(who, Agent):
        return (lambda obs, info: who.act(obs, info.get("action_mask"))), epsilon
    pi = np.asarray(who, dtype=np.int64)
    return (lambda obs, info: int(pi[obs])), epsilon


def _model_policy(who: Any, mdp: FiniteMDP, epsilon: float) -> tuple[NDArray[np.int64], float]:
    """The policy ``who`` runs on a model, one action a state, and its epsilon."""
    if isinstance(who, str):
        return np.argmax(mdp.allowed, axis=1).astype(np.int64), 1.0
    if isinstance(who, TableAgent):
        return _check_policy_shape(np.asarray(who.policy(), dtype=np.int64), mdp), epsilon
    if isinstance(who, Agent):
        raise UserError(f"{type(who).__name__} has no policy over states to run on a model")
    return _check_policy_shape(np.asarray(who, dtype=np.int64), mdp), epsilon


def _summary(log: EpisodeLog, *, success_known: bool) -> EvalReport:
    success = float((log.endings == Ending.SUCCESS).mean()) if success_known else None
    return EvalReport(
        episodes=len(log.returns),
        mean_return=float(log.returns.mean()),
        std_return=float(log.returns.std()),
        mean_steps=float(log.lengths.mean()),
        mean_penalties=float(log.penalties.mean()),
        success_rate=success,
        truncation_rate=float((log.endings == Ending.TRUNCATED).mean()),
        returns=log.returns,
    )


def _evaluate_mdp(
    mdp: FiniteMDP,
    pi: NDArray[np.int64],
    episodes: int,
    seed: int | None,
    epsilon: float,
    penalty_threshold: float,
    time_limit: bool,
) -> EvalReport:
    illegal = ~mdp.allowed[np.arange(mdp.n_states), pi] & mdp.reachable()
    if illegal.any() and epsilon < 1.0:
        s = int(np.flatnonzero(illegal)[0])
        raise UserError(f"the policy plays a disallowed action in state {mdp.state_name(s)}")
    model = mdp.flat if time_limit else mdp.flat._replace(max_steps=0)
    if model.max_steps == 0 and not (mdp.terminated & (mdp.prob > 0)).any():
        raise UserError("episodes of this MDP never end and it has no time limit")
    if model.max_steps == 0 and not always_ends(mdp, pi, epsilon > 0):
        # Some state it reaches never ends (a greedy policy that walks in circles in a
        # maze): played to a limit, those episodes counted as truncated, not forever.
        model = model._replace(max_steps=loop_limit(mdp))
    rs = streams(seed)
    log = episode_log(episodes)
    rollout(
        model,
        pi,
        float(epsilon),
        float(penalty_threshold),
        mdp.best_terminal_reward(),
        pcg_state(rs.env_rng),
        pcg_state(rs.agent_rng),
        log,
    )
    return _summary(log, success_known=True)


def loop_limit(mdp: FiniteMDP) -> int:
    """The steps an episode of a policy that may never end is played to, on a model
    with no time limit: 100 a state, at least 1,000.

    Parameters
    ----------
    mdp : FiniteMDP

    Returns
    -------
    int

    Examples
    --------
    >>> import qlearn
    >>> loop_limit(qlearn.from_gymnasium("FrozenLake-v1"))
    1600
    """
    return _states_loop_limit(mdp.n_states)


def _states_loop_limit(n_states: int) -> int:
    return max(1_000, 100 * n_states)  # 100 a state, at least 1,000


def always_ends(mdp: FiniteMDP, policy: NDArray[np.int64], explores: bool = False) -> bool:
    """Whether every episode of ``policy`` ends, with probability 1: from each state it
    can reach from the start, some path of its actions (``explores``: of any allowed
    action) ends the episode.

    Parameters
    ----------
    mdp : FiniteMDP
    policy : ndarray of int64, shape (S,)
        One action a state.
    explores : bool, default False
        Every allowed action may be played (an epsilon-greedy policy's).

    Returns
    -------
    bool

    Examples
    --------
    >>> import numpy as np, qlearn
    >>> maze = qlearn.envs.mazes.maze_mdp()
    >>> always_ends(maze, np.full(54, 2))   # always left: stuck at the wall from the start
    False
    >>> always_ends(maze, np.full(54, 2), explores=True)
    True
    """
    S = mdp.n_states
    used = mdp.allowed.copy() if explores else np.eye(mdp.n_actions, dtype=bool)[policy]
    happens = used[:, :, None] & (mdp.prob > 0)
    live = (happens & ~mdp.terminated).reshape(S, -1)
    nxt = mdp.next_state.reshape(S, -1)
    ends_now = (happens & mdp.terminated).any(axis=(1, 2))
    can_end = steps_to(ends_now, nxt, live) < np.inf
    reached = steps_to(mdp.initial > 0, nxt, live, backward=False) < np.inf
    return not (reached & ~can_end).any()


def evaluate_live(
    act: Callable[[Any, dict[str, Any]], int],
    env: Any,
    *,
    episodes: int = 100,
    seed: int | None = 0,
    epsilon: float = 0.0,
    penalty_threshold: float = PENALTY_THRESHOLD,
    time_limit: bool = True,
) -> EvalReport:
    """Play ``act(observation, info) -> action`` on a live Gymnasium env.

    With probability epsilon a uniformly random action is played instead (among
    ``info["action_mask"]``'s where the env gives one). Without a model qlearn cannot
    tell a good ending from a bad one, so ``success_rate`` is None.

    Parameters
    ----------
    act : callable
        ``act(observation, info) -> action``.
    env : gymnasium.Env or str
        The env (or its id).
    episodes, seed, epsilon, penalty_threshold, time_limit
        As ``evaluate``'s.

    Returns
    -------
    EvalReport
        The means and rates (``success_rate`` None: no model tells a good end).

    Examples
    --------
    >>> import gymnasium as gym
    >>> report = evaluate_live(lambda obs, info: 0, gym.make("CartPole-v1"), episodes=5)
    >>> report.episodes, report.mean_steps < 20
    (5, True)
    """
    rs = streams(seed)
    if not time_limit:
        env = env.unwrapped
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise UserError(f"qlearn plays Discrete actions; this env's are {env.action_space}")
    log = episode_log(episodes)
    n_actions = int(env.action_space.n)
    cut = live_loop_limit(env)
    for i in range(episodes):
        s, info = env.reset(seed=rs.env_seed if i == 0 else None)
        G, t, n_pen = 0.0, 0, 0
        while True:
            if epsilon > 0 and rs.agent_rng.random() < epsilon:
                mask = info.get("action_mask")
                allowed = np.flatnonzero(mask) if mask is not None else np.arange(n_actions)
                a = uniform_pick(allowed, rs.agent_rng.random())
            else:
                a = act(s, info)
            s, r, terminated, truncated, info = env.step(a)
            G, t = G + float(r), t + 1
            n_pen += float(r) <= penalty_threshold
            truncated = truncated or (cut is not None and t >= cut and not terminated)
            if terminated or truncated:
                log.endings[i] = Ending.TERMINATED if terminated else Ending.TRUNCATED
                break
        log.returns[i], log.lengths[i], log.penalties[i] = G, t, n_pen
    return _summary(log, success_known=False)


def live_loop_limit(env: Any) -> int | None:
    """The steps a live episode is played to where ``env`` has no time limit of its own
    (no TimeLimit wrapper, as qlearn's mazes are registered): a greedy policy may walk
    in circles forever there, so its episodes are cut and counted as truncated. As
    ``loop_limit``: 100 a state of a Discrete observation space, at least 1,000; a
    million steps for any other space. None where the env is time-limited.

    Examples
    --------
    >>> import gymnasium as gym
    >>> live_loop_limit(gym.make("CartPole-v1")) is None
    True
    >>> live_loop_limit(gym.make("qlearn/DynaMaze-v0"))
    5400
    """
    layer = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, gym.wrappers.TimeLimit):
            return None
        layer = layer.env
    return space_loop_limit(env.observation_space)


def space_loop_limit(space: Any) -> int:
    """``live_loop_limit`` of an env with no time limit whose observations are ``space``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> space_loop_limit(gym.spaces.Discrete(16)), space_loop_limit(gym.spaces.Box(0, 1))
    (1600, 1000000)
    """
    if isinstance(space, gym.spaces.Discrete):
        return _states_loop_limit(int(space.n))
    return 1_000_000


def optimality(
    mdp: FiniteMDP, policy: Any, *, gamma: float, plan: PlanResult | None = None
) -> Optimality:
    """Certify a policy (an array of actions or a TableAgent) against value
    iteration's optimum on the same MDP, discounted with ``gamma``. ``plan``: that
    optimum, where the caller has solved it already (a page that certifies after
    every piece of training solves it once).

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    policy : array_like of int or TableAgent
        One action a state, or an agent whose greedy policy is certified.
    gamma : float
        The discount the values are compared with.
    plan : PlanResult, optional
        The optimum at that gamma, where it is solved already.

    Returns
    -------
    Optimality
        The gap to the optimum's value, the share of states acting optimally, and more.

    Raises
    ------
    UserError
        A policy of the wrong shape or range.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
    >>> plan = qlearn.value_iteration(mdp, 0.9)
    >>> cert = optimality(mdp, plan.policy, gamma=0.9)
    >>> cert.gap, cert.agreement
    (0.0, 1.0)
    """
    raw = policy.policy() if isinstance(policy, TableAgent) else policy
    pi = _check_policy_shape(np.asarray(raw, dtype=np.int64), mdp)
    plan = value_iteration(mdp, gamma) if plan is None else plan
    eval_gamma = score_gamma(mdp, gamma)
    mine = evaluate_policy(mdp, pi, gamma=eval_gamma)
    best = evaluate_policy(mdp, plan.policy, gamma=eval_gamma)
    live = mdp.reachable()
    gap = best.expected_return - mine.expected_return
    return Optimality(
        gamma=gamma,
        policy_return=mine.expected_return,
        optimal_return=best.expected_return,
        gap=float(gap) if np.isfinite(gap) else float("nan"),
        policy_mean_steps=mine.expected_length,
        optimal_mean_steps=best.expected_length,
        agreement=agreement(mdp, pi, plan),
        states_checked=int(live.sum()),
    )


def score_gamma(mdp: FiniteMDP, gamma: float) -> float:
    """The discount a certificate scores returns with: episodes that end (or are cut)
    are scored undiscounted, as they are played; a continuing task with ``gamma``.

    Examples
    --------
    >>> import qlearn
    >>> score_gamma(qlearn.from_gymnasium("taxi"), 0.6)
    1.0
    """
    return 1.0 if mdp.max_steps is not None or mdp.episodes_end() else gamma


def agreement(mdp: FiniteMDP, policy: Any, plan: PlanResult) -> float:
    """The share of the states an episode can be in (``mdp.reachable()``: not those
    only ever entered by terminating outcomes) where ``policy`` takes an action
    ``plan`` finds optimal: the certificate's agreement, for a plan already made.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
    >>> plan = qlearn.value_iteration(mdp, 0.9)
    >>> agreement(mdp, plan.policy, plan)
    1.0
    """
    pi = _check_policy_shape(np.asarray(policy, dtype=np.int64), mdp)
    live = mdp.reachable()
    ok = plan.optimal_actions()[np.arange(mdp.n_states), pi]
    return float(ok[live].mean())
