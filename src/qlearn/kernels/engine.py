"""The one episode engine: every kernel learner's loop over episodes and steps,
written once, with a world and a learner plugged in.

The engine owns what every learner's loop shares: the two random streams (their
states in locals for the whole call, written back at its end), the schedules
(evaluated once where both are constant), the time limit and a step budget, the
skipped draws of a model whose actions each have one outcome, and the episode log.
What differs is plugged in as compiled units, inlined into the loop (a unit left as
a call cost Taxi's step 36 ns instead of 13), each kernel compiled for one world
and one learner:

- a ``WorldUnits`` (``flat_world``: a FlatMDP read by its outcomes or its step table,
  prefetched or not, switching to another model mid-run; ``kernels.classic``:
  Mountain Car and CartPole) says how an episode starts and how a step goes;
- a ``LearnerUnits`` (``kernels.td``: the four one-step rules; ``kernels.nstep``;
  ``kernels.traces``; ``kernels.dyna``; ``kernels.linear``) says what it does when
  the call starts, when an episode starts (its first action) and after each step
  (its update, and the next action).

A kernel is ``make_engine(world, learner, fixed)`` (``kernel_for`` picks ``fixed``
from the learner's parameters), called as
``kernel(W, L, first_episode, env_st, agent_st, log, step_budget)``: ``W`` and ``L``
the world's and the learner's arrays (tuples; ``L[0]`` the learner's parameters,
with its ``alpha`` and ``epsilon`` schedules and ``penalty_threshold``). It runs up
to ``len(log.returns)`` episodes, or (a ``budgeted`` learner) until ``step_budget``
steps, the episode then cut logged as truncated (the others take NO_LIMIT), and
returns (steps, episodes).

The units' signatures (``rng`` = (hi, lo, inc_hi, inc_lo), a stream; the hi, lo
returned are its state after the unit's draws)::

    world.setup(W) -> (A, one_outcome, ws)     once: how many actions (a uint64),
                                               whether no step draws a number, and
                                               what its resets read (its own tuple)
    world.limit(W, total) -> int               this episode's time limit
    world.reset(W, ws, total, skipped, env_st, rng) -> (s, hi, lo)
    world.step(W, A, s, a, clock, one_outcome, env_st, rng) -> (s', r, terminated, hi, lo)
    learner.prepare(L, A)                      once, before the first episode
    learner.start(L, s)                        an episode starts in s
    learner.act(L, A, s, epsilon, below, rng) -> (a, hi, lo)   the action in s
    learner.step(L, A, t, s, a, r, s', terminated, ended, alpha, epsilon, below, rng)
                                           -> (a', hi, lo)

A learner whose step picks the next action (``picks_in_step``: SARSA, which
bootstraps from it; the traces, which cut on it) has ``act`` called at an
episode's first step only; the others' step returns a' = 0 and ``act`` is called
at the top of every step (the same draws, in the same order, and Taxi's step
3% faster than a choice at the end of the step).

``total`` counts this call's steps before the episode, ``clock`` before the step;
``t`` is the step's index in its episode (0 first); ``A`` is the world's, one
value for both sides, so s * A + a is computed once a step (the learner's own A,
equal but not known to be, cost Taxi 3%); ``ended``: the episode ends at
this step (terminated, or cut by its limit or the budget). ``below`` is epsilon as
the draws compare it (``pcg.below53``).
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np

from qlearn.kernels.codes import NO_LIMIT, Ending, ScheduleKind
from qlearn.kernels.jit import U, inline, jit
from qlearn.kernels.model import (
    TERMINATES,
    bucket_shift,
    draw_outcome,
    record_episode,
    start_state,
)
from qlearn.kernels.pcg import below53, skip, top53
from qlearn.kernels.prefetch import prefetch
from qlearn.kernels.schedule import value_at


class WorldUnits(NamedTuple):
    """How a world's episodes start and its steps go: four compiled units."""

    setup: Any
    limit: Any
    reset: Any
    step: Any


