"""Planning against closed forms."""

import numpy as np
import pytest

import qlearn
from qlearn import FiniteMDP, UserError, evaluate_policy, policy_iteration, value_iteration


def two_state(gamma_stay_reward=1.0, go_reward=5.0):
    """State 0: 'stay' pays r_s and stays; 'go' pays r_g and ends the episode."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = 1.0  # stay
    P[0, 1, 1] = 1.0  # go -> terminal state 1
    P[1, :, 1] = 1.0
    R = np.array([[gamma_stay_reward, go_reward], [0.0, 0.0]])
    return FiniteMDP.from_arrays(P, R, terminal=[1], initial=[1.0, 0.0])


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.7, 0.9, 0.95])
def test_value_iteration_two_state_closed_form(gamma):
    # Staying forever is worth 1 / (1 - gamma); going is worth 5.
    mdp = two_state()
    plan = value_iteration(mdp, gamma)
    stay = 1.0 / (1.0 - gamma)
    assert plan.V[0] == pytest.approx(max(stay, 5.0), rel=1e-9)
    assert plan.Q[0, 1] == pytest.approx(5.0)
    assert plan.Q[0, 0] == pytest.approx(1.0 + gamma * max(stay, 5.0), rel=1e-9)
    assert plan.policy[0] == (0 if stay > 5.0 else 1)
    pi = policy_iteration(mdp, gamma)
    assert np.array_equal(pi.policy[:1], plan.policy[:1])
    assert pi.V[0] == pytest.approx(plan.V[0], rel=1e-9)


def test_two_state_chain_closed_form():
    """0 -> 1 -> 0 ... with rewards 1 and 2: V0 = (1 + 2 gamma) / (1 - gamma^2)."""
    gamma = 0.8
    P = np.zeros((2, 1, 2))
    P[0, 0, 1] = P[1, 0, 0] = 1.0
    mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [2.0]]))
    plan = value_iteration(mdp, gamma, tol=1e-13)
    assert plan.V[0] == pytest.approx((1 + 2 * gamma) / (1 - gamma**2), rel=1e-9)
    assert plan.V[1] == pytest.approx((2 + gamma) / (1 - gamma**2), rel=1e-9)
    value = evaluate_policy(mdp, [0, 0], gamma=gamma)
    assert value.V[0] == pytest.approx(plan.V[0], rel=1e-9)
    assert value.expected_length == np.inf  # it never ends


def test_stochastic_termination_geometric_length():
    """Ends with probability p each step: expected length 1/p, return r/p (gamma = 1)."""
    p, r = 0.25, -1.0
    P = np.zeros((2, 1, 2))
    P[0, 0] = [1 - p, p]
    P[1, 0, 1] = 1.0
    mdp = FiniteMDP.from_arrays(P, np.array([[r], [0.0]]), terminal=[1], initial=[1.0, 0.0])
    value = evaluate_policy(mdp, [0, 0])
    assert value.expected_length == pytest.approx(1 / p, rel=1e-9)
    assert value.expected_return == pytest.approx(r / p, rel=1e-9)
    plan = value_iteration(mdp, 1.0)
    assert plan.V[0] == pytest.approx(r / p, rel=1e-8)


def test_time_limit_is_exact():
    """With max_steps = 3 the geometric episode is cut: E[len] = sum_{t<3} (1-p)^t."""
    p = 0.25
    P = np.zeros((2, 1, 2))
    P[0, 0] = [1 - p, p]
    P[1, 0, 1] = 1.0
    mdp = FiniteMDP.from_arrays(
        P, np.array([[-1.0], [0.0]]), terminal=[1], initial=[1, 0], max_steps=3
    )
    expected = sum((1 - p) ** t for t in range(3))
    assert evaluate_policy(mdp, [0, 0]).expected_length == pytest.approx(expected)


def test_taxi_value_iteration_matches_policy_iteration(taxi):
    vi = value_iteration(taxi, 0.6)
    pi = policy_iteration(taxi, 0.6)
    np.testing.assert_allclose(vi.V, pi.V, atol=1e-8)
    assert evaluate_policy(taxi, vi.policy).expected_length == pytest.approx(13.07, abs=1e-9)
    assert evaluate_policy(taxi, pi.policy).expected_length == pytest.approx(13.07, abs=1e-9)


def test_gamma_one_policy_iteration_on_episodic_problem():
    mdp = qlearn.from_gymnasium("FrozenLake-v1", is_slippery=False)
    vi, pi = value_iteration(mdp, 1.0), policy_iteration(mdp, 1.0)
    start = int(np.argmax(mdp.initial))
    assert vi.V[start] == pytest.approx(1.0) and pi.V[start] == pytest.approx(1.0)


def test_gamma_out_of_range_is_refused(taxi):
    with pytest.raises(UserError, match="gamma must be in"):
        value_iteration(taxi, 1.5)


def test_evaluate_policy_refuses_bad_policy(taxi):
    with pytest.raises(UserError, match="out of range"):
        evaluate_policy(taxi, np.full(500, 7))
    with pytest.raises(UserError, match="shape"):
        evaluate_policy(taxi, [0, 1])


def test_slip_grid_bellman_equation_holds():
    """V(s) = max_a (R(s,a) + gamma sum_s' P(s,a,s') V(s')) at the fixed point."""
    mdp = qlearn.from_gymnasium("slipgrid")
    plan = value_iteration(mdp, 0.95, tol=1e-13)
    P = np.zeros((mdp.n_states, mdp.n_actions, mdp.n_states))
    R = (mdp.prob * mdp.reward).sum(axis=2)
    cont = mdp.prob * ~mdp.terminated
    S, A = mdp.n_states, mdp.n_actions
    for s in range(S):
        for a in range(A):
            for k in range(mdp.n_outcomes):
                P[s, a, mdp.next_state[s, a, k]] += cont[s, a, k]
    rhs = (R + 0.95 * P @ plan.V).max(axis=1)
    live = mdp.reachable()
    np.testing.assert_allclose(plan.V[live], rhs[live], atol=1e-10)


def _random_mdp(S=300, A=4, K=3, seed=0):
    rng = np.random.default_rng(seed)
    w = rng.random((S, A, K))
    return FiniteMDP(
        prob=w / w.sum(axis=2, keepdims=True),
        next_state=rng.integers(0, S, (S, A, K)),
        reward=rng.normal(size=(S, A, K)),
        terminated=np.zeros((S, A, K), bool),
        allowed=np.ones((S, A), bool),
        initial=np.full(S, 1 / S),
    )


@pytest.mark.parametrize("gauss_seidel", [False, True])
def test_value_iteration_reports_a_bound_that_holds(gauss_seidel):
    """The returned V is within the reported bound of V* (solved to 1e-13), and the
    residuals are the sweeps' largest changes, one per sweep."""
    mdp = _random_mdp()
    reference = value_iteration(mdp, 0.9, tol=1e-13)
    plan = value_iteration(mdp, 0.9, tol=1e-4, gauss_seidel=gauss_seidel)
    error = np.abs(plan.V - reference.V).max()
    assert 0 < error <= plan.bound
    assert len(plan.residuals) == plan.iterations and plan.residuals[-1] < plan.residuals[0]
    assert plan.bound == pytest.approx(plan.residuals[-1] * 0.9 / 0.1)


def test_gauss_seidel_needs_fewer_sweeps_and_agrees():
    mdp = _random_mdp(seed=1)
    jacobi = value_iteration(mdp, 0.95, tol=1e-12)
    seidel = value_iteration(mdp, 0.95, tol=1e-12, gauss_seidel=True)
    assert seidel.iterations < jacobi.iterations
    np.testing.assert_allclose(seidel.V, jacobi.V, rtol=1e-9)
    assert np.array_equal(seidel.policy, jacobi.policy)


def test_value_iteration_says_when_it_does_not_converge():
    """gamma = 1 on a problem whose best policy never ends: values grow without bound."""
    P = np.ones((1, 1, 1))
    with pytest.raises(qlearn.UserError, match="did not converge in 50 iterations"):
        value_iteration(FiniteMDP.from_arrays(P, [[1.0]]), 1.0, max_iterations=50)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_policy_iteration_and_value_iteration_agree_on_random_mdps(seed):
    mdp = _random_mdp(S=200, seed=seed)
    vi = value_iteration(mdp, 0.9, tol=1e-13)
    pi = policy_iteration(mdp, 0.9)
    np.testing.assert_allclose(pi.V, vi.V, rtol=1e-9, atol=1e-9)
    assert np.array_equal(pi.policy, vi.policy)
