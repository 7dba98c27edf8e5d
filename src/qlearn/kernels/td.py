"""The temporal-difference episode loop, one for every TD rule (its update and the
rules' units are in ``kernels.rules``), and the same step one at a time.

Randomness comes from two explicit PCG64 streams, passed as state arrays
(``kernels.pcg``): ``env_st`` samples the MDP exactly as Gymnasium's
``categorical_sample`` does (one ``random()`` per reset and per step),
``agent_st`` drives exploration and tie-breaking. Inside, a stream's state lives
in locals and goes back into its array at the end. The kernels release the GIL,
so independent runs go in parallel on threads.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from qlearn.kernels.codes import NO_LIMIT, SPECS, Ending, Rule, ScheduleKind
from qlearn.kernels.greedy import choose, refresh_all
from qlearn.kernels.jit import jit
from qlearn.kernels.model import (
    TERMINATES,
    U,
    bucket_shift,
    draw_outcome,
    record_episode,
    sample,
    start_state,
)
from qlearn.kernels.pcg import advance, as_double, below53, skip, top53
from qlearn.kernels.prefetch import prefetch
from qlearn.kernels.rules import learn
from qlearn.kernels.schedule import ScheduleArgs, value_at


class TDParams(NamedTuple):
    """The hyperparameters as the kernel takes them."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    gamma: float  # -gamma in zero-sum self-play: s' is the opponent's turn
    penalty_threshold: float


class Layout(NamedTuple):
    """How a kernel reads the model, fixed when it is compiled (as the rule is: a
    flag tested inside the loop, never taken, still cost Taxi 0.5 ns of 11.5 a step)."""

    # Read the step table (``model.step_table``) instead of the outcomes.
    steps: bool = False
    # Ask for s''s rows as soon as s' is known (kernels/prefetch.py): worth it where
    # the model does not fit in the caches, a few instructions wasted where it does.
    prefetch: bool = False
    # The world changes: from step ``change_at`` of the call on, it is ``after`` (a
    # maze whose wall moves). Read from the outcomes, never prefetched.
    switch: bool = False


