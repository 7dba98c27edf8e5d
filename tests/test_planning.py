"""Planning against closed forms."""

import json
import subprocess
import sys

import numpy as np
import pytest

import qlearn
from qlearn import (
    FiniteMDP,
    UserError,
    evaluate_policy,
    modified_policy_iteration,
    policy_iteration,
    solve,
    value_iteration,
)
from qlearn.envs.generated import random_mdp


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


def numpy_backup(mdp, V, gamma):
    """Q from V, the textbook way, in plain NumPy: the reference for the kernels."""
    expected_r = (mdp.prob * mdp.reward).sum(axis=2)
    Q = expected_r + (gamma * mdp.prob * ~mdp.terminated * V[mdp.next_state]).sum(axis=2)
    return np.where(mdp.allowed, Q, -np.inf)


def test_the_kernel_backup_is_the_textbook_one():
    mdp = random_mdp(300, 4, 3, seed=2, terminal_probability=0.2)
    V = np.random.default_rng(0).normal(size=300)
    np.testing.assert_allclose(
        qlearn.planning.q_from_v(mdp, V, 0.9), numpy_backup(mdp, V, 0.9), rtol=1e-14, atol=1e-14
    )
    taxi = qlearn.from_gymnasium("taxi")  # disallowed nothing; but its P has padded outcomes
    V = np.random.default_rng(1).normal(size=500)
    np.testing.assert_allclose(
        qlearn.planning.q_from_v(taxi, V, 0.6), numpy_backup(taxi, V, 0.6), rtol=1e-14, atol=1e-13
    )


@pytest.mark.parametrize("K", [1, 5, 8, 9, 12])
def test_unrolled_and_run_time_sweeps_are_the_same_numbers(K):
    """Up to 8 outcomes the kernels are compiled for K (BackupModel.unroll); past it
    and with the token removed they read K at run time: the same sums either way."""
    from qlearn.kernels import planning as kernel

    mdp = random_mdp(200, 3, K, seed=K, terminal_probability=0.1)
    b = mdp.backup
    assert len(b.unroll) == (K if K <= 8 else 0)
    V = np.random.default_rng(K).normal(size=200)
    outs = []
    for model in (b, b._replace(unroll=())):
        out, policy, stats = np.empty(200), np.zeros(200, np.int64), np.zeros(3)
        kernel.sweep(model, 0.9, V, out, policy, False, 0, 200, stats)
        outs.append((out, policy, stats))
    for x, y in zip(outs[0], outs[1], strict=True):
        assert np.array_equal(x, y)
    np.testing.assert_allclose(
        qlearn.planning.q_from_v(mdp, V, 0.9), numpy_backup(mdp, V, 0.9), rtol=1e-14, atol=1e-14
    )
    assert np.array_equal(outs[0][0], np.max(qlearn.planning.q_from_v(mdp, V, 0.9), axis=1))


def test_a_policys_gathered_rows_sweep_as_the_whole_model_does():
    """Modified policy iteration evaluates each policy on its own rows, copied out
    (kernels.planning.policy_rows): the same backup as picking them from the model."""
    from qlearn.kernels import planning as kernel
    from qlearn.kernels.model import BackupModel

    mdp = random_mdp(300, 4, 3, seed=3, terminal_probability=0.1)
    b = mdp.backup
    policy = np.random.default_rng(0).integers(0, 4, 300)
    own = BackupModel(np.empty(300), np.empty((300, 3)), np.empty((300, 3), np.int32), 1, b.unroll)
    kernel.policy_rows(b, policy, own)
    V = np.random.default_rng(1).normal(size=300)
    whole, gathered, stats = np.empty(300), np.empty(300), np.zeros(3)
    kernel.sweep(b, 0.8, V, whole, policy, True, 0, 300, stats)
    kernel.sweep(own, 0.8, V, gathered, np.zeros(300, np.int64), True, 0, 300, stats)
    assert np.array_equal(whole, gathered)
    rows = np.arange(300) * 4 + policy
    assert np.array_equal(own.weight, b.weight[rows])


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
def test_modified_policy_iteration_bound_holds_and_agrees(seed, gamma):
    mdp = random_mdp(400, 5, 3, seed=seed, terminal_probability=0.05)
    reference = value_iteration(mdp, gamma, tol=1e-13)
    for m in (1, 5, 30):
        plan = modified_policy_iteration(mdp, gamma, tol=1e-6, evaluation_sweeps=m)
        assert np.abs(plan.V - reference.V).max() <= plan.bound + reference.bound
        assert plan.bound <= 1e-6 * max(1.0, np.abs(plan.V).max())
        assert len(plan.residuals) == plan.iterations
    tight = modified_policy_iteration(mdp, gamma, tol=1e-12)
    assert np.array_equal(tight.policy, reference.policy)
    np.testing.assert_allclose(tight.V, reference.V, rtol=1e-10, atol=1e-10)


def test_every_method_agrees_on_episodic_problems_with_gamma_one():
    for env in ("FrozenLake-v1", "taxi", "slipgrid"):
        mdp = qlearn.from_gymnasium(env)
        plans = [solve(mdp, 1.0, method=m) for m in ("vi", "pi", "mpi")]
        live = mdp.reachable()
        for p in plans[1:]:
            np.testing.assert_allclose(p.V[live], plans[0].V[live], rtol=1e-8, atol=1e-8)
        assert np.isnan(plans[0].bound) and np.isnan(plans[2].bound)