class LearnerUnits(NamedTuple):
    """What a learner does at the call's start, an episode's, to act and after each
    step: four compiled units, whether its step picks the next action, and whether
    it trains for a budget of steps (Dyna's ``steps=``; for the others the budget
    is compiled out: its test at each episode cost Taxi's step 2.5%)."""

    prepare: Any
    start: Any
    act: Any
    step: Any
    picks_in_step: bool
    budgeted: bool = False


class Layout(NamedTuple):
    """How a kernel reads a FlatMDP, fixed when it is compiled (as the rule is: a
    flag tested inside the loop, never taken, still cost Taxi 0.5 ns of 11.5 a step)."""

    # Read the step table (``model.step_table``) instead of the outcomes.
    steps: bool = False
    # Ask for s''s rows as soon as s' is known (kernels/prefetch.py): worth it where
    # the model does not fit in the caches, a few instructions wasted where it does.
    prefetch: bool = False
    # The world changes: from step ``change_at`` of the call on, it is ``after`` (a
    # maze whose wall moves). Read from the outcomes, never prefetched.
    switch: bool = False


@functools.cache
def flat_world(layout: Layout) -> WorldUnits:
    """The world of a FlatMDP, W = (model, after, change_at, steps): ``after`` from the
    call's step ``change_at`` on (read only where the layout switches), ``steps`` the
    model's ``step_table`` where the layout reads it (else never read). Its draws are
    Gymnasium's: one ``random()`` a reset and a step.

    Examples
    --------
    >>> flat_world(Layout()) is flat_world(Layout())
    True
    """
    compact, prefetching, switching = layout.steps, layout.prefetch, layout.switch

    @inline
    def setup(W):  # type: ignore[no-untyped-def]
        # One outcome an action: no step's draw can matter, so none is computed; the
        # episode's length counts them and the next reset skips them at once (pcg.skip).
        one_outcome = W[0].prob.shape[1] == 1 and W[1].prob.shape[1] == 1
        return U(W[0].n_actions), one_outcome, (bucket_shift(W[0]), bucket_shift(W[1]))

    @inline
    def limit(W, total):  # type: ignore[no-untyped-def]
        world = W[1] if switching and total >= W[2] else W[0]
        return world.max_steps if world.max_steps > 0 else NO_LIMIT

    @inline
    def reset(W, ws, total, skipped, env_st, rng):  # type: ignore[no-untyped-def]
        later = switching and total >= W[2]
        world, shift = (W[1], ws[1]) if later else (W[0], ws[0])
        # the skipped draws and the reset's own in one jump: a short wait at each reset
        hi, lo = skip(rng[0], rng[1], rng[2], rng[3], skipped + 1)
        return start_state(world, top53(hi, lo), shift), hi, lo

    @inline
    def step(W, A, s, a, clock, one_outcome, env_st, rng):  # type: ignore[no-untyped-def]
        model, steps = W[0], W[3]
        world = W[1] if switching and clock >= W[2] else model
        sa = s * A + a
        k, hi, lo = draw_outcome(world, sa, one_outcome, rng)
        if compact:
            record = steps[sa, 0]
            s_next = U(record.next_state & ~TERMINATES)
            r = np.float64(record.reward)
            terminated = record.next_state >= TERMINATES
        else:
            s_next = U(world.next_state[sa, k])
            r = world.reward[sa, k]
            terminated = world.terminated[sa, k]
        if prefetching:  # (s''s Q row too: measured, no gain)
            base = s_next * A
            if compact:  # a line holds 8 records: each line of the row once
                b = U(0)
                while b < A:
                    prefetch(steps, base + b, U(0))
                    b += U(8)
                prefetch(steps, base + A - U(1), U(0))  # (a row's end may cross)
            else:
                for b in range(A):
                    prefetch(model.prob, base + U(b), U(0))
        return s_next, r, terminated, hi, lo

    return WorldUnits(setup, limit, reset, step)


