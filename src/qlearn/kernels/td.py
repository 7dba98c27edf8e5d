"""The temporal-difference learner, one for every TD rule (its update and the rules'
units are in ``kernels.rules``), plugged into the episode engine
(``kernels.engine``), and the model's reset and step one at a time.

Randomness comes from two explicit PCG64 streams, passed as state arrays
(``kernels.pcg``): ``env_st`` samples the MDP exactly as Gymnasium's
``categorical_sample`` does (one ``random()`` per reset and per step),
``agent_st`` drives exploration and tie-breaking. Inside, a stream's state lives
in locals and goes back into its array at the end. The kernels release the GIL,
so independent runs go in parallel on threads.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

from qlearn.kernels.codes import SPECS, Rule
from qlearn.kernels.engine import LearnerUnits
from qlearn.kernels.greedy import choose, refresh_all
from qlearn.kernels.jit import inline, jit
from qlearn.kernels.model import U, bucket_shift, sample, start_state
from qlearn.kernels.pcg import advance, as_double, top53
from qlearn.kernels.rules import learn
from qlearn.kernels.schedule import ScheduleArgs


class TDParams(NamedTuple):
    """The hyperparameters as the kernel takes them."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    gamma: float  # -gamma in zero-sum self-play: s' is the opponent's turn
    penalty_threshold: float


class TDLearner(NamedTuple):
    """A TD learner's arrays as the engine takes them (its ``L``)."""

    params: TDParams
    Q: Any  # (1, S*A), or (2, S*A) for Double Q-learning
    cache: Any  # greedy.greedy_cache: every state's greedy scan, kept true
    allowed: Any  # (S*A,)


@functools.cache
def td_learner(rule: Rule) -> LearnerUnits:
    """The engine's learner for one TD rule: the rule is a constant inside, so each
    kernel keeps only its own branches.

    Each step's update is ``rules.learn`` with the rule (the rule's unit,
    ``rules.bootstrap``, is the only thing that differs between rules):
    target = r + gamma * v(s') (v(s') = 0 when s' terminates; truncation
    bootstraps), Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)]. Agent draws per
    step: two for the epsilon-greedy choice; Double Q draws one more for its coin
    and, unless s' terminates, one for its argmax. A rule that picks a' first
    (SARSA) chooses it before the update; the others choose at the next step.

    Examples
    --------
    >>> td_learner(Rule.SARSA) is td_learner(Rule.SARSA)
    True
    """
    double = SPECS[rule].tables == 2
    picks_next = SPECS[rule].picks_next

    @inline
    def prepare(L, A):  # type: ignore[no-untyped-def]
        refresh_all(L.Q, A, L.allowed, double, L.cache)

    @inline
    def start(L, s):  # type: ignore[no-untyped-def]
        pass

    @inline
    def act(L, A, s, epsilon, below, rng):  # type: ignore[no-untyped-def]
        return choose(L.Q, s, A, L.allowed, double, below, rng, L.cache)

    @inline
    def step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):  # type: ignore[no-untyped-def]
        Q, cache, allowed = L.Q, L.cache, L.allowed
        hi, lo, inc_hi, inc_lo = rng
        a_next = U(0)
        if picks_next and not terminated:  # SARSA's a', before the update
            rng = (hi, lo, inc_hi, inc_lo)
            a_next, hi, lo = choose(Q, s_next, A, allowed, double, below, rng, cache)
        hi, lo = learn(
            rule, Q, cache, A, allowed, s, a, r, s_next, a_next, terminated, L.params.gamma,
            alpha, epsilon, (hi, lo, inc_hi, inc_lo),
        )  # fmt: skip
        return a_next, hi, lo

    return LearnerUnits(prepare, start, act, step, picks_next)


# The model's reset and step one at a time, for TrainingRun's single updates (the
# learner's own, one at a time, are ``engine.step_by_step``'s). Each call reads and
# writes a stream's state in its array (``pcg.pcg_state``).


@jit
def refresh_step(Q, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """Fill the greedy cache from Q, as the episode loop does when it starts."""
    refresh_all(Q, U(A), allowed, double, cache)


@jit
def reset_step(model, env_st):  # type: ignore[no-untyped-def]
    """The episode loop's reset: one draw, the start state it picks."""
    e_hi, e_lo = advance(env_st[0], env_st[1], env_st[2], env_st[3])
    env_st[0], env_st[1] = e_hi, e_lo
    return start_state(model, top53(e_hi, e_lo), bucket_shift(model))


@jit
def env_step(model, s, a, env_st):  # type: ignore[no-untyped-def]
    """The episode loop's step from (s, a): one draw (which a deterministic action
    cannot use), the outcome it picks; returns (s', r, terminated)."""
    sa = U(s) * U(model.n_actions) + U(a)
    e_hi, e_lo = advance(env_st[0], env_st[1], env_st[2], env_st[3])
    env_st[0], env_st[1] = e_hi, e_lo
    k = sample(model.prob, sa, as_double(e_hi, e_lo))
    return model.next_state[sa, k], model.reward[sa, k], model.terminated[sa, k]
