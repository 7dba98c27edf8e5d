"""The learned model, the priority queue and the planners of kernels/dyna.py, on
fixtures of two or three states whose answers are worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from qlearn.kernels.dyna import (
    EDGES_FULL,
    HEAP_SIZE,
    N_EDGES,
    N_SEEN,
    NOW,
    OUTCOMES_FULL,
    RECORDED,
    UPDATES,
    DynaParams,
    Planner,
    dyna_step,
    grown,
    learned_model,
    observe,
    pop,
    push,
)
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.td import refresh_step

ALL = np.ones(3 * 2, bool)  # 3 states x 2 actions, all allowed


def _observe(m, s, a, r, s_next, terminated=False, plus=False, last_only=False):
    return observe(m, 2, ALL, s, a, r, s_next, terminated, plus, last_only)


def test_the_model_counts_each_outcome_and_lists_what_was_tried():
    m = learned_model(3, 2, K=2)
    assert _observe(m, 0, 1, 0.5, 2) == RECORDED
    assert _observe(m, 0, 1, 0.5, 2) == RECORDED  # the same outcome: counted, not added
    assert _observe(m, 0, 1, -1.0, 1) == RECORDED  # a second outcome of (0, 1)
    sa = 0 * 2 + 1
    assert m.n_outcomes[sa] == 2 and m.counts[sa, :2].tolist() == [2, 1]
    assert m.next_state[sa, :2].tolist() == [2, 1] and m.reward[sa, :2].tolist() == [0.5, -1.0]
    assert m.counters[NOW] == 3 and m.last_tried[sa] == 3
    assert m.counters[N_SEEN] == 1 and m.seen[0] == 0 and m.seen_at[0] == 0
    assert m.n_listed[0] == 1 and m.actions[0, 0] == 1  # only the action tried
    # predecessors: (0, 1) leads to 2 and to 1, one link each
    assert m.counters[N_EDGES] == 2
    assert m.pred_sa[m.pred_head[2]] == sa and m.pred_sa[m.pred_head[1]] == sa


def test_a_full_model_says_so_and_changes_nothing():
    m = learned_model(3, 2, K=1, E=1)
    assert _observe(m, 0, 0, 0.0, 1) == RECORDED
    before = [a.copy() for a in m]
    assert _observe(m, 0, 0, 1.0, 1) == OUTCOMES_FULL  # a second outcome, room for one
    assert _observe(m, 1, 0, 0.0, 2) == EDGES_FULL  # a second link, room for one
    assert all(np.array_equal(a, b) for a, b in zip(m, before, strict=True))
    m = grown(grown(m, True), False)
    assert _observe(m, 0, 0, 1.0, 1) == RECORDED and m.n_outcomes[0] == 2
    assert _observe(m, 1, 0, 0.0, 2) == RECORDED and m.counters[N_EDGES] == 2


def test_the_book_s_model_keeps_the_latest_outcome_only():
    m = learned_model(3, 2, K=1)
    _observe(m, 0, 0, 0.0, 1, last_only=True)
    _observe(m, 0, 0, 1.0, 2, last_only=True)  # the wall moved: (0, 0) now leads to 2
    assert m.n_outcomes[0] == 1 and m.next_state[0, 0] == 2 and m.reward[0, 0] == 1.0
    assert m.counts[0, 0] == 1
    # both links stay, as the companion code's predecessor sets do
    assert m.counters[N_EDGES] == 2


def test_dyna_q_plus_lists_every_allowed_action_of_a_new_state():
    m = learned_model(3, 2)
    _observe(m, 1, 1, 0.0, 2, plus=True)
    assert m.n_listed[1] == 2 and m.actions[1, :2].tolist() == [0, 1]
    assert m.n_outcomes[2] == 0  # (1, 0) untried: it plans as staying put


def test_the_queue_gives_the_highest_priority_first_and_ties_first_come():
    m = learned_model(3, 2)
    for sa, p in ((0, 0.5), (1, 2.0), (2, 0.5), (3, 1.0)):
        push(m, sa, p)
    push(m, 0, 0.25)  # re-queued: the new priority, the back of the line
    order = [pop(m) for _ in range(4)]
    assert order == [1, 3, 2, 0] and m.counters[HEAP_SIZE] == 0
    assert (m.heap_pos == -1).all()


def _chain():
    """0 -a0-> 1 -a0-> 2 (terminal, reward 1); action 1 stays put with reward 0."""
    Q = np.zeros((1, 6))
    cache = greedy_cache(3, 2)
    refresh_step(Q, 2, ALL, False, cache)
    return Q, cache


def _params(planner, n, kappa=0.0, theta=0.0):
    return DynaParams(int(planner), n, kappa, theta, False, 0.9, -10.0)


def test_prioritized_sweeping_backs_the_goal_up_the_chain():
    """Real steps 0 -> 1, then 1 -> 2 (reward 1). Prioritized sweeping makes no update
    from the real step; with alpha 1 and gamma 0.9: the first step's error is 0 (no
    queue); the second queues (1, 0) at |1 - 0| = 1, its update gives Q(1, 0) = 1, and
    its predecessor (0, 0) is queued at |0 + 0.9 * 1 - 0| = 0.9 and updated next: 0.9."""
    m, (Q, cache) = learned_model(3, 2), _chain()
    st = np.array([1, 2, 3, 5], np.uint64)  # a PCG state: sweeping draws nothing
    p = _params(Planner.PRIORITIZED_SWEEPING, 5)
    assert dyna_step(m, p, Q, cache, 2, ALL, 0, 0, 0.0, 1, False, 1.0, 0.1, st) == RECORDED
    assert not Q.any() and m.counters[HEAP_SIZE] == 0
    dyna_step(m, p, Q, cache, 2, ALL, 1, 0, 1.0, 2, True, 1.0, 0.1, st)
    assert Q[0, 2] == 1.0 and Q[0, 0] == pytest.approx(0.9, abs=0)
    assert m.counters[UPDATES] == 2 and m.counters[HEAP_SIZE] == 0
    assert st.tolist() == [1, 2, 3, 5]


def test_dyna_q_plans_from_the_only_pair_it_has_seen():
    """One real step (0, 0) -> 1, reward 1, alpha 0.5: the direct update gives 0.5;
    each of three planning updates draws (0, 0), the only pair seen, and halves the
    rest of the way: 0.75, 0.875, 0.9375."""
    m, (Q, cache) = learned_model(3, 2), _chain()
    st = np.array([1, 2, 3, 5], np.uint64)
    dyna_step(m, _params(Planner.DYNA_Q, 3), Q, cache, 2, ALL, 0, 0, 1.0, 1, False, 0.5, 0.1, st)
    assert Q[0, 0] == 0.9375 and m.counters[UPDATES] == 4


def test_dyna_q_plus_adds_kappa_sqrt_tau_on_planned_rewards():
    """Action 0 only (action 1 not allowed), 0 -> 1 -> 2, rewards 0, alpha 1, gamma
    0.9, kappa 0.5, 50 planning steps a real step. After the first step only (0, 0) is
    seen, tried at NOW = 1: tau 0, no bonus, Q(0, 0) = 0. After the second (NOW = 2),
    (1, 0) has tau 0 and Q(1, 0) = 0.9 max Q(2) = 0, and (0, 0) has tau 1: each plan of
    it gives 0 + 0.5 sqrt(1) + 0.9 Q(1, 0) = 0.5 (drawn among 50: all but surely)."""
    one = np.array([True, False] * 3)
    m, (Q, cache) = learned_model(3, 2), _chain()
    refresh_step(Q, 2, one, False, cache)
    st = np.array([7, 11, 3, 5], np.uint64)
    p = _params(Planner.DYNA_Q_PLUS, 50, kappa=0.5)
    dyna_step(m, p, Q, cache, 2, one, 0, 0, 0.0, 1, False, 1.0, 0.1, st)
    assert Q[0, 0] == 0.0 and m.n_listed[0] == 1
    dyna_step(m, p, Q, cache, 2, one, 1, 0, 0.0, 2, False, 1.0, 0.1, st)
    assert m.counters[NOW] == 2 and m.last_tried[[0, 2]].tolist() == [1, 2]
    assert Q[0, 0] == 0.5 and Q[0, 2] == 0.0
