"""News recommendation: the models against closed forms, the learners' regret against
its definition, offline estimators against the exact value, and the issue's figures."""

import json
import subprocess
import sys

import numpy as np
import pytest

import qlearn
from figures import assert_looks_like
from qlearn import UserError
from qlearn.apps.news import NewsBanditEnv, NewsProblem, news_mdp, offline
from qlearn.apps.news import baselines as b
from qlearn.apps.news.plots import regret_figure
from qlearn.apps.news.report import coverage, news_report

P = NewsProblem()


def test_the_bandit_mdp_is_the_click_table():
    mdp = P.bandit_mdp()
    assert mdp.n_states == 3 and mdp.n_actions == 6
    plan = qlearn.value_iteration(mdp, 0.0)
    assert np.array_equal(plan.policy, P.best_articles())
    np.testing.assert_allclose(plan.Q, P.click_rates, rtol=1e-12)  # gamma 0: Q = ctr
    assert P.bandit_value(P.best_articles()) == pytest.approx(
        0.4 * 0.42 + 0.35 * 0.40 + 0.25 * 0.33
    )


def test_one_session_transition_by_hand():
    mdp = P.session_mdp()
    s = P.session_state(0, 2)  # a sports fan of middling interest
    bait, quality = 1, 0
    # bait: click 0.42 x 0.7; interest falls to 1 either way; stay 0.5 at level 1
    p = mdp.prob[s, bait]
    assert p[0] == pytest.approx(0.42 * 0.7 * 0.5) and mdp.next_state[s, bait, 0] == 1
    assert p[3] == pytest.approx((1 - 0.42 * 0.7) * 0.5) and mdp.terminated[s, bait, 3]
    # quality clicked: interest rises to 3, stay 0.85; not clicked: stays at 2, stay 0.7
    q = mdp.prob[s, quality]
    assert q[0] == pytest.approx(0.30 * 0.7 * 0.85) and mdp.next_state[s, quality, 0] == 3
    assert q[2] == pytest.approx((1 - 0.30 * 0.7) * 0.7) and mdp.next_state[s, quality, 2] == 2
    assert mdp.reward[s, quality].tolist() == [1.0, 1.0, 0.0, 0.0]


def test_value_iteration_agrees_with_policy_iteration_and_beats_the_greedy_bandit():
    mdp = P.session_mdp()
    vi = qlearn.value_iteration(mdp, 0.9, tol=1e-12)
    pi = qlearn.policy_iteration(mdp, 0.9)
    assert np.array_equal(vi.policy, pi.policy)
    np.testing.assert_allclose(vi.V, pi.V, rtol=1e-10)
    greedy = qlearn.evaluate_policy(mdp, P.greedy_session_policy(), gamma=0.9).expected_return
    best = qlearn.evaluate_policy(mdp, vi.policy, gamma=0.9).expected_return
    assert best > 1.5 * greedy  # bait now costs clicks later
    at_zero = qlearn.value_iteration(mdp, 0.0)  # no future: the greedy bandit is optimal
    assert np.array_equal(at_zero.policy, P.greedy_session_policy())


def test_regret_is_its_definition():
    served = [(0, 1), (1, 0), (2, 5), (2, 0)]
    ctr = P.click_rates
    expected = np.cumsum([0.0, 0.40 - 0.05, 0.0, 0.33 - 0.12])
    np.testing.assert_allclose(b.regret_curve(P, served), expected)
    assert ctr[0, 1] == 0.42


def test_every_learner_meets_the_same_readers():
    def segments(policy):
        env = NewsBanditEnv(P)
        env.reset(seed=7)
        out = []
        for _ in range(200):
            env.step(policy(env.segment))
            out.append(env.segment)
            env.reset()
        return out

    assert segments(lambda g: 0) == segments(lambda g: g + 2)


