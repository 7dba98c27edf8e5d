"""LinearSarsa and LinearQ over tile-coded states: the kernels equal the plain-Python
loop on the same env, bit for bit; both equal a NumPy port of the book's boxed
"Sarsa(lambda) with binary features" (dense arrays, the same draws); Mountain Car is
learned; files keep everything and refuse what is not theirs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn.agents.linear import classic_env
from qlearn.kernels.classic import Classic
from qlearn.kernels.traces import TRACE_FLOOR
from qlearn.seeding import streams


class Wrapped(gym.Wrapper):
    """A wrapper qlearn does not know: the env goes to the Python loop."""


VARIANTS = [
    (qlearn.LinearSarsa, {"lam": 0.9}),
    (qlearn.LinearQ, {"lam": 0.8, "epsilon": 0.1, "trace": "accumulating"}),
    (qlearn.LinearSarsa, {"lam": 0.5, "trace": "dutch", "hashed_size": 4096}),
]


@pytest.mark.parametrize("env_id", ["MountainCar-v0", "CartPole-v1"])
@pytest.mark.parametrize("cls, kwargs", VARIANTS)
def test_kernel_equals_the_python_loop(env_id, cls, kwargs):
    kernel, loop = cls(**kwargs), cls(**kwargs)
    a = kernel.fit(env_id, episodes=40, seed=2, progress=False)
    b = loop.fit(Wrapped(gym.make(env_id)), episodes=40, seed=2, progress=False)
    assert np.array_equal(kernel.weights, loop.weights)
    assert np.array_equal(a.lengths, b.lengths) and np.array_equal(a.returns, b.returns)
    if kernel.features.hashed_size:
        assert np.array_equal(
            kernel.features.arrays()["iht_keys"], loop.features.arrays()["iht_keys"]
        )


def _boxed(env, coder, c, episodes, seed, watkins):
    """Sutton and Barto's boxed Sarsa(lambda) with binary features (section 12.7),
    dense, tiles from the coder; Watkins: max target, traces cut after exploring."""
    A = env.action_space.n
    w, rs = np.zeros(coder.n_features * A), streams(seed)
    rng = rs.agent_rng

    def feats(x):
        base = coder.tiles(np.asarray(x, float))
        return [base * A + a for a in range(A)]

    def values(F):
        return np.array([sum(w[i] for i in F[a]) for a in range(A)])

    def choose(q):
        u, v = rng.random(), rng.random()
        if u < c.epsilon:
            return int(v * A)
        ties = np.flatnonzero(q == q.max())
        return int(ties[int(v * len(ties))])

    lengths = []
    for i in range(episodes):
        x, _ = env.reset(seed=rs.env_seed if i == 0 else None)
        z, F = np.zeros_like(w), feats(x)
        a, t = choose(values(F)), 0
        while True:
            x2, r, term, trunc, _ = env.step(a)
            t += 1
            a2, v = 0, 0.0
            if not term:
                F2 = feats(x2)
                q2 = values(F2)
                if watkins:
                    v = q2.max()
                else:
                    a2 = choose(q2)
                    v = q2[a2]
            delta = r + c.gamma * v - values(F)[a]
            if c.trace == "replacing":
                z[F[a]] = 1.0
            else:
                z[F[a]] += 1.0
            w += (c.alpha * delta) * z
            if term or trunc:
                break
            q2 = values(F2)
            if watkins:
                a2 = choose(q2)
                z = z * (c.gamma * c.lam) if q2[a2] == q2.max() else np.zeros_like(z)
            else:
                z = z * (c.gamma * c.lam)
            z[np.abs(z) < TRACE_FLOOR] = 0.0
            F, a = F2, a2
        lengths.append(t)
    return w, np.array(lengths)


@pytest.mark.parametrize(
    "cls, kwargs",
    [
        (qlearn.LinearSarsa, {"lam": 0.0}),
        (qlearn.LinearSarsa, {"lam": 0.9}),
        (qlearn.LinearQ, {"lam": 0.7, "epsilon": 0.1, "trace": "accumulating"}),
    ],
)
def test_the_kernel_is_the_book_s_boxed_algorithm(cls, kwargs):
    """On the book's task: Gymnasium's Mountain Car with no time limit."""
    agent = cls(**kwargs)
    result = agent.fit(gym.make("MountainCar-v0").unwrapped, episodes=6, seed=3, progress=False)
    coder = qlearn.TileCoder(agent.features.low, agent.features.high, 8, 8)
    w, lengths = _boxed(
        gym.make("MountainCar-v0").unwrapped, coder, agent.config, 6, 3, cls is qlearn.LinearQ
    )
    assert np.array_equal(result.lengths, lengths)
    assert np.array_equal(agent.weights, w)


def test_mountain_car_is_learned():
    """The book's settings (8 tilings of 8 x 8, alpha 0.5/8, lambda 0.9, epsilon 0):
    after 200 episodes the greedy car gets up the hill within Gymnasium's 200 steps
    every time, in about the book's 100-odd steps."""
    agent = qlearn.LinearSarsa(lam=0.9)
    result = agent.fit(gym.make("MountainCar-v0").unwrapped, episodes=200, seed=0, progress=False)
    assert result.lengths[:5].mean() > 300 and result.lengths[-20:].mean() < 160
    report = agent.evaluate("MountainCar-v0", episodes=30, seed=5)
    assert report.mean_return > -170 and report.truncation_rate == 0.0
    xs, ys, cost = agent.cost_to_go(30)
    assert cost.shape == (30, 30) and cost.max() > 50  # far from the goal: many steps to go


