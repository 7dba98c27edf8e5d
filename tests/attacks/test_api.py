"""Bad calls of the public API: each raises a UserError (or its ModelFileError) that
names the bad value, never another exception."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn import UserError
from qlearn.apps.factory import factory_mdp, optimal_route, reward_matrix
from qlearn.apps.tictactoe import TicTacToeEnv, tictactoe_mdp, train_tictactoe
from qlearn.apps.tictactoe.training import TicTacToeTraining
from qlearn.apps.traffic import Intersection
from qlearn.envs.mazes import MazeEnv, maze_mdp, scaled
from qlearn.seeding import streams

P2 = np.zeros((2, 1, 2))
P2[:, 0, 1] = 1.0
R2 = np.zeros((2, 1))


def ONE(s, a):
    return [(1.0, 1, 0.0, True)]


CALLS = {
    "maze unknown": lambda: MazeEnv(maze="labyrinth"),
    "maze change on a still maze": lambda: MazeEnv(maze="dyna", change_at=10),
    "maze change 0": lambda: MazeEnv(maze="blocking", change_at=0),
    "maze change bool": lambda: MazeEnv(maze="blocking", change_at=True),
    "maze change text": lambda: MazeEnv(maze="shortcut", change_at="100"),
    "maze change float": lambda: MazeEnv(maze="shortcut", change_at=1.5),
    "maze scale 0": lambda: MazeEnv(scale=0),
    "maze scale float": lambda: MazeEnv(scale=1.5),
    "maze scale bool": lambda: maze_mdp(scale=True),
    "maze render mode": lambda: MazeEnv(render_mode="human"),
    "maze layout ragged": lambda: maze_mdp(("S.", "..G")),
    "maze layout no goal": lambda: maze_mdp(("S.", "..")),
    "maze layout two starts": lambda: maze_mdp(("SS", ".G")),
    "maze layout letter": lambda: maze_mdp(("SX", ".G")),
    "maze layout empty": lambda: maze_mdp(()),
    "maze scaled negative": lambda: scaled(("SG",), -2),
    "dyna planning negative": lambda: qlearn.DynaQ(planning_steps=-1),
    "dyna planning float": lambda: qlearn.DynaQ(planning_steps=1.5),
    "dyna planning bool": lambda: qlearn.DynaQ(planning_steps=True),
    "dyna planning text": lambda: qlearn.DynaQ(planning_steps="5"),
    "dyna planning huge": lambda: qlearn.DynaQ(planning_steps=10**7),
    "dyna kappa negative": lambda: qlearn.DynaQPlus(kappa=-1e-3),
    "dyna kappa nan": lambda: qlearn.DynaQPlus(kappa=float("nan")),
    "dyna kappa inf": lambda: qlearn.DynaQPlus(kappa=float("inf")),
    "dyna kappa text": lambda: qlearn.DynaQPlus(kappa="small"),
    "dyna theta negative": lambda: qlearn.PrioritizedSweeping(theta=-1.0),
    "dyna theta nan": lambda: qlearn.PrioritizedSweeping(theta=float("nan")),
    "dyna model unknown": lambda: qlearn.DynaQ(model="exact"),
    "dyna config of another kind": lambda: qlearn.DynaQ(qlearn.TabularConfig()),
    "dyna fit neither": lambda: qlearn.DynaQ().fit("dynamaze"),
    "dyna fit steps 0": lambda: qlearn.DynaQ().fit("dynamaze", steps=0),
    "dyna fit steps float": lambda: qlearn.DynaQ().fit("dynamaze", steps=2.5),
    "dyna fit steps huge": lambda: qlearn.DynaQ().fit("dynamaze", steps=10**13),
    "dyna planning past 10,000": lambda: qlearn.DynaQ(planning_steps=10_001),
    "dyna fit episodes 0": lambda: qlearn.DynaQ().fit("dynamaze", episodes=0, steps=5),
    "dyna fit continuous": lambda: qlearn.DynaQ().fit("CartPole-v1", episodes=1),
    "dyna model untrained": lambda: qlearn.DynaQ().model,
    "dyna model policy untrained": lambda: qlearn.DynaQ().model_policy(),
    "dyna warm start other shape": lambda: _dyna().fit("taxi", episodes=1, warm_start=True),
    "dyna layout": lambda: _dyna().learn_model(maze_mdp(), 1, streams(0), False, layout=1),
    "alpha nan": lambda: qlearn.QLearning(alpha=float("nan")),
    "alpha string": lambda: qlearn.QLearning(alpha="fast"),
    "gamma None": lambda: qlearn.QLearning(gamma=None),
    "epsilon list": lambda: qlearn.QLearning(epsilon=[0.1]),
    "penalty inf": lambda: qlearn.QLearning(penalty_threshold=float("inf")),
    "unknown keyword": lambda: qlearn.Sarsa(lambda_=0.9),
    "config of another kind": lambda: qlearn.QLearning(qlearn.DQNConfig()),
    "schedule kind": lambda: qlearn.Schedule("cubic", 1.0, 0.0),
    "linear no episodes": lambda: qlearn.linear(1.0, 0.1, episodes=0),
    "exponential decay 2": lambda: qlearn.exponential(1.0, 0.1, decay=2.0),
    "schedule text": lambda: qlearn.Schedule.parse("slow"),
    "fit episodes float": lambda: qlearn.QLearning().fit("taxi", episodes=1.5),
    "fit episodes huge": lambda: qlearn.QLearning().fit("taxi", episodes=10**13),
    "fit seed float": lambda: qlearn.QLearning().fit("taxi", episodes=1, seed=1.5),
    "fit seed bool": lambda: qlearn.QLearning().fit("taxi", episodes=1, seed=True),
    "fit env number": lambda: qlearn.QLearning().fit(42, episodes=1),
    "fit env unknown": lambda: qlearn.QLearning().fit("Nope-v9", episodes=1),
    "fit continuous": lambda: qlearn.QLearning().fit("CartPole-v1", episodes=1),
    "fit box2d": lambda: qlearn.QLearning().fit("LunarLander-v3", episodes=1),
    "fit huge rewards": lambda: qlearn.QLearning().fit(
        qlearn.FiniteMDP.from_arrays(P2, np.full((2, 1), 1e308), max_steps=5), episodes=1
    ),
    "fit never ends": lambda: qlearn.QLearning().fit(
        qlearn.FiniteMDP.from_arrays(P2, R2), episodes=1
    ),
    "act untrained": lambda: qlearn.QLearning().act(0),
    "act out of range": lambda: _trained().act(99),
    "act negative": lambda: _trained().act(-1),
    "act float": lambda: _trained().act(1.0),
    "save untrained": lambda: qlearn.QLearning().save("x.npz"),
    "load missing": lambda: qlearn.TabularAgent.load("/nonexistent/x.npz"),
    "warm start other shape": lambda: _trained().fit("taxi", episodes=1, warm_start=True),
    "fit_many lengths": lambda: qlearn.fit_many(
        [qlearn.QLearning()], "taxi", episodes=1, seeds=[0, 1]
    ),
    "fit_many live env": lambda: qlearn.fit_many(
        [qlearn.QLearning()], "CartPole-v1", episodes=1, seeds=[0]
    ),
    "evaluate episodes 0": lambda: qlearn.evaluate("random", "taxi", episodes=0),
    "evaluate epsilon 2": lambda: qlearn.evaluate("random", "taxi", epsilon=2),
    "evaluate gamma 2": lambda: qlearn.evaluate(np.zeros(500, int), "taxi", gamma=2),
    "evaluate policy shape": lambda: qlearn.evaluate(np.zeros(3, int), "taxi"),
    "evaluate policy name": lambda: qlearn.evaluate("greedy", "taxi"),
    "evaluate huge": lambda: qlearn.evaluate("random", "taxi", episodes=10**13),
    "optimality shape": lambda: qlearn.optimality(qlearn.from_gymnasium("taxi"), [0], gamma=0.6),
    "value_iteration gamma": lambda: qlearn.value_iteration(qlearn.from_gymnasium("taxi"), 1.5),
    "policy_iteration policy": lambda: qlearn.policy_iteration(
        qlearn.from_gymnasium("taxi"), 0.6, policy=[9] * 500
    ),
    "evaluate_policy range": lambda: qlearn.evaluate_policy(
        qlearn.from_gymnasium("taxi"), np.full(500, 7)
    ),
    "from_arrays terminal float": lambda: qlearn.FiniteMDP.from_arrays(P2, R2, terminal=[0.7]),
    "from_arrays terminal range": lambda: qlearn.FiniteMDP.from_arrays(P2, R2, terminal=[5]),
    "from_arrays P 2d": lambda: qlearn.FiniteMDP.from_arrays(np.zeros((2, 2)), R2),
    "from_arrays R shape": lambda: qlearn.FiniteMDP.from_arrays(P2, np.zeros(5)),
    "from_arrays nan P": lambda: qlearn.FiniteMDP.from_arrays(np.full((2, 1, 2), np.nan), R2),
    "from_arrays inf R": lambda: qlearn.FiniteMDP.from_arrays(P2, np.full((2, 1), np.inf)),
    "from_arrays initial": lambda: qlearn.FiniteMDP.from_arrays(P2, R2, initial=[2, -1]),
    "from_arrays max_steps": lambda: qlearn.FiniteMDP.from_arrays(P2, R2, max_steps=-3),
    "from_function states 0": lambda: qlearn.FiniteMDP.from_function(0, 1, ONE, initial=0),
    "from_function states bool": lambda: qlearn.FiniteMDP.from_function(True, 1, ONE, initial=0),
    "from_function actions float": lambda: qlearn.FiniteMDP.from_function(2, 1.5, ONE, initial=0),
    "from_function not callable": lambda: qlearn.FiniteMDP.from_function(2, 1, [ONE], initial=0),
    "from_function returns None": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: None, initial=0
    ),
    "from_function returns empty": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [], initial=0
    ),
    "from_function returns text": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: "1.0, 1, 0, True", initial=0
    ),
    "from_function 3-tuple": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 1, 0.0)], initial=0
    ),
    "from_function next state range": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 2, 0.0, True)], initial=0
    ),
    "from_function next state float": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 1.0, 0.0, True)], initial=0
    ),
    "from_function probability text": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [("all", 1, 0.0, True)], initial=0
    ),
    "from_function probability nan": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(float("nan"), 1, 0.0, True)], initial=0
    ),
    "from_function probability negative": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.5, 1, 0.0, True), (-0.5, 0, 0.0, False)], initial=0
    ),
    "from_function sum 0.5": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(0.5, 1, 0.0, True)], initial=0
    ),
    "from_function reward inf": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 1, float("inf"), True)], initial=0
    ),
    "from_function terminated text": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 1, 0.0, "yes")], initial=0
    ),
    "from_function terminated 2": lambda: qlearn.FiniteMDP.from_function(
        2, 1, lambda s, a: [(1.0, 1, 0.0, 2)], initial=0
    ),
    "from_function initial range": lambda: qlearn.FiniteMDP.from_function(2, 1, ONE, initial=5),
    "from_function initial shape": lambda: qlearn.FiniteMDP.from_function(2, 1, ONE, initial=[1.0]),
    "from_function initial sum": lambda: qlearn.FiniteMDP.from_function(
        2, 1, ONE, initial=[0.5, 0.2]
    ),
    "from_function allowed shape": lambda: qlearn.FiniteMDP.from_function(
        2, 1, ONE, initial=0, allowed=[True]
    ),
    "from_gymnasium fickle": lambda: qlearn.from_gymnasium("taxi", fickle_passenger=True),
    "from_gymnasium no P": lambda: qlearn.from_gymnasium("CartPole-v1"),
    "from_gymnasium keyword": lambda: qlearn.from_gymnasium("taxi", colour="red"),
    "DQN batch float": lambda: qlearn.DQN(batch_size=1.5),
    "DQN batch > buffer": lambda: qlearn.DQN(batch_size=1000, buffer_size=10),
    "DQN tau inf": lambda: qlearn.DQN(tau=float("inf")),
    "DQN tau 0": lambda: qlearn.DQN(tau=0.0),
    "DQN target interval 0": lambda: qlearn.DQN(target_update_interval=0),
    "DQN old target_update": lambda: qlearn.DQN(target_update=0.01),
    "DQN hidden text": lambda: qlearn.DQN(hidden="64"),
    "DQN hidden huge": lambda: qlearn.DQN(hidden=(10**11,)).fit("CartPole-v1", steps=1),
    "DQN buffer huge": lambda: qlearn.DQN(buffer_size=10**10).fit("CartPole-v1", steps=1),
    "DQN steps 0": lambda: qlearn.DQN().fit("CartPole-v1", steps=0),
    "DQN resume without checkpoint": lambda: qlearn.DQN().fit("CartPole-v1", steps=1, resume=True),
    "DQN continuous actions": lambda: qlearn.DQN().fit("Pendulum-v1", steps=1),
    "DQN act untrained": lambda: qlearn.DQN().act(np.zeros(4)),
    "DQN load device": lambda: qlearn.DQN.load("x.safetensors", device="banana"),
    "DQN config and keywords": lambda: qlearn.DQN(qlearn.DQNConfig(), lr=0.1),
    # Issue 27: many seeds at once.
    "DQN fit_many no seeds": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[], steps=1),
    "DQN fit_many seed twice": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[3, 3], steps=1),
    "DQN fit_many seed negative": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[-2], steps=1),
    "DQN fit_many seed float": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[0.5], steps=1),
    "DQN fit_many seed bool": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[True], steps=1),
    "DQN fit_many seeds text": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds="0-3", steps=1),
    "DQN fit_many seeds int": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=20, steps=1),
    "DQN fit_many steps 0": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[0], steps=0),
    "DQN fit_many steps text": lambda: qlearn.DQN().fit_many("CartPole-v1", seeds=[0], steps="9"),
    "DQN fit_many unknown env": lambda: qlearn.DQN().fit_many("Nope-v9", seeds=[0], steps=1),
    "DQN fit_many env by hand": lambda: qlearn.DQN().fit_many(
        gym.make("CartPole-v1").unwrapped.__class__(), seeds=[0], steps=1
    ),
    "DQN fit_many continuous": lambda: qlearn.DQN().fit_many("Pendulum-v1", seeds=[0], steps=1),
    "DQN fit_many too many": lambda: qlearn.DQN(buffer_size=10**9).fit_many(
        "CartPole-v1", seeds=range(5000), steps=1
    ),
    "fit_many mixed kinds": lambda: qlearn.fit_many(
        [qlearn.QLearning(), qlearn.DQN()], "taxi", seeds=[0, 1], episodes=1
    ),
    "fit_many DQN episodes": lambda: qlearn.fit_many([qlearn.DQN()], "taxi", seeds=[0], episodes=5),
    "fit_many tabular steps": lambda: qlearn.fit_many(
        [qlearn.QLearning()], "taxi", seeds=[0], steps=5
    ),
    "fit_many DQN seeds short": lambda: qlearn.fit_many(
        [qlearn.DQN(), qlearn.DQN()], "CartPole-v1", seeds=[0], steps=5
    ),
    "factory end": lambda: factory_mdp("L99"),
    "factory matrix shape": lambda: factory_mdp("L1", np.zeros((3, 3))),
    "factory nan": lambda: factory_mdp("L1", np.full((9, 9), np.nan)),
    "corridor to itself": lambda: reward_matrix(["A"], [("A", "A")]),
    "route unknown": lambda: optimal_route("L1", "Lx"),
    "route iterations": lambda: optimal_route("L1", "L9", iterations=0),
    "route layout missing": lambda: optimal_route("L1", "L9", layout="/nonexistent.csv"),
    "tictactoe side": lambda: tictactoe_mdp("z"),
    "tictactoe opponent": lambda: tictactoe_mdp("x", "clever"),
    "tictactoe starts": lambda: tictactoe_mdp("x", "random", starts="some"),
    "tictactoe env render": lambda: TicTacToeEnv(render_mode="rgb_array"),
    "tictactoe env action": lambda: _stepped(TicTacToeEnv(), 9),
    "tictactoe train episodes": lambda: train_tictactoe("x", TicTacToeTraining(episodes=0)),
    "seed text": lambda: qlearn.evaluate("random", "taxi", seed="seven"),
    # the second round (issue 24)
    "from_gymnasium number": lambda: qlearn.from_gymnasium(42),
    "from_gymnasium None": lambda: qlearn.from_gymnasium(None),
    "load None": lambda: qlearn.QLearning.load(None),
    "load number": lambda: qlearn.TabularAgent.load(3),
    "load empty path": lambda: qlearn.TabularAgent.load(""),
    "save None": lambda: _trained().save(None),
    "DQN load None": lambda: qlearn.DQN.load(None),
    "DQN act nan": lambda: _dqn().act([np.nan] * 4),
    "DQN act inf": lambda: _dqn().act(np.array([0.0, np.inf, 0.0, 0.0], np.float32)),
    "DQN act text": lambda: _dqn().act(["a", "b", "c", "d"]),
    "DQN q_values nan": lambda: _dqn().q_values(np.array([[0.0] * 4, [np.nan] * 4])),
    "DQN evaluate nan env": lambda: qlearn.evaluate(_dqn(), _NanObservations()),
    "Traffic env action 2": lambda: _stepped(gym.make("qlearn/Traffic-v0", queue_cap=3), 2),
    "Traffic arrival tiny": lambda: Intersection(arrival_rates=(1e-300, 0.1)),
    "config gamma text": lambda: qlearn.QLearning(gamma="0.6"),
    "config gamma bool": lambda: qlearn.QLearning(gamma=True),
    "config zero_sum text": lambda: qlearn.QLearning(zero_sum="yes"),
    "config penalty text": lambda: qlearn.QLearning(penalty_threshold="-10"),
    # issue 26: n-step, traces, tile coding, linear learners
    "n-step n 0": lambda: qlearn.NStepSarsa(n=0),
    "n-step n huge": lambda: qlearn.TreeBackup(n=10**6),
    "n-step n text": lambda: qlearn.NStepSarsa(n="4"),
    "tree target epsilon 2": lambda: qlearn.TreeBackup(target_epsilon=2.0),
    "tree target epsilon text": lambda: qlearn.TreeBackup(target_epsilon="0"),
    "lambda negative": lambda: qlearn.SarsaLambda(lam=-0.1),
    "lambda nan": lambda: qlearn.WatkinsQLambda(lam=float("nan")),
    "lambda bool": lambda: qlearn.SarsaLambda(lam=True),
    "trace unknown": lambda: qlearn.SarsaLambda(trace="sticky"),
    "sarsa-lambda on a Box env": lambda: qlearn.SarsaLambda().fit(
        gym.make("CartPole-v1"), episodes=1
    ),
    "tree-backup first episode negative": lambda: qlearn.TreeBackup().fit(
        "taxi", episodes=1, first_episode=-1
    ),
    "tiles low above high": lambda: qlearn.TileCoder([1.0], [0.0]),
    "tiles lengths": lambda: qlearn.TileCoder([0.0, 0.0], [1.0]),
    "tiles text": lambda: qlearn.TileCoder("ab", "cd"),
    "tiles inf": lambda: qlearn.TileCoder([0.0], [np.inf]),
    "tiles tilings 0": lambda: qlearn.TileCoder([0.0], [1.0], tilings=0),
    "tiles per dim float": lambda: qlearn.TileCoder([0.0], [1.0], tiles_per_dim=2.5),
    "tiles too many": lambda: qlearn.TileCoder([0.0] * 10, [1.0] * 10, tiles_per_dim=100),
    "tiles hashed 0": lambda: qlearn.TileCoder([0.0], [1.0], hashed_size=0),
    "tiles hashed huge": lambda: qlearn.TileCoder([0.0], [1.0], hashed_size=10**15),
    "tiles point nan": lambda: qlearn.TileCoder([0.0], [1.0]).tiles([np.nan]),
    "tiles point length": lambda: qlearn.TileCoder([0.0], [1.0]).tiles([0.1, 0.2]),
    "tiles ints dense": lambda: qlearn.TileCoder([0.0], [1.0]).tiles([0.1], [3]),
    "tiles ints many": lambda: qlearn.TileCoder([0.0], [1.0], hashed_size=64).tiles([0.1], [1] * 9),
    "linear alpha 0": lambda: qlearn.LinearSarsa(alpha=0.0),
    "linear lam 2": lambda: qlearn.LinearSarsa(lam=2.0),
    "linear tilings 0": lambda: qlearn.LinearSarsa(tilings=0),
    "linear features text": lambda: qlearn.LinearSarsa(features="tiles"),
    "linear on taxi": lambda: qlearn.LinearSarsa().fit("taxi", episodes=1),
    "linear on pendulum": lambda: qlearn.LinearQ().fit("Pendulum-v1", episodes=1),
    "linear episodes 0": lambda: qlearn.LinearSarsa().fit("MountainCar-v0", episodes=0),
    "linear untrained act": lambda: qlearn.LinearSarsa().act([0.0, 0.0]),
    "linear act nan": lambda: _linear().act([np.nan, 0.0]),
    "linear act length": lambda: _linear().act([0.0]),
    "linear cost resolution 0": lambda: _linear().cost_to_go(0),
    "linear wrong dims": lambda: qlearn.LinearSarsa(features=qlearn.TileCoder([0], [1])).fit(
        "MountainCar-v0", episodes=1
    ),
    "linear warm start other env": lambda: _linear().fit(
        "CartPole-v1", episodes=1, warm_start=True
    ),
    "linear load number": lambda: qlearn.LinearAgent.load(3),
}

_LINEAR: list[qlearn.LinearSarsa] = []


def _linear() -> qlearn.LinearSarsa:
    if not _LINEAR:
        agent = qlearn.LinearSarsa()
        agent.fit("MountainCar-v0", episodes=2, seed=0, progress=False)
        _LINEAR.append(agent)
    return _LINEAR[0]


_DQN: list[qlearn.DQN] = []


def _dqn() -> qlearn.DQN:
    if not _DQN:  # one small trained network for every DQN case
        agent = qlearn.DQN(hidden=(8,), learning_starts=50, batch_size=8)
        agent.fit("CartPole-v1", steps=100, seed=0, progress=False)
        _DQN.append(agent)
    return _DQN[0]


class _NanObservations(gym.Wrapper):
    """CartPole whose observations turn to NaN after the reset."""

    def __init__(self) -> None:
        super().__init__(gym.make("CartPole-v1"))

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return np.full_like(obs, np.nan), reward, terminated, truncated, info


def _trained():
    agent = qlearn.QLearning()
    agent.fit("FrozenLake-v1", episodes=5, seed=0)
    return agent


def _dyna():
    agent = qlearn.DynaQ()
    agent.fit("dynamaze", episodes=2, seed=0)
    return agent


def _stepped(env, action):
    env.reset(seed=0)
    return env.step(action)


@pytest.mark.parametrize("name", sorted(CALLS))
def test_a_bad_call_raises_a_user_error(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError) as raised:
        CALLS[name]()
    message = str(raised.value)
    assert message and "\n" not in message


def test_there_are_many_bad_calls():
    assert len(CALLS) >= 76 + 16 + 22 + 40 + 18 + 21  # issue 9's, mazes', Dyna's, 26's, 27's, 28's
