"""FiniteMDP builders and their refusals."""

import numpy as np
import pytest

from qlearn import FiniteMDP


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
        (lambda P, R: P.__setitem__((1, 0, 0), 0.5), r"P\[1, 0, :\] sums to 1.5"),
        (
            lambda P, R: P.__setitem__((1, 1, 1), -0.5),
            "negative or NaN probability at state 1, action 1",
        ),
        (lambda P, R: R.__setitem__((0, 1), np.inf), "non-finite reward at state 0, action 1"),
        (lambda P, R: P.__setitem__((0, 0, slice(None)), 0), r"P\[0, 0, :\] sums to 0.0.*allowed"),
    ],
)
def test_from_arrays_names_the_bad_pair(change, message):
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    R = np.zeros((2, 2))
    change(P, R)
    with pytest.raises(ValueError, match=message):
        FiniteMDP.from_arrays(P, R)


def test_refusals_of_shapes_ranges_and_masks():
    P = np.zeros((2, 1, 2))
    P[:, 0, 1] = 1
    with pytest.raises(ValueError, match=r"R must have shape"):
        FiniteMDP.from_arrays(P, np.zeros(3))
    with pytest.raises(ValueError, match="terminal state 5 is out of range"):
        FiniteMDP.from_arrays(P, np.zeros((2, 1)), terminal=[5])
    with pytest.raises(ValueError, match="initial distribution"):
        FiniteMDP.from_arrays(P, np.zeros((2, 1)), initial=[0.5, 0.2])
    with pytest.raises(ValueError, match="state 1 can be reached .* no allowed action"):
        FiniteMDP.from_arrays(P, np.zeros((2, 1)), allowed=[[True], [False]])
    with pytest.raises(ValueError, match="max_steps"):
        FiniteMDP.from_arrays(P, np.zeros((2, 1)), max_steps=0)
    mdp = FiniteMDP.from_arrays(P, np.zeros((2, 1)))
    with pytest.raises(ValueError, match=r"next state 9 at state 0, action 0 is out of range"):
        FiniteMDP(mdp.prob, np.full_like(mdp.next_state, 9), mdp.reward, mdp.terminated,
                  mdp.allowed, mdp.initial)  # fmt: skip


def test_masked_action_may_have_empty_row():
    P = np.zeros((2, 2, 2))
    P[:, 0, 1] = 1.0
    mdp = FiniteMDP.from_arrays(P, np.zeros((2, 2)), allowed=[[True, False], [True, False]])
    assert not mdp.allowed[:, 1].any()


@pytest.mark.parametrize(
    "env_id,kwargs,shape,max_steps",
    [
        ("Taxi-v4", {}, (500, 6, 1), 200),
        ("Taxi-v4", {"is_rainy": True}, (500, 6, 3), 200),
        ("FrozenLake-v1", {}, (16, 4, 3), 100),
        ("FrozenLake-v1", {"is_slippery": False}, (16, 4, 1), 100),
        ("FrozenLake-v1", {"map_name": "8x8"}, (64, 4, 3), 100),
        ("FrozenLake8x8-v1", {"is_slippery": False}, (64, 4, 1), 200),
        ("CliffWalking-v1", {}, (48, 4, 1), None),
    ],
)
def test_from_gymnasium_reads_the_table(env_id, kwargs, shape, max_steps):
    import gymnasium as gym

    mdp = FiniteMDP.from_gymnasium(env_id, **kwargs)
    assert mdp.prob.shape == shape
    assert mdp.max_steps == max_steps
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    np.testing.assert_array_equal(mdp.initial, u.initial_state_distrib)
    for s in range(0, mdp.n_states, 7):
        for a in range(mdp.n_actions):
            for k, (p, s2, r, t) in enumerate(u.P[s][a]):
                assert (mdp.prob[s, a, k], mdp.next_state[s, a, k]) == (p, s2)
                assert (mdp.reward[s, a, k], mdp.terminated[s, a, k]) == (r, t)
    assert mdp.env_id == env_id and mdp.env_kwargs == kwargs


def test_taxi_aliases_resolve_to_installed_taxi():
    from qlearn.envs.registry import resolve

    latest = resolve("taxi")
    assert latest.startswith("Taxi-v")
    assert resolve("Taxi-v3") == latest
    assert resolve("TAXI") == latest
    with pytest.raises(ValueError, match="unknown environment 'Nope-v0'; valid: .*taxi"):
        resolve("Nope-v0")


def test_fickle_taxi_is_refused():
    with pytest.raises(ValueError, match="fickle_passenger=True is refused: .*outside the P table"):
        FiniteMDP.from_gymnasium("taxi", fickle_passenger=True)


def test_env_without_table_is_refused():
    with pytest.raises(ValueError, match="no P table"):
        FiniteMDP.from_gymnasium("CartPole-v1")


def test_unknown_make_keyword_is_a_value_error():
    with pytest.raises(ValueError, match="Taxi"):
        FiniteMDP.from_gymnasium("taxi", colour="red")


def test_taxi_reachable_states(taxi):
    assert taxi.reachable().sum() == 400
    assert taxi.best_terminal_reward() == 20.0