def _make_train(rule: Rule, layout: Layout) -> Any:
    """The episode loop compiled for one TD rule and layout: both are constants
    inside, so each kernel keeps only its own branches."""
    double = SPECS[rule].tables == 2
    compact = layout.steps
    prefetching = layout.prefetch
    switching = layout.switch
    sarsa = SPECS[rule].picks_next

    # Longer than a screen on purpose: the streams' states live in locals across the
    # whole loop (in arrays they were stored and reloaded around every write to Q), and
    # the helpers and the update (rules.learn) are inlined, so LLVM sees one loop; with
    # the helpers left as calls, a Taxi step took 36 ns instead of 13 (measured).
    @jit
    def train(  # type: ignore[no-untyped-def]
        model, after, change_at, steps, params, Q, cache, first_episode, env_st, agent_st, log
    ):
        """Run ``len(log.returns)`` episodes of TD learning on ``model`` (a FlatMDP),
        updating Q in place; returns the total steps. ``steps`` is the model's
        ``step_table`` where the layout reads it (else NO_STEPS: never read). Where
        the layout switches, the world is ``after`` from this call's step
        ``change_at`` on (else ``after`` is never read).

        Q has shape (1, S*A), or (2, S*A) for Double Q-learning. Schedules are
        evaluated at the global episode index ``first_episode + i``. ``cache``
        (``greedy.greedy_cache``) is scratch space: every state's greedy scan,
        kept true through each update (the same numbers as scanning, faster).

        Each step's update is ``rules.learn`` with this kernel's rule (the rule's
        unit, ``rules.bootstrap``, is the only thing that differs between kernels):
            target = r + gamma * v(s')   (v(s') = 0 when s' terminates; truncation
            bootstraps), Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)].
        Agent draws per step: two for the epsilon-greedy choice; Double Q draws
        one more for its coin and, unless s' terminates, one for its argmax. The
        environment draws one per reset and one per step (a deterministic step
        only advances its stream).
        """
        A = U(model.n_actions)
        allowed = model.allowed
        gamma = params.gamma
        threshold = params.penalty_threshold
        limit = model.max_steps if model.max_steps > 0 else NO_LIMIT
        # One outcome an action: no step's draw can matter, so none is computed; the
        # episode's length counts them and the next reset skips them at once (pcg.skip).
        one_outcome = model.prob.shape[1] == 1 and after.prob.shape[1] == 1
        refresh_all(Q, A, allowed, double, cache)
        e_hi, e_lo, e_inc_hi, e_inc_lo = env_st[0], env_st[1], env_st[2], env_st[3]
        a_hi, a_lo, a_inc_hi, a_inc_lo = agent_st[0], agent_st[1], agent_st[2], agent_st[3]
        shift = bucket_shift(model)
        constant = params.alpha.kind == ScheduleKind.CONSTANT
        constant &= params.epsilon.kind == ScheduleKind.CONSTANT
        alpha = value_at(params.alpha, first_episode)
        epsilon = value_at(params.epsilon, first_episode)
        below = below53(epsilon)
        skipped = 0
        total = 0
        for i in range(log.returns.shape[0]):
            e = first_episode + i
            if not constant:
                alpha = value_at(params.alpha, e)
                epsilon = value_at(params.epsilon, e)
                below = below53(epsilon)
            # the skipped draws and the reset's own in one jump: a short wait at each reset
            e_hi, e_lo = skip(e_hi, e_lo, e_inc_hi, e_inc_lo, skipped + 1)
            world = model
            if switching and total >= change_at:
                world = after
            s = start_state(world, top53(e_hi, e_lo), shift)
            G = 0.0
            n_penalties = 0
            t = 0
            a = U(0)
            while True:
                if not sarsa or t == 0:  # SARSA's a was picked in the last step
                    rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                    a, a_hi, a_lo = choose(Q, s, A, allowed, double, below, rng, cache)
                sa = s * A + a
                if switching and total + t >= change_at:
                    world = after
                k, e_hi, e_lo = draw_outcome(
                    world, sa, one_outcome, (e_hi, e_lo, e_inc_hi, e_inc_lo)
                )
                if compact:
                    step = steps[sa, 0]
                    s_next = U(step.next_state & ~TERMINATES)
                    r = np.float64(step.reward)
                    terminated = step.next_state >= TERMINATES
                else:
                    s_next = U(world.next_state[sa, k])
                    r = world.reward[sa, k]
                    terminated = world.terminated[sa, k]
                base_next = s_next * A
                if prefetching:  # (s''s Q row too: measured, no gain)
                    if compact:  # a line holds 8 records: each line of the row once
                        b = U(0)
                        while b < A:
                            prefetch(steps, base_next + b, U(0))
                            b += U(8)
                        prefetch(steps, base_next + A - U(1), U(0))  # (a row's end may cross)
                    else:
                        for b in range(A):
                            prefetch(model.prob, base_next + U(b), U(0))
                t += 1
                a_next = U(0)
                if sarsa and not terminated:  # SARSA picks a' before the update
                    rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                    a_next, a_hi, a_lo = choose(Q, s_next, A, allowed, double, below, rng, cache)
                rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                a_hi, a_lo = learn(
                    rule, Q, cache, A, allowed, s, a, r, s_next, a_next, terminated, gamma,
                    alpha, epsilon, rng,
                )  # fmt: skip
                G += r
                n_penalties += r <= threshold
                if terminated or t >= limit:
                    break
                a = a_next  # (SARSA's; the others choose at the top)
                s = s_next
            if one_outcome:
                skipped = t  # a draw a step, none of them computed
            ending = Ending.TERMINATED if terminated else Ending.TRUNCATED
            record_episode(log, i, G, t, n_penalties, ending)
            total += t
        e_hi, e_lo = skip(e_hi, e_lo, e_inc_hi, e_inc_lo, skipped)
        env_st[0], env_st[1] = e_hi, e_lo
        agent_st[0], agent_st[1] = a_hi, a_lo
        return total

    return train


# One kernel per rule and layout; each is compiled on first use and cached on disk.
LAYOUTS = (
    *(Layout(steps, prefetch) for steps in (False, True) for prefetch in (False, True)),
    Layout(switch=True),
)
TRAIN = {(rule, layout): _make_train(rule, layout) for rule in Rule for layout in LAYOUTS}


# The same step, one at a time, for the paths the episode loop does not serve: the
# plain-Python loop on a live env and TrainingRun's single updates. Each call reads
# and writes a stream's state in its array (``pcg.pcg_state``).


@jit
def act_step(Q, cache, A, allowed, s, double, epsilon, agent_st):  # type: ignore[no-untyped-def]
    """The episode loop's epsilon-greedy choice in state s (``greedy.choose``)."""
    rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
    a, agent_st[0], agent_st[1] = choose(
        Q, U(s), U(A), allowed, double, below53(epsilon), rng, cache
    )
    return a


@jit
def learn_step(  # type: ignore[no-untyped-def]
    rule, Q, cache, A, allowed, s, a, r, s_next, a_next, terminated, gamma, alpha, epsilon, agent_st
):
    """The episode loop's update (``rules.learn``) of one transition (s, a, r, s', a')."""
    rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
    agent_st[0], agent_st[1] = learn(
        rule, Q, cache, U(A), allowed, U(s), U(a), r, U(s_next), U(a_next), terminated, gamma,
        alpha, epsilon, rng,
    )  # fmt: skip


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
