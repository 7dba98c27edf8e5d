"""Learning checked against planning: the learned greedy policy against value iteration's;
the agent contract; evaluation's report against exact answers."""

import numpy as np
import pytest

import qlearn
from qlearn import UserError, evaluate, evaluate_policy, optimality, value_iteration
from qlearn.apps.factory import factory_mdp


def test_taxi_q_learning_reaches_the_optimum(taxi):
    agent = qlearn.QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
    result = agent.fit(taxi, episodes=100_000, seed=0)
    assert result.episodes == 100_000 and result.steps == result.lengths.sum()
    cert = optimality(taxi, agent.policy(), gamma=0.6)
    assert cert.optimal_mean_steps == pytest.approx(13.07, abs=1e-9)
    assert abs(cert.policy_mean_steps - 13.07) <= 0.1
    assert cert.agreement >= 0.99 and cert.states_checked == 400
    report = evaluate(agent, taxi, episodes=100, seed=1)
    assert report.mean_penalties == 0.0 and report.success_rate == 1.0
    assert report.truncation_rate == 0.0


@pytest.mark.parametrize("cls", [qlearn.Sarsa, qlearn.ExpectedSarsa, qlearn.DoubleQLearning])
def test_other_rules_learn_taxi(cls, taxi):
    # Epsilon decays so that the on-policy rules converge to the greedy optimum too.
    agent = cls(alpha=0.2, gamma=0.9, epsilon=qlearn.linear(0.3, 0.01, episodes=30_000))
    agent.fit(taxi, episodes=40_000, seed=0)
    cert = optimality(taxi, agent.policy(), gamma=0.9)
    assert cert.policy_mean_steps < 13.07 + 0.5
    assert cert.agreement > 0.9


def test_frozenlake_deterministic_policy_is_optimal():
    mdp = qlearn.from_gymnasium("FrozenLake-v1", is_slippery=False)
    agent = qlearn.QLearning(alpha=0.5, gamma=0.9, epsilon=0.3)
    agent.fit(mdp, episodes=3_000, seed=0)
    plan = value_iteration(mdp, 0.9)
    assert evaluate_policy(mdp, agent.policy()).expected_return == pytest.approx(1.0)
    cert = optimality(mdp, agent.policy(), gamma=0.9)
    assert cert.gap == pytest.approx(0.0, abs=1e-12)
    start = int(np.argmax(mdp.initial))
    assert agent.q[start].max() == pytest.approx(plan.V[start], rel=1e-3)


def test_frozenlake_slippery_success_near_optimum():
    mdp = qlearn.from_gymnasium("FrozenLake-v1")
    agent = qlearn.QLearning(
        alpha=qlearn.linear(0.5, 0.01, episodes=60_000),
        gamma=0.99,
        epsilon=qlearn.linear(1.0, 0.05, episodes=30_000),
    )
    agent.fit(mdp, episodes=80_000, seed=0)
    cert = optimality(mdp, agent.policy(), gamma=0.99)
    # Success probability of the optimal slippery policy within the 100-step limit ~0.74.
    assert cert.optimal_return > 0.7
    assert cert.gap < 0.05


def test_slip_grid_q_learning_matches_value_iteration():
    mdp = qlearn.from_gymnasium("slipgrid")
    plan = value_iteration(mdp, 0.95)
    # Off-policy: a uniformly random behaviour still learns the greedy optimum.
    agent = qlearn.QLearning(
        alpha=qlearn.linear(0.5, 0.005, episodes=48_000), gamma=0.95, epsilon=1.0
    )
    agent.fit(mdp, episodes=60_000, seed=1)
    cert = optimality(mdp, agent.policy(), gamma=0.95)
    assert cert.agreement == 1.0
    live = mdp.reachable()
    np.testing.assert_allclose(agent.q.max(axis=1)[live], plan.V[live], atol=0.05)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"alpha": 0.0}, r"alpha must be in \(0, 1\], got 0.0"),
        ({"alpha": 1.5}, "alpha must be in"),
        ({"gamma": -0.1}, r"gamma must be in \[0, 1\], got -0.1"),
        ({"epsilon": 2}, "epsilon must be in"),
        ({"alpha": qlearn.linear(1.0, 0.0, episodes=10)}, "alpha must be in"),
        ({"beta": 0.1}, r"unknown hyperparameters \['beta'\]; valid: alpha, gamma"),
    ],
)
def test_hyperparameters_are_checked(kwargs, message):
    with pytest.raises(UserError, match=message):
        qlearn.QLearning(**kwargs)


