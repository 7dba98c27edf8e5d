"""Run a policy and report; and the certificate: how far from the exact optimum it is."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.mdp import FiniteMDP, as_problem
from qlearn.planning import evaluate_policy, value_iteration
from qlearn.seeding import streams


@dataclass(frozen=True)
class Optimality:
    """The learned greedy policy beside value iteration's, both evaluated exactly.

    ``gap`` is the optimal expected return minus the policy's (undiscounted when
    episodes end or are time-limited, else discounted with ``gamma``);
    ``agreement`` is the share of reachable non-terminal states where the
    policy's action is optimal (ties count as optimal).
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
        return asdict(self)


@dataclass(frozen=True)
class EvalReport:
    """Sampled performance over ``episodes`` episodes (and, given a model, the certificate)."""

    episodes: int
    mean_return: float
    std_return: float
    mean_steps: float
    mean_penalties: float
    success_rate: float
    truncation_rate: float
    optimality: Optimality | None = None
    # Every episode's return, for those who want more than the mean (not in to_dict).
    returns: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("returns")
        d["optimality"] = self.optimality.to_dict() if self.optimality else None
        return d


def _policy_of(agent_or_policy: Any, mdp: FiniteMDP | None) -> NDArray[np.int64] | None:
    if isinstance(agent_or_policy, str):
        if agent_or_policy != "random":
            raise ValueError(
                f"unknown policy {agent_or_policy!r}; valid: an agent, an array, 'random'"
            )
        return None
    if hasattr(agent_or_policy, "policy"):
        pi = np.asarray(agent_or_policy.policy(), dtype=np.int64)
    else:
        pi = np.asarray(agent_or_policy, dtype=np.int64)
    if mdp is not None and pi.shape != (mdp.n_states,):
        raise ValueError(f"the policy covers {pi.shape[0]} states, the MDP has {mdp.n_states}")
    return pi


def evaluate(
    agent_or_policy: Any,
    env: Any,
    *,
    episodes: int = 100,
    seed: int | None = 0,
    epsilon: float = 0.0,
    penalty_threshold: float | None = None,
    time_limit: bool = True,
    certify: bool = True,
) -> EvalReport:
    """Play ``episodes`` episodes and report mean and std of return, mean steps,
    mean penalties (rewards at or below ``penalty_threshold``; default the agent's,
    else -10), success rate (episodes that end on the best terminal reward) and
    truncation rate. On a model (FiniteMDP or env with P), ``certify`` adds the
    exact optimality certificate. ``agent_or_policy`` is an agent, an array of
    actions, or ``"random"``; ``time_limit=False`` ignores max_steps.

    Example:
        >>> import qlearn
        >>> agent = qlearn.QLearning()
        >>> _ = agent.fit("taxi", episodes=100_000, seed=0)
        >>> report = qlearn.evaluate(agent, "taxi", episodes=100, seed=1)
        >>> report.success_rate, report.optimality.agreement > 0.99
        (1.0, True)
    """
    from qlearn.agents.tabular import _check_episodes

    episodes = _check_episodes(episodes)
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
    if penalty_threshold is None:
        cfg = getattr(agent_or_policy, "config", None)
        penalty_threshold = float(getattr(cfg, "penalty_threshold", -10.0))
    problem = as_problem(env)
    mdp = problem if isinstance(problem, FiniteMDP) else None
    if mdp is None and getattr(agent_or_policy, "uses_action_mask", False):  # DQN: acts on obs
        agent = agent_or_policy
        return evaluate_live(
            lambda obs, info: agent.act(obs, info.get("action_mask")), problem,
            episodes=episodes, seed=seed, epsilon=epsilon,
            penalty_threshold=penalty_threshold, time_limit=time_limit,
        )  # fmt: skip
    pi = _policy_of(agent_or_policy, mdp)
    if mdp is None:
        from qlearn.agents.loop import spaces_of

        S, A = spaces_of(problem)
        if pi is None:
            pi = np.zeros(S, np.int64)
            epsilon = 1.0
        return _evaluate_env(problem, pi, episodes, seed, epsilon, penalty_threshold, time_limit)
    if pi is None:
        pi, epsilon = np.argmax(mdp.allowed, axis=1).astype(np.int64), 1.0
    report = _evaluate_mdp(mdp, pi, episodes, seed, epsilon, penalty_threshold, time_limit)
    if certify and not isinstance(agent_or_policy, str):
        gamma = float(getattr(getattr(agent_or_policy, "config", None), "gamma", 0.99))
        report = replace(report, optimality=optimality(mdp, pi, gamma=gamma))
    return report


