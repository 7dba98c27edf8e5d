"""Every picture against its baseline image, and the numbers behind each."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from figures import assert_looks_like
from qlearn.apps.factory import optimal_route
from qlearn.apps.factory.plots import positions, route_figure
from qlearn.book.chapter8 import figure_8_2
from qlearn.envs.grids import grid_of
from qlearn.plots import learning_curves, moving_average
from qlearn.plots.book import book_figure
from qlearn.plots.grids import disagreements, grid_policy_figure
from qlearn.plots.policy import has_policy_picture, policy_picture
from qlearn.plots.taxi import decode, greedy_episode, taxi_strip


@pytest.fixture(scope="module")
def frozen():
    mdp = qlearn.from_gymnasium("FrozenLake-v1")
    plan = qlearn.value_iteration(mdp, 0.99)
    agent = qlearn.QLearning(**qlearn.envs.registry.recommended("FrozenLake-v1"))
    agent.fit(mdp, episodes=20_000, seed=0)
    return mdp, plan, agent


def test_grids_are_known_and_their_cells_read_right():
    g = grid_of("FrozenLake8x8-v1")
    assert g.shape == (8, 8) and g.letter(63) == "G" and not g.acted(63)
    cliff = grid_of("CliffWalking-v1")
    assert cliff.shape == (4, 12) and cliff.letter(37) == "C" and cliff.moves[0] == (-1, 0)
    assert grid_of("qlearn/SlipGrid-v0").letter(3) == "G"
    assert grid_of("FrozenLake-v1", {"desc": ["SF", "HG"]}).cells == ("SF", "HG")
    assert grid_of("Taxi-v4") is None and grid_of(None) is None


def test_disagreements_are_the_certificate_s(frozen):
    mdp, plan, agent = frozen
    framed = disagreements(grid_of(mdp.env_id), plan.optimal_actions(), agent.policy())
    cert = qlearn.optimality(mdp, agent.policy(), gamma=0.99)
    live = mdp.reachable() & np.array([grid_of(mdp.env_id).acted(s) for s in range(16)])
    assert framed[live].sum() == round((1 - cert.agreement) * cert.states_checked)
    assert not disagreements(grid_of(mdp.env_id), plan.optimal_actions(), plan.policy).any()


def test_the_grid_figure_looks_as_it_did(frozen, tmp_path):
    mdp, plan, agent = frozen
    n = grid_policy_figure(grid_of(mdp.env_id), plan, agent.q, tmp_path / "g.png", title="t")
    assert n == int(
        disagreements(grid_of(mdp.env_id), plan.optimal_actions(), agent.policy()).sum()
    )
    assert_looks_like(tmp_path / "g.png", "frozenlake_policy.png")


def test_taxi_decode_is_gymnasium_s():
    env = gym.make("Taxi-v4").unwrapped
    assert all(tuple(env.decode(s)) == decode(s) for s in range(500))


def test_the_taxi_strip_is_the_optimal_episode(tmp_path):
    mdp = qlearn.from_gymnasium("taxi")
    plan = qlearn.value_iteration(mdp, 0.6)
    steps = greedy_episode(mdp, plan.policy, seed=1)
    assert steps[-1][1] is None and steps[-2][1] == 5  # a dropoff ends it
    assert decode(steps[-1][0])[2] == decode(steps[-1][0])[3]  # passenger at the destination
    n = taxi_strip(mdp, plan.policy, tmp_path / "t.png", seed=1)
    assert n == len(steps) - 1 == 12
    assert_looks_like(tmp_path / "t.png", "taxi_strip.png")
    with pytest.raises(qlearn.UserError, match="no policy picture"):
        one = qlearn.FiniteMDP.from_arrays(np.ones((1, 1, 1)), [[0.0]])
        cart = dataclasses.replace(one, env_id="Other-v0")
        policy_picture(cart, np.zeros((1, 1)), qlearn.value_iteration(cart, 0.5), tmp_path / "x")
    assert has_policy_picture(mdp)


def test_the_route_figure(tmp_path):
    result = optimal_route("L1", "L9")
    assert positions(result.locations)[8].tolist() == [2.0, -2.0]
    route_figure(result, tmp_path / "r.png")
    assert_looks_like(tmp_path / "r.png", "factory_route.png")


def test_learning_curves_are_the_runs_moving_averages(tmp_path):
    mdp = qlearn.from_gymnasium("taxi")
    agents = [qlearn.QLearning(alpha=0.1, gamma=0.6, epsilon=0.1) for _ in range(3)]
    results = qlearn.fit_many(agents, mdp, episodes=3_000, seeds=[0, 1, 2])
    smooth = learning_curves(results, tmp_path / "c.png", optimum=7.9, window=50)
    np.testing.assert_allclose(smooth[1], moving_average(results[1].returns, 50))
    direct = np.convolve(results[2].returns, np.ones(50) / 50, mode="valid")
    np.testing.assert_allclose(smooth[2], direct, rtol=1e-9, atol=1e-9)
    assert_looks_like(tmp_path / "c.png", "taxi_curves.png")


def test_the_book_figure_looks_as_it_did(tmp_path):
    fig = figure_8_2(runs=5, seed=0)
    book_figure(fig, tmp_path / "b.png")
    assert_looks_like(tmp_path / "b.png", "book_8_2.png")
    assert len(fig.series["50"].runs) == 5 and fig.series["50"].mean[2] < 40