def test_save_load_and_warm_start(tmp_path):
    agent = qlearn.LinearQ(lam=0.5, hashed_size=2048)
    agent.fit("MountainCar-v0", episodes=10, seed=1, progress=False)
    path = tmp_path / "car.npz"
    agent.save(path)
    back = qlearn.LinearAgent.load(path)
    assert type(back) is qlearn.LinearQ and back.config == agent.config
    assert np.array_equal(back.weights, agent.weights)
    assert np.array_equal(back.features.arrays()["iht_keys"], agent.features.arrays()["iht_keys"])
    for obs in ([-0.5, 0.0], [0.3, 0.05], [-1.1, -0.06]):
        assert np.array_equal(back.q_values(obs), agent.q_values(obs))
    # continuing the loaded agent is continuing the saved one
    agent.fit("MountainCar-v0", episodes=5, seed=9, progress=False, warm_start=True)
    back.fit("MountainCar-v0", episodes=5, seed=9, progress=False, warm_start=True)
    assert np.array_equal(back.weights, agent.weights)
    with pytest.raises(qlearn.ModelFileError, match="holds a linear-q agent, not linear-sarsa"):
        qlearn.LinearSarsa.load(path)


def test_which_envs_run_in_the_kernel():
    assert classic_env(gym.make("MountainCar-v0")) == (Classic.MOUNTAIN_CAR, 200)
    assert classic_env(gym.make("CartPole-v1").unwrapped) == (Classic.CARTPOLE, 0)
    assert classic_env(gym.make("MountainCar-v0", goal_velocity=0.1)) is None
    assert classic_env(Wrapped(gym.make("CartPole-v1"))) is None
    assert classic_env(gym.make("Acrobot-v1")) is None
    # the book's reward (0 a step, -1 at the end) is not the kernel's CartPole
    assert classic_env(gym.make("CartPole-v1", sutton_barto_reward=True)) is None
    env = gym.make("CartPole-v1")
    assert classic_env(env) == (Classic.CARTPOLE, 500)
    first = env.reset(seed=3)[0]
    assert np.array_equal(env.reset(seed=3)[0], first)  # the probe left the env alone


def test_any_box_env_trains_in_the_python_loop():
    agent = qlearn.LinearSarsa(epsilon=0.1, tilings=4, tiles_per_dim=4)
    result = agent.fit("Acrobot-v1", episodes=3, seed=0, progress=False)
    assert result.episodes == 3 and agent.features.dims == 6
    assert agent.weights.shape == (agent.features.n_features * 3,)


@pytest.mark.parametrize(
    "env, message",
    [
        ("taxi", "finitely many states: use a tabular agent"),
        ("Pendulum-v1", "needs Discrete actions"),
    ],
)
def test_envs_it_cannot_learn_are_refused(env, message):
    with pytest.raises(qlearn.UserError, match=message):
        qlearn.LinearSarsa().fit(env, episodes=1)


def test_an_unbounded_box_needs_a_coder():
    class Unbounded(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (2,))
        action_space = gym.spaces.Discrete(2)

    with pytest.raises(qlearn.UserError, match="unbounded .*give features=TileCoder"):
        qlearn.LinearSarsa().fit(Unbounded(), episodes=1)
    with pytest.raises(qlearn.UserError, match="the tile coder has 3 variables"):
        qlearn.LinearSarsa(features=qlearn.TileCoder([0, 0, 0], [1, 1, 1])).fit(
            "MountainCar-v0", episodes=1
        )