def _summary(
    returns: NDArray[np.float64],
    lengths: NDArray[np.int64],
    penalties: NDArray[np.int64],
    outcome: NDArray[np.int64],
) -> EvalReport:
    return EvalReport(
        episodes=len(returns),
        mean_return=float(returns.mean()),
        std_return=float(returns.std()),
        mean_steps=float(lengths.mean()),
        mean_penalties=float(penalties.mean()),
        success_rate=float((outcome == 2).mean()),
        truncation_rate=float((outcome == 0).mean()),
        returns=returns,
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
    from qlearn.kernels.pcg import pcg_state
    from qlearn.kernels.rollout import _rollout
    from qlearn.kernels.td import flat_model

    illegal = ~mdp.allowed[np.arange(mdp.n_states), pi] & mdp.reachable()
    if illegal.any() and epsilon < 1.0:
        s = int(np.flatnonzero(illegal)[0])
        raise ValueError(f"the policy plays a disallowed action in state {mdp.state_name(s)}")
    ends = (mdp.terminated & (mdp.prob > 0)).any()
    max_steps = mdp.max_steps if time_limit and mdp.max_steps else 0
    if max_steps == 0 and not ends:
        raise ValueError("episodes of this MDP never end and it has no time limit")
    rs = streams(seed)
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, np.int64)
    penalties = np.zeros(episodes, np.int64)
    outcome = np.zeros(episodes, np.int64)
    _rollout(
        *flat_model(mdp), mdp.n_actions, np.cumsum(mdp.initial), max_steps, pi,
        float(epsilon), float(penalty_threshold), mdp.best_terminal_reward(),
        pcg_state(rs.env_rng), pcg_state(rs.agent_rng), returns, lengths, penalties, outcome,
    )  # fmt: skip
    return _summary(returns, lengths, penalties, outcome)


def _evaluate_env(
    env: Any,
    pi: NDArray[np.int64],
    episodes: int,
    seed: int | None,
    epsilon: float,
    penalty_threshold: float,
    time_limit: bool,
) -> EvalReport:
    return evaluate_live(lambda s, info: int(pi[s]), env, episodes=episodes, seed=seed,
                         epsilon=epsilon, penalty_threshold=penalty_threshold,
                         time_limit=time_limit)  # fmt: skip


def evaluate_live(
    act: Callable[[Any, dict[str, Any]], int],
    env: Any,
    *,
    episodes: int = 100,
    seed: int | None = 0,
    epsilon: float = 0.0,
    penalty_threshold: float = -10.0,
    time_limit: bool = True,
) -> EvalReport:
    """Play ``act(observation, info) -> action`` on a live Gymnasium env.

    With probability epsilon a uniformly random action is played instead (among
    ``info["action_mask"]``'s where the env gives one). Without a model, success
    means a terminal step that pays more than it costs.

    Example:
        >>> import gymnasium as gym
        >>> report = evaluate_live(lambda obs, info: 0, gym.make("CartPole-v1"), episodes=5)
        >>> report.episodes, report.mean_steps < 20
        (5, True)
    """
    rs = streams(seed)
    if not time_limit:
        env = env.unwrapped
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, np.int64)
    penalties = np.zeros(episodes, np.int64)
    outcome = np.zeros(episodes, np.int64)
    n_actions = int(env.action_space.n)
    for i in range(episodes):
        s, info = env.reset(seed=rs.env_seed if i == 0 else None)
        G, t, n_pen = 0.0, 0, 0
        while True:
            if epsilon > 0 and rs.agent_rng.random() < epsilon:
                mask = info.get("action_mask")
                allowed = np.flatnonzero(mask) if mask is not None else np.arange(n_actions)
                a = int(allowed[int(rs.agent_rng.random() * len(allowed))])
            else:
                a = act(s, info)
            s, r, terminated, truncated, info = env.step(a)
            G, t = G + float(r), t + 1
            n_pen += float(r) <= penalty_threshold
            if terminated or truncated:
                outcome[i] = (2 if float(r) > 0 else 1) if terminated else 0
                break
        returns[i], lengths[i], penalties[i] = G, t, n_pen
    return _summary(returns, lengths, penalties, outcome)


def optimality(mdp: FiniteMDP, policy: Any, *, gamma: float) -> Optimality:
    """Certify a policy against value iteration's optimum on the same MDP.

    Example:
        >>> import qlearn
        >>> from qlearn.envs.factory import factory_mdp
        >>> mdp = factory_mdp("L9")
        >>> plan = qlearn.value_iteration(mdp, 0.75)
        >>> cert = optimality(mdp, plan.policy, gamma=0.75)
        >>> cert.gap, cert.agreement
        (0.0, 1.0)
    """
    pi = _policy_of(policy, mdp)
    assert pi is not None
    plan = value_iteration(mdp, gamma)
    ends = bool((mdp.terminated & (mdp.prob > 0) & mdp.allowed[:, :, None]).any())
    # Episodes that end (or are cut) are scored undiscounted, as they are played.
    eval_gamma = 1.0 if mdp.max_steps is not None or ends else gamma
    mine = evaluate_policy(mdp, pi, gamma=eval_gamma)
    best = evaluate_policy(mdp, plan.policy, gamma=eval_gamma)
    live = mdp.reachable()
    # Non-terminal: an episode can be in the state (reachable() excludes states only
    # ever entered by terminating outcomes).
    ok = plan.optimal_actions()[np.arange(mdp.n_states), pi]
    gap = best.expected_return - mine.expected_return
    return Optimality(
        gamma=gamma,
        policy_return=mine.expected_return,
        optimal_return=best.expected_return,
        gap=float(gap) if np.isfinite(gap) else float("nan"),
        policy_mean_steps=mine.expected_length,
        optimal_mean_steps=best.expected_length,
        agreement=float(ok[live].mean()),
        states_checked=int(live.sum()),
    )