def test_config_or_keywords_not_both():
    config = qlearn.TabularConfig(alpha=0.5)
    assert qlearn.Sarsa(config).config is config
    with pytest.raises(UserError, match="give a TabularConfig or keyword arguments, not both"):
        qlearn.Sarsa(config, alpha=0.1)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"episodes": 0}, "episodes must be a positive integer, got 0"),
        ({"episodes": True}, "episodes must be a positive integer, got True"),
        ({"episodes": 1, "seed": -1}, "seed must be a non-negative integer"),
    ],
)
def test_fit_arguments_are_checked(kwargs, message):
    with pytest.raises(UserError, match=message):
        qlearn.QLearning().fit("taxi", **kwargs)


def test_untrained_agent_says_so():
    with pytest.raises(UserError, match="call fit"):
        qlearn.QLearning().act(0)


def test_non_discrete_env_is_refused_with_a_hint():
    with pytest.raises(UserError, match="needs Discrete .*LinearSarsa, LinearQ or DQN"):
        qlearn.QLearning().fit("CartPole-v1", episodes=1)


def test_evaluate_random_agent_on_taxi_has_many_penalties(taxi):
    report = evaluate("random", taxi, episodes=50, seed=0, time_limit=False)
    assert report.mean_steps > 500 and report.mean_penalties > 100
    assert report.success_rate == 1.0 and report.optimality is None
    limited = evaluate("random", taxi, episodes=50, seed=0)
    assert limited.truncation_rate > 0.9


def test_evaluate_same_seed_same_report(taxi):
    a = evaluate("random", taxi, episodes=20, seed=3)
    b = evaluate("random", taxi, episodes=20, seed=3)
    assert a == b


def test_act_agrees_with_policy_and_respects_the_mask():
    mdp = factory_mdp("L9")
    agent = qlearn.QLearning(alpha=0.9, gamma=0.75, epsilon=1.0)
    agent.fit(mdp, episodes=1000, seed=0)
    policy = agent.policy()
    for s in range(mdp.n_states):
        assert agent.act(s) == policy[s] and mdp.allowed[s, agent.act(s)]
    with pytest.raises(UserError, match="state 9 is out of range 0..8"):
        agent.act(9)
    # A mask narrows the choice: L2 may go to L1, L3 or L5; allow only L3.
    only_l3 = np.zeros(9, bool)
    only_l3[2] = True
    assert agent.act(1, only_l3) == 2


def test_evaluate_refuses_a_policy_with_disallowed_moves():
    mdp = factory_mdp("L9")
    with pytest.raises(UserError, match="disallowed action in state L1"):
        evaluate(np.zeros(9, np.int64), mdp, episodes=5, gamma=0.75)


def test_success_rate_of_a_policy_that_walks_into_a_hole():
    """FrozenLake 4x4, not slippery: from the start, 'down' twice reaches the hole at
    row 2, column 0 (state 8 is safe, 12 is a hole): every episode fails."""
    mdp = qlearn.from_gymnasium("FrozenLake-v1", is_slippery=False)
    down = np.full(16, 1)  # 0 left, 1 down, 2 right, 3 up
    report = evaluate(down, mdp, episodes=50, seed=0)
    assert report.success_rate == 0.0 and report.mean_steps == 3.0
    assert report.mean_return == 0.0 and report.truncation_rate == 0.0
    assert report.optimality.gap == pytest.approx(1.0)  # the optimum always succeeds
    plan = value_iteration(mdp, 0.99)
    best = evaluate(plan.policy, mdp, episodes=50, seed=0)
    assert best.success_rate == 1.0 and best.mean_steps == 6.0


