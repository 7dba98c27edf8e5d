"""FiniteMDP: the one table every fast path (learning, planning, evaluation) runs on.

Every finite problem, whatever its source, becomes one ``FiniteMDP`` of dense
arrays. Outcome ``k`` of action ``a`` in state ``s`` happens with probability
``prob[s, a, k]``, leads to ``next_state[s, a, k]``, pays ``reward[s, a, k]`` and
ends the episode when ``terminated[s, a, k]``. Outcomes keep the order their
source lists them in, so that sampling them draws exactly what Gymnasium draws.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse import csgraph

from qlearn.errors import UserError, affordable, is_integer, is_real, positive_int, shown
from qlearn.kernels.model import (
    OUTCOME,
    OUTCOME_FIELDS,
    BackupModel,
    FlatMDP,
    backup_model,
    flat_mdp,
)

PROB_TOL = 1e-9


class PolicyRows(NamedTuple):
    """The outcomes of one action a state: a policy's rows of the model, (S, K) each."""

    prob: NDArray[np.float64]
    next_state: NDArray[np.int64]
    reward: NDArray[np.float64]
    terminated: NDArray[np.bool_]


def transition_matrix(weight: NDArray[np.float64], next_state: NDArray[Any]) -> sparse.csr_matrix:
    """The (S, S) sparse matrix of rows of outcomes: entry (s, s') the sum of
    ``weight[s, k]`` over the k with ``next_state[s, k] == s'`` (a policy's P_pi from
    its probabilities; planning passes gamma p (1 - terminated)).

    Examples
    --------
    >>> w, nxt = np.array([[0.5, 0.5], [1.0, 0.0]]), np.array([[1, 1], [0, 0]])
    >>> transition_matrix(w, nxt).toarray()
    array([[0., 1.],
           [1., 0.]])
    """
    S, K = weight.shape
    P = sparse.csr_matrix(
        (weight.ravel(), next_state.ravel(), np.arange(0, S * K + 1, K)), shape=(S, S)
    )
    P.sum_duplicates()  # two outcomes into one state: one entry
    return P


def steps_to(
    targets: ArrayLike,
    next_state: NDArray[Any],
    live: NDArray[np.bool_],
    *,
    backward: bool = True,
) -> NDArray[np.float64]:
    """The fewest steps from each state to one of ``targets`` along the edges
    s -> next_state[s, j] where live[s, j] (0 at a target, inf where no path leads
    there); ``backward=False``: the fewest steps from the targets to each state. One
    breadth-first search in C (scipy's csgraph) on every question of reachability:
    where an episode can be, which states can end it, which policy ends it.

    Examples
    --------
    >>> nxt = np.array([[1], [2], [2]]); live = np.ones((3, 1), bool)
    >>> steps_to(np.array([False, False, True]), nxt, live).tolist()
    [2.0, 1.0, 0.0]
    >>> steps_to(np.array([True, False, False]), nxt, live, backward=False).tolist()
    [0.0, 1.0, 2.0]
    """
    targets = np.asarray(targets, dtype=bool)
    S = len(targets)
    rows = np.broadcast_to(np.arange(S)[:, None], live.shape)[live]
    cols = np.asarray(next_state)[live]
    graph = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(S, S))
    if backward:
        graph = graph.T.tocsr()
    sources = np.flatnonzero(targets)
    if len(sources) == 0:
        return np.full(S, np.inf)
    return np.asarray(
        csgraph.dijkstra(graph, indices=sources, unweighted=True, min_only=True), np.float64
    )


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _check_shapes(prob: NDArray[Any], *others: NDArray[Any]) -> None:
    if prob.ndim != 3:
        raise UserError(f"prob must have shape (S, A, K), got {prob.shape}")
    S, A, _ = prob.shape
    if S == 0 or A == 0:
        raise UserError(f"an MDP needs at least one state and one action, got S={S}, A={A}")
    for name, a in zip(OUTCOME_FIELDS[1:], others, strict=True):
        if a.shape != prob.shape:
            raise UserError(f"{name} must have shape {prob.shape}, got {a.shape}")


