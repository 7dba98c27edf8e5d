"""Traffic signal control: the model against hand-computed transitions, the exact
long-run scores against identities they must satisfy, the baselines' rules, and the
issue's figures (optimal beats every baseline; Q-learning within 2% of it)."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qlearn
from cli_runner import run_cli
from qlearn import UserError
from qlearn.apps.traffic import Intersection, TrafficSignalEnv, intersection_mdp
from qlearn.apps.traffic.baselines import (
    BASELINES,
    fixed_time,
    longest_queue,
    max_pressure,
    webster,
    webster_cycle,
)
from qlearn.apps.traffic.model import KEEP, SWITCH, poisson_counts
from qlearn.apps.traffic.report import compare_controllers, score
from qlearn.longrun import long_run_average, stationary_distribution


@pytest.fixture(scope="module")
def small():
    x = Intersection(arrival_rates=(0.15, 0.1), queue_cap=6)
    return x, x.mdp()


def test_poisson_counts_are_poisson_with_the_tail_on_the_last():
    p = poisson_counts(0.75)
    n = np.arange(len(p) - 1)
    exact = np.exp(-0.75) * 0.75**n / np.array([math.factorial(int(k)) for k in n])
    np.testing.assert_allclose(p[:-1], exact, rtol=1e-14)
    assert p.sum() == pytest.approx(1.0, abs=1e-15)
    assert 1.0 - exact.sum() - p[-1] == pytest.approx(0.0, abs=1e-15)
    assert p[-1] - exact[-1] * 0.75 / len(n) < 1e-4  # the lumped tail stays under 1e-4


def test_one_transition_by_hand(small):
    """NS green 10 s, 3 vehicles NS, none EW; keep: capacity 5 s x 0.5/s = 2.5, so 2 or
    3 leave with probability 1/2 each; then Poisson arrivals (0.75 and 0.5 mean)."""
    x, mdp = small
    s = x.state(3, 0, 0, 2)
    p_ns, p_ew = poisson_counts(0.75), poisson_counts(0.5)

    def prob(to):
        return mdp.prob[s, KEEP][mdp.next_state[s, KEEP] == to].sum()

    # 3 leave and nobody comes, or 2 leave and... no: one left behind plus 0 arrivals
    assert prob(x.state(0, 0, 0, 3)) == pytest.approx(0.5 * p_ns[0] * p_ew[0], rel=1e-12)
    assert prob(x.state(1, 0, 0, 3)) == pytest.approx(
        0.5 * p_ns[0] * p_ew[0] + 0.5 * p_ns[1] * p_ew[0], rel=1e-12
    )
    k = np.flatnonzero(mdp.next_state[s, KEEP] == x.state(0, 0, 0, 3))[0]
    assert mdp.reward[s, KEEP, k] == pytest.approx(-5.0 * (3 + 0) / 2)  # the trapezoid
    # switch: 4 s lost, 1 s of EW green (capacity 0.5): the NS queue only grows
    s2 = x.state(3, 0, 0, 2)
    assert (x.states[mdp.next_state[s2, SWITCH][mdp.prob[s2, SWITCH] > 0], 0] >= 3).all()
    assert (x.states[mdp.next_state[s2, SWITCH], 2] == 1).all()
    assert (x.states[mdp.next_state[s2, SWITCH], 3] == 1).all()


def test_the_model_is_a_valid_finite_mdp_and_the_cap_turns_away(small):
    x, mdp = small
    np.testing.assert_allclose(mdp.prob.sum(axis=2), 1.0, atol=1e-12)
    assert mdp.n_states == 7 * 7 * 2 * 12 and mdp.n_actions == 2
    full = x.state(6, 6, 0, 3)
    turned = x.quantities["turned_away"][full, KEEP]
    assert (turned[mdp.prob[full, KEEP] > 0] >= 0).all() and turned.max() > 0
    # min and max green in the mask
    assert not mdp.allowed[x.state(0, 0, 1, 1), SWITCH]
    assert mdp.allowed[x.state(0, 0, 1, 2), SWITCH]
    assert not mdp.allowed[x.state(0, 0, 1, 12), KEEP]


@pytest.mark.parametrize(
    "settings,message",
    [
        ({"arrival_rates": (0.1,)}, "two rates"),
        ({"arrival_rates": (0.1, -1.0)}, "positive number"),
        ({"arrival_rates": (0.1, float("nan"))}, "positive number"),
        ({"arrival_rates": (0.1, 1e-300)}, "at least 0.001 vehicles/s"),
        ({"lost_time": 5.0}, "lost_time must be in [0, step_seconds"),
        ({"min_green": 70.0}, "must not exceed max_green"),
        ({"queue_cap": 0}, "queue_cap must be in 1..200"),
        ({"queue_cap": 2.5}, "whole number"),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_bad_settings_are_refused_with_the_value(settings, message):
    rates = settings.pop("arrival_rates", (0.15, 0.15))
    with pytest.raises(UserError, match=None) as e:
        intersection_mdp(rates, **settings)
    assert message in str(e.value)


def test_stationary_distribution_closed_form():
    p, q = 0.3, 0.2  # two states: leave 0 with p, leave 1 with q
    P = np.array([[[1 - p, p]], [[q, 1 - q]]])
    mdp = qlearn.FiniteMDP.from_arrays(P, np.array([[1.0], [5.0]]))
    mu = stationary_distribution(mdp, [0, 0])
    np.testing.assert_allclose(mu, [q / (p + q), p / (p + q)], rtol=1e-12)
    assert long_run_average(mdp, [0, 0]) == pytest.approx((q * 1 + p * 5) / (p + q), rel=1e-12)


def test_stationary_distribution_of_the_intersection_is_the_chain_s_long_run(small):
    """Against the Cesaro average of the chain itself, by plain matrix powers."""
    x, mdp = small
    pi = longest_queue(x)
    mu = stationary_distribution(mdp, pi)
    rows = np.arange(mdp.n_states)
    P = np.zeros((mdp.n_states, mdp.n_states))
    np.add.at(P, (rows[:, None], mdp.next_state[rows, pi]), mdp.prob[rows, pi])
    d = np.full(mdp.n_states, 1.0 / mdp.n_states)
    total = np.zeros_like(d)
    for _ in range(20_000):
        d = d @ P
        total += d
    np.testing.assert_allclose(mu, total / 20_000, atol=2e-4)
    np.testing.assert_allclose(mu @ P, mu, atol=1e-12)


def test_long_run_refusals():
    mdp = qlearn.FiniteMDP.from_arrays(np.array([[[0.0, 1.0]], [[1.0, 0.0]]]), np.zeros((2, 1)))
    ends = qlearn.FiniteMDP.from_arrays(
        np.array([[[0.0, 1.0]], [[0.0, 1.0]]]), np.zeros((2, 1)), terminal=[1]
    )
    with pytest.raises(UserError, match="continuing tasks"):
        stationary_distribution(ends, [0, 0])
    with pytest.raises(UserError, match="out of range"):
        stationary_distribution(mdp, [0, 3])
    with pytest.raises(UserError, match="start must be a distribution"):
        stationary_distribution(mdp, [0, 0], start=[0.5, 0.6])


def test_several_closed_classes_mix_by_where_the_start_ends_up():
    """0 and 1 absorb; 2 goes to 0 w.p. 1/4, to 1 w.p. 1/4, stays w.p. 1/2; 3 and 4
    alternate (a periodic class). From 2: half in 0, half in 1."""
    P = np.zeros((5, 1, 5))
    P[0, 0, 0] = P[1, 0, 1] = 1.0
    P[2, 0, [0, 1, 2]] = [0.25, 0.25, 0.5]
    P[3, 0, 4] = P[4, 0, 3] = 1.0
    mdp = qlearn.FiniteMDP.from_arrays(P, np.array([[1.0], [3.0], [0.0], [10.0], [0.0]]))
    np.testing.assert_allclose(
        stationary_distribution(mdp, [0] * 5, start=[0, 0, 1, 0, 0]), [0.5, 0.5, 0, 0, 0]
    )
    mu = stationary_distribution(mdp, [0] * 5, start=[0.2, 0, 0.4, 0.4, 0])
    np.testing.assert_allclose(mu, [0.4, 0.2, 0, 0.2, 0.2], atol=1e-12)
    assert long_run_average(mdp, [0] * 5, start=[0, 0, 0, 1, 0]) == pytest.approx(5.0)


def test_waiting_is_the_mean_queue_plus_half_the_turned_away(small):
    """In the long run E[q'] = E[q], so the trapezoid's waiting per interval is
    step x (mean queue + turned away / 2): an identity the three scores must keep."""
    x, mdp = small
    for make in BASELINES.values():
        pi = make(x)
        mu = stationary_distribution(mdp, pi)
        q = x.quantities
        w, mq, ta = (
            long_run_average(mdp, pi, q[k], distribution=mu)
            for k in ("waiting", "queue", "turned_away")
        )
        assert w == pytest.approx(x.step_seconds * (mq + ta / 2), rel=1e-9)


def test_the_baselines_follow_their_rules():
    x = Intersection(arrival_rates=(0.2, 0.1), queue_cap=8)
    for make in BASELINES.values():
        pi = make(x)
        assert x.allowed[np.arange(x.n_states), pi].all()  # min and max green kept
    cycle, greens = webster_cycle(x)
    assert cycle == pytest.approx((1.5 * 8 + 5) / (1 - 0.6))
    assert greens[0] == pytest.approx(2 * greens[1])  # in proportion to y = 0.4, 0.2
    assert sum(greens) == pytest.approx(cycle - 8)

    def switches_after(pi, phase):
        return min(e for e in range(1, 13) if pi[x.state(0, 0, phase, e)] == SWITCH)

    assert [switches_after(fixed_time(x), p) for p in (0, 1)] == [6, 6]
    assert [switches_after(webster(x), p) for p in (0, 1)] == [
        round((greens[0] + 4) / 5),
        round((greens[1] + 4) / 5),
    ]
    lqf = longest_queue(x)
    assert lqf[x.state(2, 5, 0, 2)] == SWITCH and lqf[x.state(5, 2, 0, 2)] == KEEP
    assert lqf[x.state(2, 5, 0, 1)] == KEEP  # not before the minimum green
    assert (max_pressure(x) == lqf).all()  # isolated intersection, one saturation flow


@pytest.mark.parametrize("rate", [0.15, 0.10])
def test_optimal_beats_every_baseline_and_q_learning_comes_within_2_percent(rate):
    report = compare_controllers(Intersection(arrival_rates=(rate, rate)), seed=0)
    opt = report.scores["optimal"].delay_per_vehicle
    for name in BASELINES:
        assert opt <= report.scores[name].delay_per_vehicle
    assert report.scores["q_learning"].delay_per_vehicle <= 1.02 * opt
    assert report.improvement("fixed_time") > 0 and report.improvement("webster") > 0


def test_value_iteration_agrees_with_policy_iteration(small):
    _, mdp = small
    vi = qlearn.value_iteration(mdp, 0.95, tol=1e-12)
    pi = qlearn.policy_iteration(mdp, 0.95)
    assert np.array_equal(vi.policy, pi.policy)
    np.testing.assert_allclose(vi.V, pi.V, rtol=1e-9)


def test_same_seed_same_numbers():
    x = Intersection(queue_cap=6)
    a = compare_controllers(x, episodes=400, seed=3).to_json()
    b = compare_controllers(x, episodes=400, seed=3).to_json()
    c = compare_controllers(x, episodes=400, seed=4).to_json()
    assert a == b
    assert a["q_learning"] != c["q_learning"] or a["q_learning_steps"] != c["q_learning_steps"]


def test_the_env_is_gymnasium_s_and_its_p_is_its_model():
    env = TrafficSignalEnv(queue_cap=3)
    check_env(env, skip_render_check=True)
    mdp = env.finite_mdp()
    for s in (0, 17, mdp.n_states - 1):
        for a in range(2):
            listed = env.P[s][a]
            live = mdp.prob[s, a] > 0
            assert [p for p, *_ in listed] == mdp.prob[s, a][live].tolist()
            assert [n for _, n, *_ in listed] == mdp.next_state[s, a][live].tolist()
    made = qlearn.from_gymnasium("traffic")
    assert made.env_id == "qlearn/Traffic-v0" and made.max_steps == 720
    assert np.array_equal(made.prob, intersection_mdp((0.15, 0.15)).prob)
    assert gym.make("qlearn/Traffic-v0", queue_cap=3).unwrapped.observation_space.n == 4 * 4 * 24


def test_a_forbidden_action_is_overridden_as_the_model_says():
    env = TrafficSignalEnv(queue_cap=3)
    x, mdp = env.intersection, env.finite_mdp()
    during_min_green = x.state(2, 1, 0, 1)  # north-south green for 5 s: no switch yet
    at_max_green = x.state(2, 1, 0, x.max_intervals)  # the phase must end now
    for s, forbidden in ((during_min_green, SWITCH), (at_max_green, 0)):
        assert not x.allowed[s, forbidden] and x.allowed[s, 1 - forbidden]
        for name in ("prob", "next_state", "reward"):  # the model: the other action's rows
            rows = getattr(mdp, name)[s]
            assert np.array_equal(rows[forbidden], rows[1 - forbidden])
        env.reset(seed=0)
        env.s = s
        taken = env.step(forbidden)
        env.reset(seed=0)
        env.s = s
        allowed = env.step(1 - forbidden)
        assert taken[:4] == allowed[:4] and taken[4]["overridden"] and not allowed[4]["overridden"]
        assert env.lastaction == 1 - forbidden
    phase = x.states[taken[0], 2]
    assert phase == 1  # at the maximum green, a keep switched the phase
    with pytest.raises(UserError, match="action 2 is not in the action space"):
        env.step(2)


def test_same_seed_same_rollout():
    def rollout(seed):
        env = TrafficSignalEnv(queue_cap=5)
        s, info = env.reset(seed=seed)
        out = []
        for _ in range(40):
            a = int(np.flatnonzero(info["action_mask"])[-1])
            s, r, *_, info = env.step(a)
            out.append((s, r))
        return out

    assert rollout(1) == rollout(1)
    assert rollout(1) != rollout(2)


run = run_cli  # the command in this process (tests/cli_runner.py)


def test_cli_json_has_every_controller():
    r = run("traffic", "--arrival-rate", "0.1", "--queue-cap", "6", "--episodes", "300", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for name in ("fixed_time", "webster", "longest_queue", "max_pressure", "optimal", "q_learning"):
        assert set(data[name]) == {"delay_per_vehicle", "mean_queue", "turned_away", "policy"}
        assert len(data[name]["policy"]) == 7 * 7 * 2 * 12
    direct = score(
        Intersection((0.1, 0.1), queue_cap=6),
        intersection_mdp((0.1, 0.1), queue_cap=6),
        fixed_time(Intersection((0.1, 0.1), queue_cap=6)),
    )
    assert data["fixed_time"]["delay_per_vehicle"] == direct.delay_per_vehicle


@pytest.mark.parametrize(
    "args,message",
    [
        (["--arrival-rate", "0"], "0.001<=x<0.5"),
        (["--arrival-rate", "1e-300"], "0.001<=x<0.5"),
        (["--arrival-rate", "0.7"], "0.001<=x<0.5"),
        (["--arrival-rate", "fast"], "'fast' is not a valid float"),
        (["--queue-cap", "0"], "1<=x<=40"),
        (["--queue-cap", "60"], "1<=x<=40"),
        (["--plot", "/nonexistent/x.png"], "does not exist"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(args, message):
    r = run("traffic", *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