def test_a_bare_policy_takes_the_problems_discount_or_asks_for_one():
    mdp = qlearn.from_gymnasium("taxi")
    plan = value_iteration(mdp, 0.6)
    assert evaluate(plan.policy, mdp, episodes=5).optimality.gamma == 0.6  # Taxi's own
    assert evaluate(plan.policy, mdp, episodes=5, gamma=0.9).optimality.gamma == 0.9
    anonymous = qlearn.FiniteMDP.from_arrays(np.ones((1, 1, 1)), [[1.0]], max_steps=3)
    with pytest.raises(UserError, match="a bare policy has no discount .* give gamma"):
        evaluate(np.zeros(1, np.int64), anonymous, episodes=2)
    assert evaluate(np.zeros(1, np.int64), anonymous, episodes=2, gamma=0.5).mean_return == 3.0


def test_tabular_agents_satisfy_the_agent_contract(taxi):
    agent = qlearn.DoubleQLearning()
    assert isinstance(agent, qlearn.Agent) and isinstance(agent, qlearn.TableAgent)
    assert not isinstance(np.zeros(3), qlearn.Agent)
    agent.fit(taxi, episodes=3_000, seed=0)
    # evaluate() through the contract and the agent's own verb agree, certificate included
    assert agent.evaluate(taxi, episodes=20, seed=4) == evaluate(agent, taxi, episodes=20, seed=4)
    assert agent.evaluate(taxi, episodes=20, seed=4).optimality.gamma == agent.config.gamma


def test_unknown_policy_name_is_refused(taxi):
    with pytest.raises(UserError, match="unknown policy 'greedy'; valid: .*'random'"):
        evaluate("greedy", taxi)


def test_success_is_undefined_on_a_live_env_without_a_model():
    """CartPole's episodes end in failure or are cut at 500: qlearn cannot call either a
    success, so it does not claim a rate (it printed "success 0%" before)."""
    import gymnasium as gym

    report = qlearn.evaluate_live(lambda obs, info: 0, gym.make("CartPole-v1"), episodes=3)
    assert report.success_rate is None and report.to_dict()["success_rate"] is None
    assert report.truncation_rate == 0.0  # pushing left always falls over


@pytest.mark.parametrize("algo", ["q", "sarsa", "expected-sarsa", "double-q"])
def test_a_training_run_in_pieces_is_one_fit_bit_for_bit(algo):
    """Schedules, tables and random streams all continue from piece to piece."""
    from qlearn.agents.tabular import ALGORITHMS

    def agent():
        return ALGORITHMS[algo](
            alpha=qlearn.linear(0.5, 0.05, episodes=3_000),
            gamma=0.95,
            epsilon=qlearn.linear(1.0, 0.05, episodes=2_000),
        )

    whole, pieces = agent(), agent()
    result = whole.fit("FrozenLake-v1", episodes=4_000, seed=11)
    run = qlearn.TrainingRun(pieces, "FrozenLake-v1", seed=11)
    parts = [run.run(n) for n in (1, 999, 1_500, 1_500)]
    assert np.array_equal(whole.tables, pieces.tables) and whole.q.any()
    assert np.array_equal(result.returns, np.concatenate([p.returns for p in parts]))
    assert run.done == 4_000 and pieces.seed == whole.seed
    with pytest.raises(qlearn.UserError, match="needs a model"):
        qlearn.TrainingRun(agent(), "CartPole-v1")


@pytest.mark.parametrize("algo", ["q", "sarsa", "expected-sarsa", "double-q"])
@pytest.mark.parametrize("env", ["FrozenLake-v1", "taxi"])
def test_single_updates_then_pieces_are_one_fit_bit_for_bit(algo, env):
    """step() is the kernel's update, draw for draw: 300 single updates (ending partway
    through an episode), then pieces, end where one fit of as many episodes ends."""
    from qlearn.agents.tabular import ALGORITHMS

    def agent():
        return ALGORITHMS[algo](
            alpha=qlearn.linear(0.5, 0.05, episodes=500), gamma=0.9, epsilon=0.3
        )

    run = qlearn.TrainingRun(agent(), env, seed=3)
    updates = [run.step() for _ in range(300)]
    assert updates[0].episodes == 0 and all(u.s_next >= 0 for u in updates)
    mid = run.done
    run.run(50)  # finishes the episode the steps began, then 49 in the kernel
    run.run(3_000)
    whole = agent()
    whole.fit(env, episodes=mid + 3_050, seed=3)
    assert run.done == mid + 3_050
    assert np.array_equal(whole.tables, run.agent.tables) and whole.q.any()
    # the steps' transitions are the model's
    mdp = qlearn.from_gymnasium(env)
    u = updates[5]
    live = mdp.prob[u.s, u.a] > 0
    assert u.s_next in mdp.next_state[u.s, u.a][live]