def fixed_schedules(params: Any) -> bool:
    """Whether neither of ``params``' schedules (``alpha``, ``epsilon``) moves: the
    kernel for them holds both fixed (``make_engine``'s ``fixed``).

    Examples
    --------
    >>> from qlearn.kernels.schedule import ScheduleArgs
    >>> from qlearn.kernels.td import TDParams
    >>> fixed_schedules(TDParams(ScheduleArgs(0, .1, .1, 0), ScheduleArgs(0, .1, .1, 0), .9, 0))
    True
    """
    return bool(params.alpha.kind == ScheduleKind.CONSTANT) and bool(
        params.epsilon.kind == ScheduleKind.CONSTANT
    )


@functools.cache
def make_engine(world: WorldUnits, learner: LearnerUnits, fixed: bool) -> Any:
    """The episode loop compiled for one world, one learner and whether the schedules
    are fixed (module docstring); made once, compiled at its first call.

    Parameters
    ----------
    world : WorldUnits
    learner : LearnerUnits
    fixed : bool
        Neither schedule moves (``fixed_schedules``): alpha and epsilon are held
        in registers for the whole call, 3% of Taxi's step, where a test at each
        episode kept them in memory. A kernel of its own, not a branch, as the
        copy of the loop would double what every kernel takes to compile.

    Returns
    -------
    numba dispatcher
        ``kernel(W, L, first_episode, env_st, agent_st, log, step_budget)``.

    Examples
    --------
    >>> from qlearn.kernels.td import td_learner
    >>> from qlearn.kernels.codes import Rule
    >>> kernel = make_engine(flat_world(Layout()), td_learner(Rule.Q_LEARNING), True)
    >>> kernel is make_engine(flat_world(Layout()), td_learner(Rule.Q_LEARNING), True)
    True
    """
    setup, limit_of, reset, world_step = world
    prepare, start, act, learner_step, picks_in_step, budgeted = learner

    # Longer than a screen on purpose: the streams' states live in locals across the
    # whole loop (in arrays they were stored and reloaded around every write to Q),
    # and the units are inlined, so LLVM sees one loop.
    @jit
    def run(W, L, first_episode, env_st, agent_st, log, step_budget):  # type: ignore[no-untyped-def]
        params = L[0]
        threshold = params.penalty_threshold
        A, one_outcome, ws = setup(W)
        prepare(L, A)
        e_hi, e_lo, e_inc_hi, e_inc_lo = env_st[0], env_st[1], env_st[2], env_st[3]
        a_hi, a_lo, a_inc_hi, a_inc_lo = agent_st[0], agent_st[1], agent_st[2], agent_st[3]
        if fixed and not (
            params.alpha.kind == ScheduleKind.CONSTANT
            and params.epsilon.kind == ScheduleKind.CONSTANT
        ):
            raise ValueError("a kernel for fixed schedules was given moving ones")
        if not budgeted and step_budget != NO_LIMIT:
            raise ValueError("this learner's kernel has no step budget")
        alpha = value_at(params.alpha, first_episode)
        epsilon = value_at(params.epsilon, first_episode)
        below = below53(epsilon)
        skipped = 0
        total = 0
        done = 0
        for i in range(log.returns.shape[0]):
            if budgeted and total >= step_budget:
                break
            if not fixed:
                alpha = value_at(params.alpha, first_episode + i)
                epsilon = value_at(params.epsilon, first_episode + i)
                below = below53(epsilon)
            env = (e_hi, e_lo, e_inc_hi, e_inc_lo)
            s, e_hi, e_lo = reset(W, ws, total, skipped, env_st, env)
            limit = limit_of(W, total)
            if budgeted:
                limit = min(limit, step_budget - total)
            start(L, s)
            G = 0.0
            n_penalties = 0
            t = 0
            a = U(0)
            while True:
                if not picks_in_step or t == 0:
                    rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                    a, a_hi, a_lo = act(L, A, s, epsilon, below, rng)
                env = (e_hi, e_lo, e_inc_hi, e_inc_lo)
                s_next, r, terminated, e_hi, e_lo = world_step(
                    W, A, s, a, total + t, one_outcome, env_st, env
                )
                t += 1
                ended = terminated or t >= limit
                rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                a, a_hi, a_lo = learner_step(
                    L, A, t - 1, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng
                )
                G += r
                n_penalties += r <= threshold
                if terminated or t >= limit:  # (ended, written out: measured faster)
                    break
                s = s_next
            if one_outcome:
                skipped = t  # a draw a step, none of them computed
            ending = Ending.TERMINATED if terminated else Ending.TRUNCATED
            record_episode(log, i, G, t, n_penalties, ending)
            total += t
            done += 1
        e_hi, e_lo = skip(e_hi, e_lo, e_inc_hi, e_inc_lo, skipped)
        env_st[0], env_st[1] = e_hi, e_lo
        agent_st[0], agent_st[1] = a_hi, a_lo
        return total, done

    return run