@pytest.mark.parametrize("learn", [b.epsilon_greedy, b.ucb1, b.q_learning])
def test_the_learners_find_the_best_articles_and_their_regret_grows_slower(learn):
    run = learn(P, 20_000, seed=0)
    assert np.array_equal(run.policy, P.best_articles())
    first, last = run.regret[4_999], run.regret[-1] - run.regret[-5_001]
    assert last < first  # regret per reader falls as it learns
    uniform = np.mean(P.click_rates.max(axis=1) @ np.array(P.segment_weights)) - np.mean(
        np.array(P.segment_weights) @ P.click_rates
    )
    assert run.regret[-1] < 0.5 * uniform * 20_000  # far below showing at random
    again = learn(P, 20_000, seed=0)
    assert np.array_equal(run.regret, again.regret)


def test_offline_estimates_against_the_exact_value():
    best = P.best_articles()
    log = offline.log_uniform(P, 200_000, seed=0)
    v = P.bandit_value(best)
    assert offline.ips(log, best).value == pytest.approx(v, abs=0.01)
    assert offline.replay(log, best).value == pytest.approx(v, abs=0.01)
    worst = np.argmin(P.click_rates, axis=1)
    assert not offline.ips(log, worst).covers(v)  # a control: another policy's value is not covered
    with pytest.raises(UserError, match="no logged round matches"):
        offline.replay(
            offline.log_uniform(P, 1, seed=0), (offline.log_uniform(P, 1, seed=0).article + 1) % 6
        )


def test_interval_coverage_over_1000_logs():
    """Both are 95% intervals: over 1,000 seeded logs each holds the exact value in
    93.5%-96.5% of them (about two standard errors of a calibrated interval's count).
    Measured: IPS 958, replay 942."""
    held = coverage(P, P.best_articles(), repetitions=1_000)
    assert 935 <= held["ips"] <= 965, held
    assert 935 <= held["replay"] <= 965, held


def test_news_report_figures_and_determinism():
    r = news_report(rounds=3_000, seed=0)
    s = r.sessions
    assert s["q_learning"].value >= 0.99 * s["optimal"].value
    assert s["optimal"].value > s["greedy_bandit"].value
    again = news_report(rounds=3_000, seed=0)
    assert json.dumps(r.to_json()) == json.dumps(again.to_json())


@pytest.mark.parametrize(
    "settings,message",
    [
        ({"ctr": ((0.5, 1.5),)}, "every entry must be in [0, 1]"),
        ({"segment_weights": (0.5, 0.6, 0.1)}, "adding to 1"),
        ({"bait": (True,)}, "one flag per article"),
        ({"levels": 1}, "at least 2"),
        ({"stay": (1.0, 1.0, 1.0, 1.0, 1.0)}, "every session ends"),
        ({"ctr": "abc"}, "must be numbers"),
    ],
)
def test_bad_problems_are_refused(settings, message):
    with pytest.raises(UserError) as e:
        NewsProblem(**settings)
    assert message in str(e.value)
    with pytest.raises(UserError) as e:
        news_mdp("sessions", **settings)
    assert message in str(e.value)


def test_news_mdp_is_the_problem_s_models():
    assert np.array_equal(news_mdp("bandit").prob, P.bandit_mdp().prob)
    assert np.array_equal(
        news_mdp(levels=3, interest_factor=(0.5, 0.8, 1.0), stay=(0.3, 0.6, 0.8)).prob,
        NewsProblem(levels=3, interest_factor=(0.5, 0.8, 1.0), stay=(0.3, 0.6, 0.8))
        .session_mdp()
        .prob,
    )
    with pytest.raises(UserError, match="kind must be"):
        news_mdp("sports")


def test_regret_figure(tmp_path):
    curves = regret_figure(tmp_path / "regret.png", rounds=2_000, seeds=range(3))
    assert all(c.shape == (3, 2_000) for c in curves.values())
    assert np.array_equal(curves["UCB1"][1], b.ucb1(P, 2_000, seed=1).regret)
    assert_looks_like(tmp_path / "regret.png", "news_regret.png")


def test_cli_json():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "qlearn",
            "news",
            "--rounds",
            "2000",
            "--sessions",
            "50000",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for name in ("optimal", "q_learning", "greedy_bandit"):
        assert set(data[name]) >= {"value", "policy"}
    for name in ("ips", "replay"):
        assert data[name]["low"] <= data[name]["estimate"] <= data[name]["high"]
    assert data["bandit"]["optimal"]["policy"] == [1, 3, 5]