def _outcome_table_of(arrays: Sequence[NDArray[Any]]) -> NDArray[np.void] | None:
    """The table whose four fields ``arrays`` are, exactly (``outcome_table``'s views, or
    another FiniteMDP's), so that it is used as it is; None if they are anything else."""
    table = arrays[0].base
    if not isinstance(table, np.ndarray) or table.dtype != OUTCOME:
        return None
    for name, a in zip(OUTCOME_FIELDS, arrays, strict=True):
        field = table[name]  # the view this field would be: compare it, not a copy
        if not (
            a.base is table
            and a.dtype == field.dtype
            and a.shape == field.shape
            and a.strides == field.strides
            and a.__array_interface__["data"][0] == field.__array_interface__["data"][0]
        ):
            return None
    return table


def outcome_table(n_states: int, n_actions: int, n_outcomes: int) -> NDArray[np.void]:
    """An empty (S, A, K) table of outcome records, for a builder to fill field by field
    and hand to FiniteMDP as ``table["prob"]``, ``table["next_state"]``, ...: the MDP then
    keeps the table itself, with no copy (a big model is built in its own memory once).

    Parameters
    ----------
    n_states, n_actions, n_outcomes : int
        S, A and K.

    Returns
    -------
    ndarray of OUTCOME records, shape (S, A, K)
        Zeros, to fill field by field (prob, next_state, reward, terminated).

    Examples
    --------
    >>> t = outcome_table(2, 1, 1)
    >>> t["prob"] = 1.0; t["next_state"] = [[[1]], [[1]]]; t["reward"] = 0.0
    >>> t["terminated"] = [[[False]], [[True]]]
    >>> mdp = FiniteMDP(t["prob"], t["next_state"], t["reward"], t["terminated"],
    ...                 np.ones((2, 1), bool), np.array([1.0, 0.0]))
    >>> mdp.outcomes is t, mdp.outcomes.itemsize
    (True, 25)
    """
    return np.zeros((n_states, n_actions, n_outcomes), OUTCOME)


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite Markov decision process as dense arrays (ARCHITECTURE.md, FiniteMDP).

    Build one with ``FiniteMDP.from_arrays`` (pymdptoolbox's layout) or
    ``qlearn.from_gymnasium`` (an env's ``P`` table), or give the arrays directly.

    Attributes
    ----------
    prob, next_state, reward, terminated : ndarray, shape (S, A, K)
        Outcome k of action a in state s: its probability, next state, reward, and
        whether it ends the episode (fields of one packed table, ``outcomes``).
    allowed : ndarray of bool, shape (S, A)
        The action mask.
    initial : ndarray, shape (S,)
        The start distribution.
    max_steps : int or None
        Truncation after this many steps.
    state_names, action_names : tuple of str, optional
        For people.
    env_id, env_kwargs
        Where the model came from.

    Examples
    --------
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
    # The four outcome arrays above are fields of this one (S, A, K) table of packed
    # records (kernels.model.OUTCOME): one outcome's numbers sit together in memory.
    outcomes: NDArray[np.void] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        arrays = [np.asarray(getattr(self, name)) for name in OUTCOME_FIELDS]
        _check_shapes(*arrays)
        table = _outcome_table_of(arrays)
        if table is None:
            table = np.empty(arrays[0].shape, OUTCOME)
            for name, a in zip(OUTCOME_FIELDS, arrays, strict=True):
                table[name] = a
        table.setflags(write=False)
        set_(self, "outcomes", table)
        for name in OUTCOME_FIELDS:  # views of the one table: no copy
            set_(self, name, table[name])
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
        """A state's name, or its index as text.

        Parameters
        ----------
        s : int

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])    # (S=2, A=1, S'=2)
        >>> mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [0.0]]), terminal=[1])
        >>> mdp.state_name(1)
        '1'
        """
        return self.state_names[s] if self.state_names else str(s)

    def action_name(self, a: int) -> str:
        """An action's name, or its index as text.

        Parameters
        ----------
        a : int

        Returns
        -------
        str

        Examples
        --------
        >>> import numpy as np
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])    # (S=2, A=1, S'=2)
        >>> mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [0.0]]), terminal=[1])
        >>> mdp.action_name(0)
        '0'
        """
        return self.action_names[a] if self.action_names else str(a)

    @cached_property
    def flat(self) -> FlatMDP:
        """The arrays as the kernels read them (views, built once)."""
        arrays = (self.prob, self.next_state, self.reward, self.terminated, self.allowed)
        return flat_mdp(*arrays, self.initial, self.max_steps)

    @cached_property
    def backup(self) -> BackupModel:
        """The model as planning's sweeps read it (kernels/model.py): built once, on first
        use, at 12 bytes per outcome and 8 per (s, a)."""
        return backup_model(self.flat)

    @cached_property
    def live_reward_bound(self) -> float:
        """max |reward| over the outcomes that can happen (allowed, probability > 0), or 0;
        found once, without a copy of the rewards.

        Examples
        --------
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])
        >>> FiniteMDP.from_arrays(P, np.array([[-3.0], [2.0]]), terminal=[1]).live_reward_bound
        3.0
        """
        live = self.allowed[:, :, None] & (self.prob > 0)
        if not live.any():
            return 0.0
        top = float(self.reward.max(where=live, initial=-np.inf))
        bottom = float(self.reward.min(where=live, initial=np.inf))
        return max(abs(top), abs(bottom))

    def episodes_end(self) -> bool:
        """Whether some allowed action can end an episode (else only a time limit can).

        Returns
        -------
        bool

        Examples
        --------
        >>> import numpy as np
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])    # (S=2, A=1, S'=2)
        >>> mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [0.0]]), terminal=[1])
        >>> mdp.episodes_end()
        True
        """
        return bool((self.terminated & (self.prob > 0) & self.allowed[:, :, None]).any())

    def _where(self, s: int, a: int) -> str:
        return f"state {self.state_name(s)}, action {self.action_name(a)}"

    # ------------------------------------------------------------ validation
    def _validate(self) -> None:
        S, A, _ = self.prob.shape
        if self.allowed.shape != (S, A):
            raise UserError(f"allowed must have shape {(S, A)}, got {self.allowed.shape}")
        if self.initial.shape != (S,):
            raise UserError(f"initial must have shape {(S,)}, got {self.initial.shape}")
        _check_max_steps(self.max_steps)
        for names, n, what in ((self.state_names, S, "state"), (self.action_names, A, "action")):
            if names is not None and len(names) != n:
                raise UserError(f"{what}_names has {len(names)} names for {n} {what}s")

        live = self.allowed[:, :, None] & (self.prob > 0)
        bad = np.argwhere(self.allowed & ~(self.prob >= 0).all(axis=2))
        if len(bad):
            s, a = bad[0]
            raise UserError(f"negative or NaN probability at {self._where(s, a)}")
        total = self.prob.sum(axis=2)
        bad = np.argwhere(self.allowed & (np.abs(total - 1.0) > PROB_TOL))
        if len(bad):
            s, a = bad[0]
            hint = " (mask the action with allowed=... if it is not playable)"
            raise UserError(
                f"the probabilities of {self._where(s, a)} sum to {float(total[s, a])!r}, not 1"
                + (hint if total[s, a] == 0 else "")
            )
        bad = np.argwhere((live & ((self.next_state < 0) | (self.next_state >= S))).any(axis=2))
        if len(bad):
            s, a = bad[0]
            k = int(
                np.argmax(live[s, a] & ((self.next_state[s, a] < 0) | (self.next_state[s, a] >= S)))
            )
            raise UserError(
                f"next state {self.next_state[s, a, k]} at {self._where(s, a)} "
                f"is out of range 0..{S - 1}"
            )
        bad = np.argwhere((live & ~np.isfinite(self.reward)).any(axis=2))
        if len(bad):
            s, a = bad[0]
            raise UserError(f"non-finite reward at {self._where(s, a)}")
        if not (self.initial >= 0).all() or abs(self.initial.sum() - 1.0) > PROB_TOL:
            raise UserError(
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
            raise UserError(
                f"state {self.state_name(s)} can be reached without the episode ending "
                "but has no allowed action"
            )

    # -------------------------------------------------------------- analysis
    def reachable(self) -> NDArray[np.bool_]:
        """States an episode can be in: reachable from the start without terminating.

        Returns
        -------
        ndarray of bool, shape (S,)

        Examples
        --------
        >>> import numpy as np
        >>> P = np.zeros((3, 1, 3)); P[0, 0, 1] = P[1, 0, 1] = P[2, 0, 2] = 1
        >>> FiniteMDP.from_arrays(P, np.zeros((3, 1)), initial=[1, 0, 0]).reachable().tolist()
        [True, True, False]
        """
        return self._reachable.copy()

    @cached_property
    def _reachable(self) -> NDArray[np.bool_]:  # found once: every fit checks it
        live = self.allowed[:, :, None] & (self.prob > 0) & ~self.terminated
        S = self.n_states
        nxt, edges = self.next_state.reshape(S, -1), live.reshape(S, -1)
        return _readonly(steps_to(self.initial > 0, nxt, edges, backward=False) < np.inf)

    def endless_states(self) -> NDArray[np.int64]:
        """The states an episode can reach from its start and never end from: no
        allowed path of any length leads from them to an ending outcome. Without a time
        limit an episode that gets there runs forever, whatever the agent does.

        Returns
        -------
        ndarray of int64
            Those states, in order (empty where every episode can end).

        Examples
        --------
        >>> import numpy as np
        >>> P = np.zeros((3, 2, 3)); P[0, 0, 1] = P[0, 1, 2] = P[1, :, 1] = P[2, :, 2] = 1
        >>> mdp = FiniteMDP.from_arrays(P, np.zeros((3, 2)), terminal=[2], initial=[1, 0, 0])
        >>> mdp.endless_states().tolist()       # state 1 loops forever
        [1]
        """
        return self._endless_states.copy()

    @cached_property
    def _endless_states(self) -> NDArray[np.int64]:  # found once: every fit checks it
        usable = self.allowed[:, :, None] & (self.prob > 0)
        S = self.n_states
        ends = (usable & self.terminated).any(axis=(1, 2))
        live = (usable & ~self.terminated).reshape(S, -1)
        can_end = steps_to(ends, self.next_state.reshape(S, -1), live) < np.inf
        return _readonly(np.flatnonzero(self._reachable & ~can_end).astype(np.int64))

    def rows_of(self, policy: NDArray[np.int64]) -> PolicyRows:
        """The outcomes of the action ``policy`` takes in each state.

        Parameters
        ----------
        policy : ndarray of int64, shape (S,)
            One action a state.

        Returns
        -------
        PolicyRows
            prob, next_state, reward and terminated, each (S, K).

        Examples
        --------
        >>> import numpy as np
        >>> P = np.zeros((2, 2, 2)); P[:, 0, 0] = 1; P[:, 1, 1] = 1
        >>> mdp = FiniteMDP.from_arrays(P, np.zeros((2, 2)))
        >>> mdp.rows_of(np.array([1, 0])).next_state.tolist()
        [[1], [0]]
        """
        rows = np.arange(self.n_states)
        return PolicyRows(
            self.prob[rows, policy],
            self.next_state[rows, policy],
            self.reward[rows, policy],
            self.terminated[rows, policy],
        )

    def best_terminal_reward(self) -> float:
        """The highest reward any terminating outcome pays (-inf if none terminates).

        An episode that ends on such an outcome counts as a success in evaluation.

        Returns
        -------
        float

        Examples
        --------
        >>> import numpy as np
        >>> P = np.array([[[0.0, 1.0]], [[0.0, 1.0]]])    # (S=2, A=1, S'=2)
        >>> mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [0.0]]), terminal=[1])
        >>> mdp.best_terminal_reward()
        1.0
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

        Parameters
        ----------
        P : array_like, shape (S, A, S)
            Transition probabilities P[s, a, s'].
        R : array_like, shape (S, A) or (S, A, S)
            Rewards of (s, a), or of each transition.
        terminal : array_like, optional
            Indices or a boolean mask of the states whose entry ends the episode.
        allowed : array_like of bool, shape (S, A), optional
            The action mask (default: every action).
        initial : array_like, shape (S,), optional
            The start distribution (default: uniform over the non-terminal states).
        max_steps : int, optional
            Truncation.
        state_names, action_names : sequence of str, optional
            For people.

        Returns
        -------
        FiniteMDP

        Raises
        ------
        UserError
            Bad shapes, negative or NaN probabilities, rows that do not sum to 1, and
            what the table's own checks refuse (naming the state and action).

        Examples
        --------
        >>> import numpy as np
        >>> P = np.zeros((2, 2, 2)); P[:, 0, 0] = 1; P[:, 1, 1] = 1
        >>> R = np.array([[0.0, 1.0], [0.0, 0.0]])
        >>> mdp = FiniteMDP.from_arrays(P, R, terminal=[1], initial=[1.0, 0.0])
        >>> bool(mdp.terminated[0, 1, 0]), float(mdp.reward[0, 1, 0])
        (True, 1.0)
        """
        P_, R_, allowed_ = _dense_model(P, R, allowed)
        term = _terminal_mask(terminal, P_.shape[0])
        prob, nxt, rew = _successors(P_, R_)
        prob[~allowed_] = 0.0  # a disallowed action: one outcome, never taken
        prob[~allowed_, 0] = 1.0
        # The table's own checks (__post_init__: sums, ranges, rewards) do the rest.
        return cls(
            prob=prob,
            next_state=nxt,
            reward=rew,
            terminated=term[nxt],
            allowed=allowed_,
            initial=_initial_of(initial, term),
            max_steps=max_steps,
            state_names=tuple(state_names) if state_names is not None else None,
            action_names=tuple(action_names) if action_names is not None else None,
        )

    @classmethod
    def from_function(
        cls,
        n_states: int,
        n_actions: int,
        outcomes: Callable[[int, int], Sequence[tuple[float, int, float, bool]]],
        *,
        initial: int | ArrayLike,
        allowed: ArrayLike | None = None,
        max_steps: int | None = None,
        state_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
    ) -> FiniteMDP:
        """Build from a function: ``outcomes(s, a)`` lists what action ``a`` in state
        ``s`` may lead to, as Gymnasium's ``P[s][a]`` does.

        Each outcome is a tuple ``(probability, next_state, reward, terminated)``, in
        the order sampling should draw them. The function is called once for every
        allowed (s, a); a disallowed pair (``allowed``) is not asked about.

        Parameters
        ----------
        n_states, n_actions : int
            S and A (at least 1 each).
        outcomes : callable
            ``outcomes(s, a)``, a sequence of ``(p, s', r, terminated)`` tuples.
        initial : int or array_like, shape (S,)
            The start state, or the start distribution.
        allowed : array_like of bool, shape (S, A), optional
            The action mask (default: every action).
        max_steps : int, optional
            Truncation.
        state_names, action_names : sequence of str, optional
            For people.

        Returns
        -------
        FiniteMDP

        Raises
        ------
        UserError
            A bad size or start, an answer of ``outcomes`` that is not a list of
            4-tuples of numbers, a next state out of range, and what the table's own
            checks refuse (probabilities that do not sum to 1, naming the state and
            action).

        Examples
        --------
        >>> def walk(s, a):                     # a corridor of 4: left or right
        ...     s_next = max(s - 1, 0) if a == 0 else s + 1
        ...     return [(1.0, s_next, 1.0 if s_next == 3 else 0.0, s_next == 3)]
        >>> mdp = FiniteMDP.from_function(4, 2, walk, initial=0, allowed=[[1, 1]] * 3 + [[0, 0]])
        >>> mdp.n_states, mdp.n_outcomes, float(mdp.reward[2, 1, 0])
        (4, 1, 1.0)
        """
        S, A = positive_int("n_states", n_states), positive_int("n_actions", n_actions)
        # (per outcome: probability, next state, reward, terminated; per pair a mask bit)
        affordable(26.0 * S * A, f"a model of {S:,} states x {A:,} actions")
        allowed_ = _mask_of(allowed, S, A)
        prob, nxt, rew, term = _outcome_arrays(_listed_outcomes(outcomes, allowed_), allowed_)
        return cls(
            prob=prob,
            next_state=nxt,
            reward=rew,
            terminated=term,
            allowed=allowed_,
            initial=_start_of(initial, S),
            max_steps=max_steps,
            state_names=tuple(state_names) if state_names is not None else None,
            action_names=tuple(action_names) if action_names is not None else None,
        )


# ------------------------------------------------------- from_arrays, in its steps
def _dense_model(
    P: ArrayLike, R: ArrayLike, allowed: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """P (S, A, S), R as (S, A, S) and the mask, their shapes checked, and P's
    entries: a negative or NaN one would vanish from the packed outcomes unseen."""
    P_ = np.asarray(P, dtype=np.float64)
    if P_.ndim != 3 or P_.shape[0] != P_.shape[2]:
        raise UserError(f"P must have shape (S, A, S), got {P_.shape}")
    S, A, _ = P_.shape
    R_ = np.asarray(R, dtype=np.float64)
    if R_.shape == (S, A):
        R_ = np.broadcast_to(R_[:, :, None], (S, A, S))
    elif R_.shape != (S, A, S):
        raise UserError(f"R must have shape {(S, A)} or {(S, A, S)}, got {R_.shape}")
    allowed_ = _mask_of(allowed, S, A)
    bad = np.argwhere(~(P_ >= 0).all(axis=2) & allowed_)
    if len(bad):
        s, a = bad[0]
        raise UserError(f"negative or NaN probability at state {s}, action {a}")
    return P_, R_, allowed_


def _terminal_mask(terminal: ArrayLike | None, S: int) -> NDArray[np.bool_]:
    """The terminal states as a mask, from indices or a mask."""
    term = np.zeros(S, bool)
    if terminal is None:
        return term
    t = np.asarray(terminal)
    if t.dtype == bool:
        if t.shape != (S,):
            raise UserError(f"terminal mask must have shape {(S,)}, got {t.shape}")
        return t.copy()
    if not (np.issubdtype(t.dtype, np.integer) or (t.size == 0)):
        raise UserError(
            f"terminal must list state indices (integers) or be a boolean mask, got {t.tolist()!r}"
        )
    idx = t.astype(np.int64).ravel()
    out = idx[(idx < 0) | (idx >= S)]
    if len(out):
        raise UserError(f"terminal state {out[0]} is out of range 0..{S - 1}")
    term[idx] = True
    return term


def _initial_of(initial: ArrayLike | None, term: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The start distribution given, or uniform over the states that are not terminal."""
    if initial is not None:
        return np.asarray(initial, dtype=np.float64)
    if term.all():
        raise UserError("every state is terminal; give an initial distribution")
    return (~term).astype(np.float64) / (~term).sum()


def _successors(
    P: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """(prob, next_state, reward) of shape (S, A, K): the successors of each (s, a)
    in order, without a Python loop over rows (nonzero() lists them row by row, and
    each one's rank in its row is its k). Unused outcomes repeat the first successor
    (a row with none: stay, which is only valid when the action is disallowed)."""
    S, A, _ = P.shape
    s_i, a_i, t_i = np.nonzero(P > 0)
    row = s_i * A + a_i
    counts = np.bincount(row, minlength=S * A)
    K = max(1, int(counts.max()))
    starts = np.cumsum(counts) - counts
    k_i = np.arange(len(row)) - starts[row]
    first = np.repeat(np.arange(S), A)
    has = counts > 0
    first[has] = t_i[starts[has]]
    nxt = np.repeat(first[:, None], K, axis=1)
    prob = np.zeros((S * A, K))
    rew = np.zeros((S * A, K))
    nxt[row, k_i] = t_i
    prob[row, k_i] = P[s_i, a_i, t_i]
    rew[row, k_i] = R[s_i, a_i, t_i]
    return prob.reshape(S, A, K), nxt.reshape(S, A, K), rew.reshape(S, A, K)


# ------------------------------------------------------------- from_function's checks
def _check_max_steps(m: Any) -> None:
    """A UserError unless ``m`` is None or a positive integer (not a bool)."""
    if m is not None:
        positive_int("max_steps", m)


def _mask_of(allowed: ArrayLike | None, S: int, A: int) -> NDArray[np.bool_]:
    """The action mask given (every action where None), its shape checked."""
    mask = np.ones((S, A), bool) if allowed is None else np.asarray(allowed, dtype=bool)
    if mask.shape != (S, A):
        raise UserError(f"allowed must have shape {(S, A)}, got {mask.shape}")
    return mask


def _listed_outcomes(
    outcomes: Any, allowed: NDArray[np.bool_]
) -> dict[tuple[int, int], list[tuple[float, int, float, bool]]]:
    """``outcomes(s, a)`` of every allowed pair, each answer checked."""
    if not callable(outcomes):
        raise UserError(f"outcomes must be a function of (s, a), got {type(outcomes).__name__}")
    S = allowed.shape[0]
    pairs = zip(*(i.tolist() for i in np.nonzero(allowed)), strict=True)  # row by row
    return {(s, a): _outcome_list(outcomes(s, a), s, a, S) for s, a in pairs}


def _outcome_arrays(
    lists: dict[tuple[int, int], list[tuple[float, int, float, bool]]],
    allowed: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """(prob, next_state, reward, terminated) of shape (S, A, K) from the listed outcomes;
    unused outcomes repeat the first next state, and a disallowed pair is one outcome
    that stays put, never taken (as from_arrays makes it)."""
    S, A = allowed.shape
    K = max((len(v) for v in lists.values()), default=1)
    prob, rew = np.zeros((S, A, K)), np.zeros((S, A, K))
    nxt, term = np.repeat(np.arange(S), A * K).reshape(S, A, K), np.zeros((S, A, K), bool)
    prob[~allowed, 0] = 1.0
    for (s, a), listed in lists.items():
        for k, (p, s_next, r, done) in enumerate(listed):
            prob[s, a, k], nxt[s, a, k], rew[s, a, k], term[s, a, k] = p, s_next, r, done
        nxt[s, a, len(listed) :] = listed[0][1]
    return prob, nxt, rew, term


def _outcome_list(listed: Any, s: int, a: int, S: int) -> list[tuple[float, int, float, bool]]:
    """One answer of ``outcomes(s, a)``, checked: a non-empty sequence of
    (probability, next state in range, finite reward, bool) tuples."""
    where = f"outcomes({s}, {a})"
    if isinstance(listed, (str, bytes)) or not isinstance(listed, Sequence) or not listed:
        raise UserError(
            f"{where} must return a non-empty list of (probability, next_state, reward, "
            f"terminated) tuples, got {shown(listed)}"
        )
    checked = []
    for item in listed:
        if isinstance(item, (str, bytes)) or not isinstance(item, Sequence) or len(item) != 4:
            raise UserError(
                f"{where} lists {shown(item)}; each outcome is a tuple "
                "(probability, next_state, reward, terminated)"
            )
        p, s_next, r, done = item
        if not is_integer(s_next):
            raise UserError(f"{where}: next_state must be an integer, got {shown(s_next)}")
        if not 0 <= s_next < S:
            raise UserError(f"{where}: next_state {s_next} is out of range 0..{S - 1}")
        if not all(is_real(v) for v in (p, r)):
            raise UserError(  # (not text that reads as one, nor a bool)
                f"{where}: probability and reward must be numbers, got {shown(p)} and {shown(r)}"
            )
        p_, r_ = float(p), float(r)
        if not (np.isfinite(p_) and p_ >= 0):
            raise UserError(f"{where}: probability must be finite and >= 0, got {p_}")
        if not np.isfinite(r_):
            raise UserError(f"{where}: reward must be finite, got {r_}")
        flag = isinstance(done, (bool, np.bool_, int, np.integer)) and int(done) in (0, 1)
        if not flag:
            raise UserError(f"{where}: terminated must be True or False, got {shown(done)}")
        checked.append((p_, int(s_next), r_, bool(done)))
    return checked


def _start_of(initial: Any, S: int) -> NDArray[np.float64]:
    """A start state as a distribution; a distribution as it is (the table checks it)."""
    if is_integer(initial):
        if not 0 <= initial < S:
            raise UserError(f"initial state {initial} is out of range 0..{S - 1}")
        start = np.zeros(S)
        start[initial] = 1.0
        return start
    start = np.asarray(initial, dtype=np.float64)
    if start.shape != (S,):
        raise UserError(
            f"initial must be a state 0..{S - 1} or a distribution of shape {(S,)}, "
            f"got shape {start.shape}"
        )
    return start