def test_rewards_that_would_carry_q_past_a_float_are_refused_counting_live_ones_only():
    """|Q| <= max |r| / (1 - gamma): 1e299 with gamma 0.99 would pass 1e300. A huge reward
    on a disallowed action, or on an outcome of probability 0, cannot happen: no refusal."""
    P = np.zeros((2, 2, 2))
    P[:, :, 1] = 1.0
    R = np.array([[-1e299, 0.0], [0.0, 0.0]])
    mdp = qlearn.FiniteMDP.from_arrays(P, R, terminal=[1])
    assert mdp.live_reward_bound == 1e299
    with pytest.raises(qlearn.UserError, match="rewards up to 1e[+]299 with gamma 0.99 give"):
        qlearn.QLearning(gamma=0.99).fit(mdp, episodes=5, seed=0)
    masked = qlearn.FiniteMDP.from_arrays(P, R, terminal=[1], allowed=[[False, True], [True, True]])
    assert masked.live_reward_bound == 0.0
    qlearn.QLearning(gamma=0.99).fit(masked, episodes=5, seed=0)  # no refusal


def test_one_fit_for_every_table_learner_and_a_step_budget_only_where_it_counts_steps():
    """fit is TabularAgent's alone: the Dyna learners take a budget of real steps,
    the others refuse one in one line, and every learner needs episodes or steps."""
    assert qlearn.DynaQ.fit is qlearn.QLearning.fit is qlearn.SarsaLambda.fit
    with pytest.raises(qlearn.UserError, match="steps is for the learners that count real"):
        qlearn.QLearning().fit("taxi", steps=100, seed=0)
    with pytest.raises(qlearn.UserError, match="^give episodes$"):
        qlearn.TreeBackup().fit("taxi", seed=0)
    with pytest.raises(qlearn.UserError, match="give episodes, steps or both"):
        qlearn.DynaQ().fit("taxi", seed=0)
    r = qlearn.DynaQ(planning_steps=2).fit("taxi", steps=700, seed=0)
    assert r.steps == 700 and r.episodes == len(r.returns) >= 1


def test_the_table_and_linear_agents_share_one_save_and_one_load(tmp_path):
    """save and load are SavedAgent's alone; a family's root loads any of its
    learners' files, a learner's own class refuses another's (even its subclass's)."""
    from qlearn.agents.base import SavedAgent

    for cls in (qlearn.QLearning, qlearn.DynaQ, qlearn.SarsaLambda, qlearn.LinearQ):
        assert cls.save is SavedAgent.save and cls.load.__func__ is SavedAgent.load.__func__
    plus = qlearn.DynaQPlus(planning_steps=2)
    plus.fit("frozenlake", episodes=20, seed=0)
    path = tmp_path / "plus.npz"
    plus.save(path)
    back = qlearn.TabularAgent.load(path)
    assert type(back) is qlearn.DynaQPlus and np.array_equal(back.q, plus.q)
    assert (back.env_id, back.seed) == (plus.env_id, 0)
    with pytest.raises(qlearn.ModelFileError, match="holds a dyna-q-plus agent, not dyna-q"):
        qlearn.DynaQ.load(path)
    with pytest.raises(qlearn.ModelFileError, match="not a qlearn linear|linear"):
        qlearn.LinearAgent.load(path)
    with pytest.raises(UserError, match="QLearning has not been trained: nothing to save"):
        qlearn.QLearning().save(tmp_path / "none.npz")
    assert not (tmp_path / "none.npz").exists()
