"""The TD rules' units on a two-row fixture, against answers computed by hand (in the
style of rlax's value_learning tests): each unit's v(s'), the shared update, and the
order of the draws that ``learn`` makes."""

from __future__ import annotations

import numpy as np
import pytest

from qlearn.kernels.codes import Rule
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.rules import (
    bootstrap,
    double_q,
    expected_sarsa,
    learn,
    q_learning,
    row_value,
    sarsa,
    td_update,
)
from qlearn.kernels.td import refresh_step

A = np.uint64(3)
BASE_NEXT = np.uint64(3)  # s' = 1: its row starts at 1 * A
# Two states, three actions; in state 1 the third action is not allowed.
ALLOWED = np.array([True, True, True, True, True, False])


def _fixture(rows):
    """The tables Q (tables, S*A) and their greedy cache, filled as the kernel fills it."""
    Q = np.array(rows, dtype=np.float64).reshape(len(rows), -1)
    cache = greedy_cache(2, 3)
    refresh_step(Q, 3, ALLOWED, Q.shape[0] == 2, cache)
    return Q, cache


def _rng(seed=7):
    st = pcg_state(np.random.default_rng(seed))
    return tuple(np.uint64(x) for x in st)


ONE_TABLE = [[[1.0, 3.0, 3.0], [2.0, -1.0, 5.0]]]


@pytest.mark.parametrize(
    "unit,rule,a_next,epsilon,expected",
    [
        (q_learning, Rule.Q_LEARNING, 0, 0.2, 2.0),  # max over the allowed {2, -1}
        (sarsa, Rule.SARSA, 1, 0.2, -1.0),  # the action taken next, a' = 1
        (expected_sarsa, Rule.EXPECTED_SARSA, 0, 0.2, 0.2 * 0.5 + 0.8 * 2.0),
        (expected_sarsa, Rule.EXPECTED_SARSA, 0, 1.0, 0.5),  # uniform: the mean
    ],
)
def test_each_unit_gives_the_value_of_the_next_state(unit, rule, a_next, epsilon, expected):
    Q, cache = _fixture(ONE_TABLE)
    rng = _rng()
    q, allowed = Q[0, 3:], ALLOWED[3:]  # s''s row: the units see only it
    row = (q, q, allowed, 2.0, 2, np.uint64(a_next), epsilon, rng)
    v, hi, lo = unit(*row)
    assert v == pytest.approx(expected, abs=1e-15)
    assert (hi, lo) == rng[:2]  # these rules draw nothing
    assert row_value(rule, *row)[0] == v  # the registry picks the same unit
    table = (Q, 0, BASE_NEXT, A, ALLOWED, cache[1], np.uint64(a_next), epsilon, rng)
    assert bootstrap(rule, *table)[0] == v  # a table hands it the same row and cache


def test_a_row_without_a_table_gets_the_same_values():
    """What the linear learner gives the units: a plain row of A values, every action
    allowed, its max scanned."""
    q = np.array([0.5, 4.0, -2.0])
    every = np.ones(3, bool)
    rng = _rng()
    assert q_learning(q, q, every, q.max(), 3, np.uint64(0), 0.1, rng)[0] == 4.0
    assert sarsa(q, q, every, q.max(), 3, np.uint64(2), 0.1, rng)[0] == -2.0
    v = expected_sarsa(q, q, every, q.max(), 3, np.uint64(0), 0.3, rng)[0]
    assert v == pytest.approx(0.3 * 2.5 / 3 + 0.7 * 4.0, abs=1e-15)


TWO_TABLES = [[[0.0] * 3, [2.0, -1.0, 5.0]], [[0.0] * 3, [4.0, 7.0, 0.0]]]


@pytest.mark.parametrize("table,expected", [(0, 4.0), (1, -1.0)])
def test_double_q_lets_one_table_pick_and_the_other_rate(table, expected):
    # table 0 picks argmax {2, -1} = action 0, rated by table 1: 4; table 1 picks
    # argmax {4, 7} = action 1, rated by table 0: -1. The disallowed 5 is never seen.
    Q, cache = _fixture(TWO_TABLES)
    rng = _rng()
    args = (ALLOWED[3:], 0.0, 2, np.uint64(0), 0.1, rng)
    v, hi, lo = double_q(Q[table, 3:], Q[1 - table, 3:], *args)
    assert v == expected
    table_args = (Q, table, BASE_NEXT, A, ALLOWED, cache[1], np.uint64(0), 0.1, rng)
    assert bootstrap(Rule.DOUBLE_Q, *table_args) == (v, hi, lo)
    assert (hi, lo) != rng[:2]  # its argmax draws once, tie or not


def test_double_q_breaks_a_tie_with_its_one_draw():
    Q, cache = _fixture([[[0.0] * 3, [3.0, 3.0, 9.0]], [[0.0] * 3, [10.0, 20.0, 0.0]]])
    rng = np.random.default_rng(11)
    st = tuple(np.uint64(x) for x in pcg_state(rng))
    u = rng.random()  # the draw the unit makes
    v, _, _ = double_q(Q[0, 3:], Q[1, 3:], ALLOWED[3:], 0.0, 2, np.uint64(0), 0.1, st)
    assert v == [10.0, 20.0][int(u * 2)]