def kernel_for(world: WorldUnits, learner: LearnerUnits, params: Any) -> Any:
    """``make_engine`` for a world, a learner and its parameters' schedules.

    Parameters
    ----------
    world : WorldUnits
    learner : LearnerUnits
    params : NamedTuple
        The learner's, with its ``alpha`` and ``epsilon`` schedules.

    Returns
    -------
    numba dispatcher

    Examples
    --------
    >>> from qlearn.kernels.td import TDParams, td_learner
    >>> from qlearn.kernels.codes import Rule
    >>> from qlearn.kernels.schedule import ScheduleArgs
    >>> moving = TDParams(ScheduleArgs(1, 1.0, 0.1, 100), ScheduleArgs(0, .1, .1, 0), .9, 0)
    >>> world, learner = flat_world(Layout()), td_learner(Rule.SARSA)
    >>> kernel_for(world, learner, moving) is make_engine(world, learner, False)
    True
    """
    return make_engine(world, learner, fixed_schedules(params))


class StepUnits(NamedTuple):
    """A learner's units compiled to be called one at a time, from Python: the
    plain-Python loop on a live env and a web run's single steps make the kernel's
    choices and updates from the same draws (``step_by_step``)."""

    prepare: Any  # (L, A)
    start: Any  # (L, s)
    act: Any  # (L, A, s, epsilon, agent_st) -> a
    step: Any  # (L, A, t, s, a, r, s', terminated, ended, alpha, epsilon, agent_st) -> a'


@functools.cache
def step_by_step(units: LearnerUnits) -> StepUnits:
    """``units`` compiled one at a time: each call reads the agent's stream from its
    state array (``pcg.pcg_state``) and writes it back.

    Parameters
    ----------
    units : LearnerUnits

    Returns
    -------
    StepUnits

    Examples
    --------
    >>> from qlearn.kernels.td import td_learner
    >>> from qlearn.kernels.codes import Rule
    >>> step_by_step(td_learner(Rule.SARSA)) is step_by_step(td_learner(Rule.SARSA))
    True
    """
    prepare, start, act, learner_step = units.prepare, units.start, units.act, units.step

    @jit
    def prepare_one(L, A):  # type: ignore[no-untyped-def]
        prepare(L, U(A))

    @jit
    def start_one(L, s):  # type: ignore[no-untyped-def]
        start(L, U(s))

    @jit
    def act_one(L, A, s, epsilon, agent_st):  # type: ignore[no-untyped-def]
        rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
        a, agent_st[0], agent_st[1] = act(L, U(A), U(s), epsilon, below53(epsilon), rng)
        return a

    @jit
    def step_one(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, agent_st):  # type: ignore[no-untyped-def]
        rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
        a_next, agent_st[0], agent_st[1] = learner_step(
            L, U(A), t, U(s), U(a), r, U(s_next), terminated, ended, alpha, epsilon,
            below53(epsilon), rng,
        )  # fmt: skip
        return a_next

    return StepUnits(prepare_one, start_one, act_one, step_one)
