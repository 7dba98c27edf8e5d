"""FiniteMDP builders and their refusals."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn import FiniteMDP, UserError
from qlearn.mdp import outcome_table


def test_from_arrays_compresses_outcomes_and_keeps_order():
    P = np.zeros((3, 2, 3))
    P[0, 0] = [0.0, 0.3, 0.7]
    P[0, 1, 0] = 1.0
    P[1, :, 2] = 1.0
    P[2, :, 2] = 1.0
    R = np.arange(18, dtype=float).reshape(3, 2, 3)
    mdp = FiniteMDP.from_arrays(P, R, terminal=[2], initial=[1, 0, 0], max_steps=7)
    assert mdp.n_outcomes == 2
    assert list(mdp.next_state[0, 0]) == [1, 2]
    assert list(mdp.prob[0, 0]) == [0.3, 0.7]
    assert list(mdp.reward[0, 0]) == [R[0, 0, 1], R[0, 0, 2]]
    assert list(mdp.terminated[0, 0]) == [False, True]
    assert mdp.max_steps == 7
    assert not mdp.prob.flags.writeable


def test_default_initial_is_uniform_over_non_terminal():
    P = np.zeros((3, 1, 3))
    P[:, 0, 2] = 1.0
    mdp = FiniteMDP.from_arrays(P, np.zeros((3, 1)), terminal=[2])
    assert list(mdp.initial) == [0.5, 0.5, 0.0]


@pytest.mark.parametrize(
    "change,message",
    [
        (lambda P, R: P.__setitem__((1, 0, 0), 0.5), r"state 1, action 0 sum to 1.5, not 1"),
        (
            lambda P, R: P.__setitem__((1, 1, 1), -0.5),
            "negative or NaN probability at state 1, action 1",
        ),
        (lambda P, R: R.__setitem__((0, 1), np.inf), "non-finite reward at state 0, action 1"),
        (
            lambda P, R: P.__setitem__((0, 0, slice(None)), 0),
            r"state 0, action 0 sum to 0.0, not 1 \(mask the action with allowed=",
        ),
    ],
)
def test_from_arrays_names_the_bad_pair(change, message):
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    R = np.zeros((2, 2))
    change(P, R)
    with pytest.raises(UserError, match=message):
        FiniteMDP.from_arrays(P, R)


def _two_state_P():
    P = np.zeros((2, 1, 2))
    P[:, 0, 1] = 1
    return P


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"R": np.zeros(3)}, "R must have shape"),
        ({"terminal": [5]}, "terminal state 5 is out of range"),
        ({"initial": [0.5, 0.2]}, "initial distribution"),
        ({"allowed": [[True], [False]]}, "state 1 can be reached .* no allowed action"),
        ({"max_steps": 0}, "max_steps"),
    ],
)
def test_from_arrays_refuses_shapes_ranges_and_masks(kwargs, message):
    kwargs = {"R": np.zeros((2, 1)), **kwargs}
    with pytest.raises(UserError, match=message):
        FiniteMDP.from_arrays(_two_state_P(), kwargs.pop("R"), **kwargs)


def test_constructor_refuses_next_states_out_of_range():
    mdp = FiniteMDP.from_arrays(_two_state_P(), np.zeros((2, 1)))
    with pytest.raises(UserError, match=r"next state 9 at state 0, action 0 is out of range"):
        FiniteMDP(
            mdp.prob,
            np.full_like(mdp.next_state, 9),
            mdp.reward,
            mdp.terminated,
            mdp.allowed,
            mdp.initial,
        )


def test_flat_view_is_the_kernels_layout(taxi):
    flat = taxi.flat
    assert flat.prob.shape == (500 * 6, 1) and flat.allowed.shape == (3000,)
    assert flat.next_state[6 * 17 + 2, 0] == taxi.next_state[17, 2, 0]
    assert flat.max_steps == 200 and flat.initial_cdf[-1] == pytest.approx(1.0)
    assert taxi.flat is flat  # built once


def test_outcomes_are_one_packed_table_whose_fields_are_the_arrays(taxi):
    """prob, next_state, reward and terminated are views of one (S, A, K) table of 25-byte
    records: the same bytes as four arrays, no copy, read-only, the kernels' rows too."""
    t = taxi.outcomes
    assert t.shape == taxi.prob.shape and t.itemsize == 25 and not t.flags.writeable
    for name in ("prob", "next_state", "reward", "terminated"):
        a = getattr(taxi, name)
        assert a.base is t and np.shares_memory(a, t) and not a.flags.writeable
        assert np.shares_memory(getattr(taxi.flat, name), t)  # the kernels' (S*A, K) rows
    separate = sum(getattr(taxi, n).nbytes for n in ("prob", "next_state", "reward", "terminated"))
    assert t.nbytes == separate  # no padding: no more bytes than four separate arrays
    assert taxi.next_state.dtype == np.int64 and taxi.reward.dtype == np.float64
    with pytest.raises(ValueError, match="read-only"):
        taxi.reward[0, 0, 0] = 1.0