def test_threads_give_the_same_numbers_as_one_core():
    mdp = random_mdp(3000, 4, 3, seed=3)
    one = value_iteration(mdp, 0.95, workers=1)
    for workers in (2, 3, 7):
        many = value_iteration(mdp, 0.95, workers=workers)
        assert np.array_equal(many.V, one.V) and np.array_equal(many.residuals, one.residuals)
        mpi = modified_policy_iteration(mdp, 0.95, workers=workers)
        assert np.array_equal(mpi.V, modified_policy_iteration(mdp, 0.95, workers=1).V)


def test_policy_iteration_on_a_model_too_big_for_lu():
    """Above LU_UP_TO states the policy's values come from BiCGSTAB: the same optimum."""
    mdp = random_mdp(qlearn.planning.LU_UP_TO + 1000, 3, 3, seed=4)
    vi, pi = value_iteration(mdp, 0.95, tol=1e-13), policy_iteration(mdp, 0.95)
    assert np.array_equal(pi.policy, vi.policy)
    np.testing.assert_allclose(pi.V, vi.V, rtol=1e-10)
    assert np.abs(pi.V - vi.V).max() <= pi.bound + vi.bound


def test_policy_iteration_bound_is_its_bellman_residual():
    mdp = random_mdp(200, 3, 2, seed=5)
    pi = policy_iteration(mdp, 0.9)
    assert len(pi.residuals) == pi.iterations and pi.residuals[-1] <= 1e-10 < pi.residuals[0]
    residual = np.abs(numpy_backup(mdp, pi.V, 0.9).max(axis=1) - pi.V).max()
    assert pi.bound == pytest.approx(residual / 0.1, abs=1e-14)
    reference = value_iteration(mdp, 0.9, tol=1e-13)
    assert np.abs(pi.V - reference.V).max() <= pi.bound + reference.bound


@pytest.mark.parametrize("bad", [0, -1e-3, 1.5, float("nan"), "1e-3", None])
def test_a_bad_tolerance_is_refused_at_once(bad):
    with pytest.raises(UserError, match="tol must be a number in"):
        value_iteration(two_state(), 0.9, tol=bad)
    with pytest.raises(UserError, match="tol must be a number in"):
        modified_policy_iteration(two_state(), 0.9, tol=bad)


def test_solve_names_its_methods():
    with pytest.raises(UserError, match="method must be one of vi, pi, mpi, got 'lp'"):
        solve(two_state(), 0.9, method="lp")


class RecordedBar:
    """Stands in for rich's Progress: records what a bar would show."""

    shown: list = []

    def __init__(self, *columns, **options):
        RecordedBar.shown.append(self)
        self.updates = []

    def start(self):
        pass

    def stop(self):
        pass

    def add_task(self, label, total):
        self.label = label
        return 0

    def update(self, task, completed, total):
        self.updates.append((completed, total))


def test_a_long_solve_shows_a_progress_bar(monkeypatch):
    monkeypatch.setattr(qlearn.progress, "Progress", RecordedBar)
    mdp = random_mdp(200, 2, 2, seed=0)
    plan = value_iteration(mdp, 0.999, tol=1e-12, progress=True)
    (bar,) = RecordedBar.shown
    assert bar.label == "value iteration" and bar.updates[-1][0] < plan.iterations
    done, estimated = bar.updates[-1]  # the estimate, near the end, is near the truth
    assert abs(estimated - plan.iterations) < 0.2 * plan.iterations
    RecordedBar.shown.clear()
    modified_policy_iteration(mdp, 0.999, tol=1e-12, evaluation_sweeps=1, progress=True)
    (bar,) = RecordedBar.shown  # one bar: its evaluation sweeps show none of their own
    assert bar.label == "modified policy iteration"
    RecordedBar.shown.clear()
    value_iteration(mdp, 0.999, tol=1e-12, progress=False)
    value_iteration(mdp, 0.999, tol=1e-12)  # well under 2 s: no bar
    assert RecordedBar.shown == []


MILLION = """
import json, resource, numpy as np, qlearn
from qlearn.envs.generated import random_mdp
def peak(): return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
qlearn.modified_policy_iteration(random_mdp(100, 4, 3, seed=0), 0.95)  # kernels loaded
base = peak()
mdp = random_mdp(1_000_000, 4, 3, seed=0)
arrays = sum(a.nbytes for a in (mdp.prob, mdp.next_state, mdp.reward, mdp.terminated,
                                mdp.allowed, mdp.initial))
plan = qlearn.modified_policy_iteration(mdp, 0.95, tol=1e-8, progress=False)
used = peak() - base
TV = qlearn.planning.q_from_v(mdp, plan.V, 0.95).max(axis=1)
print(json.dumps({"ratio": used / arrays, "bound": plan.bound, "scale": float(abs(plan.V).max()),
                  "bellman": float(abs(TV - plan.V).max())}))
"""


def test_a_million_states_build_and_solve_in_twice_the_models_memory():
    """1e6 x 4 x 3, gamma 0.95, to 1e-8: peak memory (a fresh process) at most twice the
    model's own arrays, and the result's Bellman residual consistent with its bound."""
    r = subprocess.run([sys.executable, "-c", MILLION], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["ratio"] <= 2.0
    assert out["bound"] <= 1e-8 * out["scale"]
    # ||T V - V|| <= (1 + gamma) ||V - V*||: a V within the bound has a residual to match.
    assert out["bellman"] <= 1.95 * out["bound"] + 1e-12
