"""FiniteMDP: the one table every fast path (learning, planning, evaluation) runs on.

Every finite problem, whatever its source, becomes one ``FiniteMDP`` of dense
arrays. Outcome ``k`` of action ``a`` in state ``s`` happens with probability
``prob[s, a, k]``, leads to ``next_state[s, a, k]``, pays ``reward[s, a, k]`` and
ends the episode when ``terminated[s, a, k]``. Outcomes keep the order their
source lists them in, so that sampling them draws exactly what Gymnasium draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

PROB_TOL = 1e-9


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite Markov decision process as dense arrays (see DESIGN.md).

    Example:
        >>> import numpy as np
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])    # (S=2, A=1, S'=2)
        >>> R = np.array([[1.0], [0.0]])
        >>> mdp = FiniteMDP.from_arrays(P, R, terminal=[1])
        >>> mdp.n_states, mdp.n_actions, mdp.n_outcomes
        (2, 1, 1)
    """

    prob: NDArray[np.float64]
    next_state: NDArray[np.int64]
    reward: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    allowed: NDArray[np.bool_]
    initial: NDArray[np.float64]
    max_steps: int | None = None
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None
    env_id: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "prob", _readonly(np.asarray(self.prob, dtype=np.float64)))
        set_(self, "next_state", _readonly(np.asarray(self.next_state, dtype=np.int64)))
        set_(self, "reward", _readonly(np.asarray(self.reward, dtype=np.float64)))
        set_(self, "terminated", _readonly(np.asarray(self.terminated, dtype=np.bool_)))
        set_(self, "allowed", _readonly(np.asarray(self.allowed, dtype=np.bool_)))
        set_(self, "initial", _readonly(np.asarray(self.initial, dtype=np.float64)))
        if self.state_names is not None:
            set_(self, "state_names", tuple(str(n) for n in self.state_names))
        if self.action_names is not None:
            set_(self, "action_names", tuple(str(n) for n in self.action_names))
        self._validate()

    # ----------------------------------------------------------------- shape
    @property
    def n_states(self) -> int:
        return int(self.prob.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.prob.shape[1])

    @property
    def n_outcomes(self) -> int:
        return int(self.prob.shape[2])

    def state_name(self, s: int) -> str:
        return self.state_names[s] if self.state_names else str(s)

    def action_name(self, a: int) -> str:
        return self.action_names[a] if self.action_names else str(a)

    def _where(self, s: int, a: int) -> str:
        return f"state {self.state_name(s)}, action {self.action_name(a)}"

    # ------------------------------------------------------------ validation
    def _validate(self) -> None:
        if self.prob.ndim != 3:
            raise ValueError(f"prob must have shape (S, A, K), got {self.prob.shape}")
        S, A, _ = self.prob.shape
        if S == 0 or A == 0:
            raise ValueError(f"an MDP needs at least one state and one action, got S={S}, A={A}")
        for name in ("next_state", "reward", "terminated"):
            shape = getattr(self, name).shape
            if shape != self.prob.shape:
                raise ValueError(f"{name} must have shape {self.prob.shape}, got {shape}")
        if self.allowed.shape != (S, A):
            raise ValueError(f"allowed must have shape {(S, A)}, got {self.allowed.shape}")
        if self.initial.shape != (S,):
            raise ValueError(f"initial must have shape {(S,)}, got {self.initial.shape}")
        if self.max_steps is not None and (
            not isinstance(self.max_steps, (int, np.integer)) or self.max_steps <= 0
        ):
            raise ValueError(f"max_steps must be a positive integer or None, got {self.max_steps}")
        for names, n, what in ((self.state_names, S, "state"), (self.action_names, A, "action")):
            if names is not None and len(names) != n:
                raise ValueError(f"{what}_names has {len(names)} names for {n} {what}s")

        live = self.allowed[:, :, None] & (self.prob > 0)
        bad = np.argwhere(self.allowed & ~(self.prob >= 0).all(axis=2))
        if len(bad):
            s, a = bad[0]
            raise ValueError(f"negative or NaN probability at {self._where(s, a)}")
        total = self.prob.sum(axis=2)
        bad = np.argwhere(self.allowed & (np.abs(total - 1.0) > PROB_TOL))
        if len(bad):
            s, a = bad[0]
            raise ValueError(
                f"probabilities at {self._where(s, a)} sum to {float(total[s, a])!r}, not 1"
            )
        bad = np.argwhere((live & ((self.next_state < 0) | (self.next_state >= S))).any(axis=2))
        if len(bad):
            s, a = bad[0]
            k = int(
                np.argmax(live[s, a] & ((self.next_state[s, a] < 0) | (self.next_state[s, a] >= S)))
            )
            raise ValueError(
                f"next state {self.next_state[s, a, k]} at {self._where(s, a)} "
                f"is out of range 0..{S - 1}"
            )
        bad = np.argwhere((live & ~np.isfinite(self.reward)).any(axis=2))
        if len(bad):
            s, a = bad[0]
            raise ValueError(f"non-finite reward at {self._where(s, a)}")
        if not (self.initial >= 0).all() or abs(self.initial.sum() - 1.0) > PROB_TOL:
            raise ValueError(
                f"initial distribution must be non-negative and sum to 1, "
                f"got sum {self.initial.sum()!r}"
            )
        # Every state an episode can be in must offer an action.
        can_act = self.allowed.any(axis=1)
        continues = live & ~self.terminated
        entered = np.zeros(S, dtype=bool)
        entered[self.next_state[continues]] = True
        entered |= self.initial > 0
        stuck = np.flatnonzero(entered & ~can_act)
        if len(stuck):
            s = int(stuck[0])
            raise ValueError(
                f"state {self.state_name(s)} can be reached without the episode ending "
                "but has no allowed action"
            )

    # -------------------------------------------------------------- analysis
    def reachable(self) -> NDArray[np.bool_]:
        """States an episode can be in: reachable from the start without terminating.

        Example:
            >>> from qlearn.envs.factory import factory_mdp
            >>> int(factory_mdp("L9").reachable().sum())
            9
        """
        live = self.allowed[:, :, None] & (self.prob > 0) & ~self.terminated
        seen = self.initial > 0
        frontier = np.flatnonzero(seen)
        while len(frontier):
            nxt = np.unique(self.next_state[frontier][live[frontier]])
            nxt = nxt[~seen[nxt]]
            seen[nxt] = True
            frontier = nxt
        return seen

    def best_terminal_reward(self) -> float:
        """The highest reward any terminating outcome pays (-inf if none terminates).

        An episode that ends on such an outcome counts as a success in evaluation.
        """
        mask = self.allowed[:, :, None] & (self.prob > 0) & self.terminated
        return float(self.reward[mask].max()) if mask.any() else -np.inf

    # -------------------------------------------------------------- builders
    @classmethod
    def from_arrays(
        cls,
        P: ArrayLike,
        R: ArrayLike,
        *,
        terminal: ArrayLike | None = None,
        allowed: ArrayLike | None = None,
        initial: ArrayLike | None = None,
        max_steps: int | None = None,
        state_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
    ) -> FiniteMDP:
        """Build from a transition array ``P[s, a, s']`` and rewards ``R[s, a]`` or ``R[s, a, s']``.

        ``terminal`` lists the states (indices or a boolean mask) whose entry ends
        the episode. ``allowed`` masks actions (default: all); a disallowed
        ``(s, a)`` may have an all-zero row. ``initial`` defaults to uniform over
        the non-terminal states.

        Example:
            >>> import numpy as np
            >>> P = np.zeros((2, 2, 2)); P[:, 0, 0] = 1; P[:, 1, 1] = 1
            >>> R = np.array([[0.0, 1.0], [0.0, 0.0]])
            >>> mdp = FiniteMDP.from_arrays(P, R, terminal=[1], initial=[1.0, 0.0])
            >>> bool(mdp.terminated[0, 1, 0]), float(mdp.reward[0, 1, 0])
            (True, 1.0)
        """
        P_ = np.asarray(P, dtype=np.float64)
        if P_.ndim != 3 or P_.shape[0] != P_.shape[2]:
            raise ValueError(f"P must have shape (S, A, S), got {P_.shape}")
        S, A, _ = P_.shape
        R_ = np.asarray(R, dtype=np.float64)
        if R_.shape == (S, A):
            R_ = np.broadcast_to(R_[:, :, None], (S, A, S))
        elif R_.shape != (S, A, S):
            raise ValueError(f"R must have shape {(S, A)} or {(S, A, S)}, got {R_.shape}")
        allowed_ = np.ones((S, A), bool) if allowed is None else np.asarray(allowed, dtype=bool)
        if allowed_.shape != (S, A):
            raise ValueError(f"allowed must have shape {(S, A)}, got {allowed_.shape}")
        term = np.zeros(S, bool)
        if terminal is not None:
            t = np.asarray(terminal)
            if t.dtype == bool:
                if t.shape != (S,):
                    raise ValueError(f"terminal mask must have shape {(S,)}, got {t.shape}")
                term = t.copy()
            else:
                idx = t.astype(np.int64).ravel()
                out = idx[(idx < 0) | (idx >= S)]
                if len(out):
                    raise ValueError(f"terminal state {out[0]} is out of range 0..{S - 1}")
                term[idx] = True
        if initial is None:
            if term.all():
                raise ValueError("every state is terminal; give an initial distribution")
            init = (~term).astype(np.float64) / (~term).sum()
        else:
            init = np.asarray(initial, dtype=np.float64)
        bad = np.argwhere(~(P_ >= 0).all(axis=2) & allowed_)
        if len(bad):
            s, a = bad[0]
            raise ValueError(f"negative or NaN probability at state {s}, action {a}")
        K = max(1, int((P_ > 0).sum(axis=2).max()))
        prob = np.zeros((S, A, K))
        nxt = np.zeros((S, A, K), np.int64)
        rew = np.zeros((S, A, K))
        for s in range(S):
            for a in range(A):
                succ = np.flatnonzero(P_[s, a] > 0)
                if len(succ) == 0:
                    nxt[s, a, :] = s  # a row with no outcome: only valid when disallowed
                    continue
                n = len(succ)
                prob[s, a, :n] = P_[s, a, succ]
                nxt[s, a, :n] = succ
                nxt[s, a, n:] = succ[0]
                rew[s, a, :n] = R_[s, a, succ]
        bad = np.argwhere(allowed_ & (np.abs(P_.sum(axis=2) - 1.0) > PROB_TOL))
        if len(bad):
            s, a = bad[0]
            raise ValueError(
                f"P[{s}, {a}, :] sums to {float(P_[s, a].sum())!r}, not 1"
                + (
                    " (mask the action with allowed=... if it is not playable)"
                    if P_[s, a].sum() == 0
                    else ""
                )
            )
        prob[~allowed_] = 0.0
        prob[~allowed_, 0] = 1.0
        return cls(
            prob=prob,
            next_state=nxt,
            reward=rew,
            terminated=term[nxt],
            allowed=allowed_,
            initial=init,
            max_steps=max_steps,
            state_names=tuple(state_names) if state_names is not None else None,
            action_names=tuple(action_names) if action_names is not None else None,
        )

    @classmethod
    def from_gymnasium(cls, env_or_id: Any, **kwargs: Any) -> FiniteMDP:
        """Build from a Gymnasium environment whose ``unwrapped.P`` holds its dynamics.

        ``env_or_id`` is an environment or an id (``"taxi"``, ``"Taxi-v3"`` and the
        like resolve to the installed Taxi); ``kwargs`` go to ``gymnasium.make``.
        The start distribution and ``max_episode_steps`` come from the environment,
        and the action mask from ``unwrapped.action_mask_table`` (S, A) where the
        env has one (all actions allowed otherwise).

        Example:
            >>> mdp = FiniteMDP.from_gymnasium("FrozenLake-v1", is_slippery=False)
            >>> mdp.n_states, mdp.n_actions, mdp.max_steps
            (16, 4, 100)
        """
        from qlearn.envs.registry import make

        env_id: str | None
        if isinstance(env_or_id, str):
            env, env_id = make(env_or_id, **kwargs)
        else:
            env = env_or_id
            env_id = env.spec.id if env.spec is not None else None
            kwargs = dict(env.spec.kwargs) if env.spec is not None else {}
        try:
            return _from_gym_env(env, env_id, kwargs)
        finally:
            if isinstance(env_or_id, str):
                env.close()


