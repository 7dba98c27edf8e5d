"""Web configuration: the queueing formulas against closed forms, the model's moves,
the report's figures (Q-learning within 5% of the optimum) and its determinism."""

import json
import math

import numpy as np
import pytest

import qlearn
from cli_runner import run_cli
from figures import assert_looks_like
from qlearn import UserError
from qlearn.apps.webconfig import WebConfigProblem, erlang_c, webconfig_mdp
from qlearn.apps.webconfig.baselines import hill_climbing, static_values
from qlearn.apps.webconfig.model import ACTIONS
from qlearn.apps.webconfig.plots import settings_by_load, webconfig_figure
from qlearn.apps.webconfig.report import webconfig_report

P = WebConfigProblem()


@pytest.mark.parametrize("c,a", [(1, 0.3), (2, 1.5), (3, 2.0), (8, 6.5), (40, 35.0)])
def test_erlang_c_is_the_textbook_formula(c, a):
    top = a**c / math.factorial(c) * c / (c - a)
    expected = top / (sum(a**n / math.factorial(n) for n in range(c)) + top)
    assert erlang_c(c, a) == pytest.approx(expected, rel=1e-12)


def test_response_time_closed_forms():
    p = WebConfigProblem(setup_time=0.0)  # mu = 1 / service_time = 25
    assert p.response_time(1, 1.0, 10.0) == pytest.approx(1 / (25 - 10))  # M/M/1: 1/(mu-lam)
    rho2 = WebConfigProblem(setup_time=0.0).response_time(2, 1.0, 25.0)  # M/M/2, a = 1
    assert rho2 == pytest.approx((1 / 3) / (50 - 25) + 1 / 25)
    assert p.response_time(2, 1.0, 60.0) == p.timeout  # overloaded
    # keep-alive: longer reuse, faster service
    assert P.response_time(4, 15.0, 60.0) < P.response_time(4, 1.0, 60.0)
    with pytest.raises(UserError, match="load < servers"):
        erlang_c(2, 2.0)


def test_the_moves_and_the_mask():
    m = P.mdp()
    assert m.n_states == 4 * 4 * 3 and m.n_actions == 9 and ACTIONS[4] == "workers =, keep-alive ="
    s = P.state(1, 0, 2)  # load 60, 2 workers, keep-alive 15 s
    assert not m.allowed[s, 0] and not m.allowed[s, 2]  # no fewer workers
    assert not m.allowed[s, 5] and m.allowed[s, 7]  # no longer keep-alive; more workers ok
    raise_w = ACTIONS.index("workers +, keep-alive =")
    np.testing.assert_allclose(m.prob[s, raise_w], P.load_transitions[1])
    assert [P.setting(int(x)) for x in m.next_state[s, raise_w]] == [(j, 1, 2) for j in range(4)]
    assert m.reward[s, raise_w, 2] == pytest.approx(P.reward(1, 2, 2))


def test_optimum_agrees_with_policy_iteration_and_beats_every_static_setting():
    m = P.mdp()
    vi = qlearn.value_iteration(m, 0.9, tol=1e-12)
    pi = qlearn.policy_iteration(m, 0.9)
    assert np.array_equal(vi.policy, pi.policy)
    np.testing.assert_allclose(vi.V, pi.V, rtol=1e-9, atol=1e-9)
    best = qlearn.long_run_average(m, vi.policy)
    keep = ACTIONS.index("workers =, keep-alive =")
    statics = static_values(P)
    assert best > statics.max()
    # a policy that never moves: each setting its own closed class; from a uniform
    # start the long-run reward is the mean of the static values
    never = np.full(m.n_states, keep)
    assert qlearn.long_run_average(m, never) == pytest.approx(statics.mean(), rel=1e-9)


def test_report_figures_and_determinism():
    r = webconfig_report(seed=0)
    c = r.controllers
    assert c["q_learning"].value >= c["optimal"].value - 0.05 * abs(c["optimal"].value)
    assert r.decisions_to_reach is not None and r.decisions_to_stay is not None
    assert c["optimal"].value > c["best_static"].value > c["hill_climbing"].value
    again = webconfig_report(seed=0, chunks=20, hill_periods=5_000)
    twice = webconfig_report(seed=0, chunks=20, hill_periods=5_000)
    assert json.dumps(again.to_json()) == json.dumps(twice.to_json())


def test_hill_climbing_is_seeded_and_its_interval_holds_its_mean():
    a = hill_climbing(P, 20_000, seed=1)
    assert a == hill_climbing(P, 20_000, seed=1) and a != hill_climbing(P, 20_000, seed=2)
    assert a.low <= a.value <= a.high and a.policy is None


@pytest.mark.parametrize("where", ["kernel", "python loop"])
def test_the_first_episode_continues_the_schedules(where):
    """Past its end a linear schedule is its end value: from episode 10 on,
    linear(0.5, 0.01, 10) is alpha 0.01, bit for bit, on both paths."""
    from qlearn.apps.news import NewsBanditEnv

    def env():
        return P.mdp() if where == "kernel" else NewsBanditEnv()

    late = qlearn.QLearning(alpha=qlearn.linear(0.5, 0.01, episodes=10), gamma=0.9)
    late.fit(env(), episodes=30, seed=0, first_episode=10)
    const = qlearn.QLearning(alpha=0.01, gamma=0.9)
    const.fit(env(), episodes=30, seed=0)
    assert np.array_equal(late.q, const.q) and late.q.any()
    early = qlearn.QLearning(alpha=qlearn.linear(0.5, 0.01, episodes=10), gamma=0.9)
    early.fit(env(), episodes=30, seed=0)
    assert not np.array_equal(early.q, const.q)
    with pytest.raises(UserError, match="first_episode"):
        early.fit(env(), episodes=3, seed=0, first_episode=-1)


def test_bad_problems_are_refused():
    for settings, message in [
        ({"workers": (4, 2)}, "increasing"),
        ({"workers": (2.5, 4)}, "whole numbers"),
        ({"load_transitions": ((1.0,),)}, "4 x 4 table"),
        ({"sla": -1}, "sla must be a positive number"),
        ({"bogus": 3}, "bogus"),
    ]:
        with pytest.raises(UserError) as e:
            webconfig_mdp(**settings)
        assert message in str(e.value)


def test_the_figure_and_the_settings_per_load(tmp_path):
    r = webconfig_report(seed=0, chunks=30, hill_periods=5_000)
    share = settings_by_load(r)
    np.testing.assert_allclose(share.sum(axis=1), 1.0)
    assert share[-1].argmax() >= 9  # at the peak, 16 workers
    webconfig_figure(r, tmp_path / "webconfig.png")
    assert_looks_like(tmp_path / "webconfig.png", "webconfig.png")


def test_cli_json():
    r = run_cli("webconfig", "--chunks", "20", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for name in ("optimal", "q_learning", "best_static", "hill_climbing"):
        assert {"value", "policy"} <= set(data[name])
    assert len(data["optimal"]["policy"]) == 48