def test_a_builder_fills_the_table_and_the_mdp_keeps_it_without_a_copy(taxi):
    t = outcome_table(2, 1, 2)
    t["prob"] = 0.5
    t["next_state"] = [[[0, 1]], [[1, 1]]]
    t["reward"] = [[[1.0, 2.0]], [[0.0, 0.0]]]
    mdp = FiniteMDP(
        t["prob"],
        t["next_state"],
        t["reward"],
        t["terminated"],
        np.ones((2, 1), bool),
        np.array([1.0, 0.0]),
        max_steps=5,
    )
    assert mdp.outcomes is t and not t.flags.writeable
    assert dataclasses.replace(mdp, max_steps=9).outcomes is t  # shared, not copied
    # Arrays from anywhere else are packed into a new table, values and dtypes kept.
    copy = FiniteMDP(
        taxi.prob.copy(),
        taxi.next_state.astype(np.int32),
        taxi.reward.copy(),
        taxi.terminated.copy(),
        taxi.allowed,
        taxi.initial,
    )
    assert copy.outcomes is not taxi.outcomes and np.array_equal(copy.outcomes, taxi.outcomes)
    assert copy.next_state.dtype == np.int64
    # A view of some other table's field (here a reordered one) is not taken for the table.
    other = np.zeros(
        (2, 1, 2), [("reward", "f8"), ("prob", "f8"), ("next_state", "i8"), ("terminated", "?")]
    )
    other["prob"] = 0.5
    mixed = FiniteMDP(
        other["prob"],
        other["next_state"],
        other["reward"],
        other["terminated"],
        np.ones((2, 1), bool),
        np.array([1.0, 0.0]),
    )
    assert mixed.outcomes.base is None and mixed.outcomes.dtype == t.dtype


def test_masked_action_may_have_empty_row():
    P = np.zeros((2, 2, 2))
    P[:, 0, 1] = 1.0
    mdp = FiniteMDP.from_arrays(P, np.zeros((2, 2)), allowed=[[True, False], [True, False]])
    assert not mdp.allowed[:, 1].any()


def test_taxi_reachable_states(taxi):
    assert taxi.reachable().sum() == 400
    assert taxi.best_terminal_reward() == 20.0


def _chain(s, a):
    """Tutorial 4's chain: 'on' moves right with probability 0.9 (else stays), 'stay'
    stays; entering state 3 pays 1 and ends the episode."""
    if a == 1:
        return [(1.0, s, 0.0, False)]
    nxt = s + 1
    return [(0.9, nxt, float(nxt == 3), nxt == 3), (0.1, s, 0.0, False)]


def test_from_function_equals_from_arrays():
    P = np.zeros((4, 2, 4))
    R = np.zeros((4, 2, 4))
    for s in range(3):
        P[s, 0, s + 1], P[s, 0, s] = 0.9, 0.1
        P[s, 1, s] = 1.0
    P[3, :, 3] = 1.0
    R[2, 0, 3] = 1.0
    allowed = np.ones((4, 2), bool)
    allowed[3] = False
    by_arrays = FiniteMDP.from_arrays(P, R, terminal=[3], allowed=allowed, initial=[1, 0, 0, 0])
    by_function = FiniteMDP.from_function(4, 2, _chain, initial=0, allowed=allowed)
    plan_a = qlearn.value_iteration(by_arrays, 0.9, tol=1e-12)
    plan_f = qlearn.value_iteration(by_function, 0.9, tol=1e-12)
    np.testing.assert_allclose(plan_f.V, plan_a.V, atol=1e-12)
    # V(2) = 0.9 * 1 + 0.1 * 0.9 * V(2): the closed form of one state's geometric stay
    assert plan_f.V[2] == pytest.approx(0.9 / (1 - 0.09))
    assert by_function.prob[0, 0].tolist() == [0.9, 0.1]  # outcomes in the listed order


def test_from_function_reads_a_gymnasium_p_table_as_from_gymnasium_does():
    env = gym.make("FrozenLake-v1")
    u = env.unwrapped
    built = FiniteMDP.from_function(16, 4, lambda s, a: u.P[s][a], initial=u.initial_state_distrib)
    ref = qlearn.from_gymnasium("FrozenLake-v1")
    for name in ("prob", "next_state", "reward", "terminated", "initial"):
        np.testing.assert_array_equal(getattr(built, name), getattr(ref, name), err_msg=name)


def test_from_function_never_asks_about_a_disallowed_pair():
    asked = []

    def outcomes(s, a):
        asked.append((s, a))
        return [(1.0, 1, 1.0, True)]

    mdp = FiniteMDP.from_function(2, 2, outcomes, initial=0, allowed=[[True, False], [0, 0]])
    assert asked == [(0, 0)]
    assert not mdp.allowed[0, 1] and mdp.prob[0, 1, 0] == 1.0