def test_the_update_moves_q_by_alpha_times_the_td_error():
    Q = np.array([[1.0, 2.0]])
    td_update(Q, 0, np.uint64(1), 0.25, 6.0)  # 2 + 0.25 (6 - 2)
    assert Q.tolist() == [[1.0, 3.0]]


@pytest.mark.parametrize("terminated,expected", [(False, 2.5), (True, 2.0)])
def test_learn_is_the_book_update_and_keeps_the_cache_true(terminated, expected):
    # Q-learning from (s=0, a=1, r=1, s'=1), gamma 0.5, alpha 0.5:
    # target 1 + 0.5 * max(2, -1) = 2, Q(0, 1) = 3 + 0.5 (2 - 3) = 2.5;
    # when s' terminates the target is r = 1: 3 + 0.5 (1 - 3) = 2.
    Q, cache = _fixture(ONE_TABLE)
    args = (np.uint64(0), np.uint64(1), 1.0, np.uint64(1), np.uint64(0), terminated)
    learn(Rule.Q_LEARNING, Q, cache, A, ALLOWED, *args, 0.5, 0.5, 0.1, _rng())
    assert Q[0, 1] == expected
    assert (cache[0]["best"], cache[0]["ties"], cache[0]["first"]) == (3.0, 1, 2)


def test_learn_draws_double_qs_coin_first_then_its_argmax():
    Q, cache = _fixture(TWO_TABLES)
    rng = np.random.default_rng(5)
    st = tuple(np.uint64(x) for x in pcg_state(rng))
    coin = rng.random()
    table = 0 if coin < 0.5 else 1
    rng.random()  # the argmax's draw
    after = pcg_state(rng)
    args = (np.uint64(0), np.uint64(0), 0.0, np.uint64(1), np.uint64(0), False)
    hi, lo = learn(Rule.DOUBLE_Q, Q, cache, A, ALLOWED, *args, 1.0, 1.0, 0.1, st)
    assert (hi, lo) == (after[0], after[1])
    assert Q[table, 0] == [4.0, -1.0][table]  # alpha 1, r 0, gamma 1: Q becomes v(s')
    assert Q[1 - table, 0] == 0.0


def test_one_spec_a_rule_and_no_rule_tested_outside_its_unit():
    """kernels.codes.SPECS says, once, what the code around a unit needs (its name,
    whether it picks a' first, how many tables); no module but the units' compares
    rule codes."""
    import re
    from pathlib import Path

    import qlearn
    from qlearn.kernels.codes import SPECS

    assert set(SPECS) == set(Rule)
    assert [s.name for s in SPECS.values()] == list(qlearn.agents.tabular.ALGORITHMS)
    for spec in SPECS.values():
        cls = qlearn.agents.tabular.ALGORITHMS[spec.name]
        assert (cls.rule, cls.n_tables) == (spec.code, spec.tables)
    assert [s.name for s in SPECS.values() if s.picks_next] == ["sarsa"]
    src = Path(qlearn.__file__).parent
    tests = re.compile(r"[!=]= Rule\.|is Rule\.")
    found = [
        str(p.relative_to(src))
        for p in src.rglob("*.py")
        if p.name != "rules.py" and tests.search(p.read_text())
    ]
    assert not found, found


@pytest.mark.parametrize("double", [False, True])
def test_the_dqn_target_is_the_table_units_target_on_their_fixture(double):
    """DQN's ``td_target`` is the torch mirror of the units: over the same next-state
    rows, its DQN target is Q-learning's (the max over the allowed actions) and its
    Double DQN target is Double Q's (one table picks, the other rates), and a
    terminal s' bootstraps nothing in both."""
    torch = pytest.importorskip("torch")
    from qlearn.agents.dqn.learner import td_target

    Q, cache = _fixture(TWO_TABLES if double else ONE_TABLE)
    rng = _rng()
    mask = torch.as_tensor(ALLOWED[3:])[None]
    rows = [torch.as_tensor(Q[t, 3:])[None] for t in range(len(Q))]
    R, d = torch.tensor([1.5], dtype=torch.float64), torch.tensor([0.9], dtype=torch.float64)
    args = (ALLOWED[3:], cache[1]["best"], 2, np.uint64(0), 0.1, rng)
    if double:  # table 0 picks (the online net), table 1 rates (the target net)
        v = double_q(Q[0, 3:], Q[1, 3:], *args)[0]
        y = td_target(R, d, rows[1], rows[0], mask)
        assert v == 4.0  # (the units' own test: argmax {2, -1} = 0, rated 4)
    else:  # one table: the target net's max
        v = q_learning(Q[0, 3:], Q[0, 3:], *args)[0]
        y = td_target(R, d, rows[0], None, mask)
        assert v == 2.0  # (the max over the allowed {2, -1}; the disallowed 5 unseen)
    assert float(y) == 1.5 + 0.9 * v
    ended = td_target(R, torch.zeros(1, dtype=torch.float64), rows[-1], rows[0], mask)
    assert float(ended) == 1.5  # the units' v(s') = 0 where s' terminates