def _from_gym_env(env: Any, env_id: str | None, kwargs: dict[str, Any]) -> FiniteMDP:
    import gymnasium as gym

    u = env.unwrapped
    name = env_id or type(u).__name__
    if getattr(u, "fickle_passenger", False):
        raise ValueError(
            f"{name} with fickle_passenger=True is refused: the passenger's change of "
            "destination happens in step(), outside the P table, so a FiniteMDP "
            "would model it wrong"
        )
    P = getattr(u, "P", None)
    if not isinstance(P, dict):
        raise ValueError(f"{name} has no P table (unwrapped.P); its dynamics are not known")
    if not isinstance(env.observation_space, gym.spaces.Discrete) or not isinstance(
        env.action_space, gym.spaces.Discrete
    ):
        raise ValueError(f"{name} needs Discrete observation and action spaces")
    S, A = int(env.observation_space.n), int(env.action_space.n)
    init = getattr(u, "initial_state_distrib", None)
    if init is None:
        init = getattr(u, "isd", None)
    if init is None:
        raise ValueError(f"{name} has no initial_state_distrib; its start distribution is unknown")
    K = max(len(P[s][a]) for s in range(S) for a in range(A))
    prob = np.zeros((S, A, K))
    nxt = np.zeros((S, A, K), np.int64)
    rew = np.zeros((S, A, K))
    term = np.zeros((S, A, K), bool)
    for s in range(S):
        for a in range(A):
            outcomes = P[s][a]
            if not outcomes:
                raise ValueError(f"{name}: P[{s}][{a}] lists no outcome")
            for k, (p, s_next, r, terminated) in enumerate(outcomes):
                prob[s, a, k] = p
                nxt[s, a, k] = s_next
                rew[s, a, k] = r
                term[s, a, k] = terminated
            nxt[s, a, len(outcomes) :] = nxt[s, a, 0]
    max_steps = env.spec.max_episode_steps if env.spec is not None else None
    # An env whose legal actions depend on the state may list them (ours do).
    mask = getattr(u, "action_mask_table", None)
    allowed = np.ones((S, A), bool) if mask is None else np.asarray(mask, dtype=bool)
    return FiniteMDP(
        prob=prob,
        next_state=nxt,
        reward=rew,
        terminated=term,
        allowed=allowed,
        initial=np.asarray(init, dtype=np.float64),
        max_steps=max_steps,
        env_id=env_id,
        env_kwargs=dict(kwargs),
    )


def as_problem(x: Any, **kwargs: Any) -> Any:
    """A FiniteMDP where the dynamics are known, else the Gymnasium env itself.

    ``x`` is a FiniteMDP, a Gymnasium env, or an id (made with ``kwargs``).

    Example:
        >>> type(as_problem("taxi")).__name__
        'FiniteMDP'
    """
    if isinstance(x, FiniteMDP):
        return x
    if isinstance(x, str):
        from qlearn.envs.registry import make

        env, env_id = make(x, **kwargs)
        if isinstance(getattr(env.unwrapped, "P", None), dict):
            try:
                return _from_gym_env(env, env_id, kwargs)
            finally:
                env.close()
        return env
    if hasattr(x, "step") and hasattr(x, "reset"):
        if isinstance(getattr(x.unwrapped, "P", None), dict):
            return FiniteMDP.from_gymnasium(x)
        return x
    raise ValueError(
        f"expected a FiniteMDP, a Gymnasium env or an environment id, got {type(x).__name__}"
    )
