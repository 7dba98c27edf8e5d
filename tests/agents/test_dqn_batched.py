"""Many DQN seeds at once: each seed of a batch is the learner it is alone (its first
weights, its own buffer, gradient, clipping and Adam moments, the same in distribution
over seeds 0-39), a batch is reproducible bit for bit, and seeds stop on their own."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
stats = pytest.importorskip("scipy.stats")

import qlearn  # noqa: E402
from qlearn.agents.dqn import DQN  # noqa: E402
from qlearn.agents.dqn.learner import Learner  # noqa: E402
from qlearn.agents.dqn.network import QNetwork  # noqa: E402
from qlearn.agents.dqn.replay import ReplayBuffer  # noqa: E402

# A short pole: 60 steps an episode, solved at 50 in every selection episode; a net
# of 32 units learns it in about half the seeds in 1,500 steps, which gives a
# comparison of solved shares its power.
SHORT_POLE = "QlearnShortPole-v0"
gym.register(
    id=SHORT_POLE,
    entry_point="gymnasium.envs.classic_control.cartpole:CartPoleEnv",
    max_episode_steps=60,
    reward_threshold=50,
)
SHORT = dict(
    hidden=(32,), learning_starts=200, select_every=250, select_episodes=5, batch_size=32,
    exploration_fraction=0.3, lr=1e-2,
)  # fmt: skip


def _weights(agent):
    return [v.detach().numpy().copy() for v in agent.online.state_dict().values()]


def test_a_batch_is_reproducible_bit_for_bit():
    config = dict(hidden=(32,), learning_starts=300, select_every=500, select_episodes=3)
    runs = [DQN(**config).fit_many("CartPole-v1", seeds=[4, 9, 2], steps=1500) for _ in (0, 1)]
    (a, ra), (b, rb) = runs
    for x, y, rx, ry in zip(a, b, ra, rb, strict=True):
        assert all(np.array_equal(u, v) for u, v in zip(_weights(x), _weights(y), strict=True))
        for field in ("returns", "lengths", "end_steps", "losses", "eval_returns"):
            assert np.array_equal(getattr(rx, field), getattr(ry, field), equal_nan=True)
    assert [r.seed for r in ra] == [4, 9, 2]
    assert not np.array_equal(ra[0].returns, ra[1].returns)  # seeds of their own


def test_each_seed_starts_from_the_weights_its_fit_draws():
    """Before learning starts, a batched seed's network is its alone network."""
    config = dict(hidden=(16, 8), learning_starts=10_000, select_every=0)
    agents, _ = DQN(**config).fit_many("CartPole-v1", seeds=[3, 0], steps=50)
    for agent, seed in zip(agents, (3, 0), strict=True):
        alone = DQN(**config)
        alone.fit("CartPole-v1", steps=50, seed=seed, progress=False)
        pairs = zip(_weights(agent), _weights(alone), strict=True)
        assert all(np.array_equal(u, v) for u, v in pairs)


def _learners(n, max_grad_norm):
    """n Learners of one network each, and one Learner of the n stacked."""
    g = torch.Generator().manual_seed(1)
    nets = [QNetwork(4, 3, (8,), generators=[g]) for _ in range(n)]
    kw = dict(lr=0.01, double_dqn=True, max_grad_norm=max_grad_norm, tau=0.5,
              target_update_interval=1, device=torch.device("cpu"))  # fmt: skip
    states = [net.state_of(0) for net in nets]
    singles = [Learner(net, QNetwork(4, 3, (8,)), **kw) for net in nets]
    stacked = Learner(*(QNetwork.from_states(states, one_hot=False, dueling=False)
                        for _ in range(2)), **kw)  # fmt: skip
    return singles, stacked


def test_a_stacked_step_is_each_seed_s_own_step():
    """Loss, gradient, clipping (seed 0's rewards are large: only it is clipped), Adam
    and the soft target update of each seed as its own Learner would do them."""
    singles, stacked = _learners(3, max_grad_norm=1.0)
    rng = np.random.default_rng(0)
    for _ in range(6):
        s = torch.as_tensor(rng.normal(size=(3, 16, 4)), dtype=torch.float32)
        s2 = torch.as_tensor(rng.normal(size=(3, 16, 4)), dtype=torch.float32)
        a = torch.as_tensor(rng.integers(0, 3, (3, 16)))
        R = torch.as_tensor(rng.normal(size=(3, 16)) * [[100.0], [0.1], [0.1]], dtype=torch.float32)
        d = torch.as_tensor(rng.uniform(0, 1, (3, 16)), dtype=torch.float32)
        mask = torch.as_tensor(rng.uniform(size=(3, 16, 3)) < 0.8)
        mask[..., 0] = True
        losses = stacked.step((s, a, R, s2, d, mask), 0.01)
        for i, single in enumerate(singles):
            rows = slice(i, i + 1)
            one = single.step(tuple(x[rows] for x in (s, a, R, s2, d, mask)), 0.01)
            assert float(losses[i]) == pytest.approx(float(one[0]), rel=1e-5)
    for i, single in enumerate(singles):
        for (w1, b1), (w, b) in zip(single.online.layers, stacked.online.layers, strict=True):
            assert torch.allclose(w[i], w1[0], atol=1e-5)
            assert torch.allclose(b[i], b1[0], atol=1e-5)
        target = stacked.target.state_of(i)
        for name, value in single.target.state_of(0).items():
            assert torch.allclose(target[name], value, atol=1e-5)


def test_stacked_replay_is_one_buffer_per_seed():
    """n-step windows, terminations, truncations and the steps on which an env
    restarts (no transition), against one buffer per seed fed one step at a time
    (``push_one``, a seed's own path)."""
    n, rng = 3, np.random.default_rng(2)
    stacked = ReplayBuffer(n, 200, (2,), np.float32, 2, gamma=0.9, n_step=3)
    singles = [ReplayBuffer(1, 200, (2,), np.float32, 2, gamma=0.9, n_step=3) for _ in range(n)]
    restarting = np.zeros(n, bool)
    for _ in range(150):
        obs, nxt = rng.normal(size=(2, n, 2)).astype(np.float32)
        a, r = rng.integers(0, 2, n), rng.normal(size=n)
        term, trunc = rng.uniform(size=n) < 0.1, rng.uniform(size=n) < 0.05
        trunc &= ~term
        mask = rng.uniform(size=(n, 2)) < 0.7
        live = ~restarting
        stacked.push(live, obs, a, r, nxt, mask, term, trunc)
        for i in np.flatnonzero(live):
            singles[i].push_one(obs[i], a[i], r[i], nxt[i], mask[i], bool(term[i]),
                                bool(trunc[i]))  # fmt: skip
        restarting = live & (term | trunc)
    for i, single in enumerate(singles):
        assert stacked.size[i] == single.size[0] and stacked.pos[i] == single.pos[0]
        for name in ReplayBuffer.FIELDS + ReplayBuffer.WINDOW:
            got, want = getattr(stacked, name)[i], getattr(single, name)[0]
            assert np.allclose(got, want, rtol=1e-6), name


def test_seeds_stop_on_their_own_and_cost_nothing_after(monkeypatch):
    sizes = []
    step = Learner.step

    def counting(self, batch, lr, weights=None):
        sizes.append(int(batch[0].shape[0]))
        return step(self, batch, lr, weights)

    monkeypatch.setattr(Learner, "step", counting)
    agents, results = DQN(**SHORT).fit_many(SHORT_POLE, seeds=range(8), steps=1500)
    reached = [r for r in results if r.reached_threshold]
    assert 0 < len(reached) < 8  # some seeds stop early, some run to the end
    for r in results:
        if r.reached_threshold:
            assert r.steps == r.eval_steps[-1] < 1500 and r.eval_returns[-1] >= 50
        else:
            assert r.steps == 1500 and r.eval_steps[-1] == 1500
        assert r.best_step in r.eval_steps
        assert r.lengths.sum() <= r.steps  # restarts take a step of the batch, store nothing
    assert sizes[0] == 8 and sizes[-1] == 8 - len(reached)
    assert sizes == sorted(sizes, reverse=True)  # a stopped seed leaves the stacks


def test_alone_and_batched_are_the_same_learner_over_seeds_0_to_39():
    """Solved shares (Fisher's exact test) and greedy returns on held-out episodes
    (Mann-Whitney and Kolmogorov-Smirnov) of seeds 0-39, alone and in one batch."""
    alone = []
    for seed in range(40):
        agent = DQN(**SHORT)
        result = agent.fit(SHORT_POLE, steps=1500, seed=seed, progress=False)
        alone.append((agent, result))
    batch = list(zip(*DQN(**SHORT).fit_many(SHORT_POLE, seeds=range(40), steps=1500), strict=True))

    def summary(runs):
        solved = sum(r.reached_threshold for _, r in runs)
        returns = [a.evaluate(SHORT_POLE, episodes=20, seed=500 + i).mean_return
                   for i, (a, _) in enumerate(runs)]  # fmt: skip
        return solved, returns

    (solved_a, returns_a), (solved_b, returns_b) = summary(alone), summary(batch)
    assert 8 <= solved_a <= 32 and 8 <= solved_b <= 32  # neither share trivial
    assert stats.fisher_exact([[solved_a, 40 - solved_a], [solved_b, 40 - solved_b]])[1] > 0.01
    assert stats.mannwhitneyu(returns_a, returns_b).pvalue > 0.01
    assert stats.ks_2samp(returns_a, returns_b).pvalue > 0.01
    untrained = [DQN(**SHORT) for _ in range(40)]  # the test can fail: a learner that
    for i, agent in enumerate(untrained):  # never learned is told apart
        agent.fit(SHORT_POLE, steps=1, seed=i, progress=False)
    returns_u = [a.evaluate(SHORT_POLE, episodes=20, seed=500 + i).mean_return
                 for i, a in enumerate(untrained)]  # fmt: skip
    assert stats.mannwhitneyu(returns_u, returns_b).pvalue < 0.01


def test_fit_many_takes_dqn_agents_one_batch_per_config():
    a, b = (
        dict(hidden=(16,), learning_starts=100, select_every=0),
        dict(hidden=(8,), select_every=0),
    )
    agents = [DQN(**a), DQN(**b), DQN(**a)]
    results = qlearn.fit_many(agents, "CartPole-v1", seeds=[0, 1, 2], steps=300)
    assert [r.seed for r in results] == [0, 1, 2]
    group, _ = DQN(**a).fit_many("CartPole-v1", seeds=[0, 2], steps=300)
    for mine, theirs in zip((agents[0], agents[2]), group, strict=True):
        pairs = zip(_weights(mine), _weights(theirs), strict=True)
        assert all(np.array_equal(u, v) for u, v in pairs)
    assert agents[1].online.weights[0].shape[-1] == 8


def test_a_discrete_env_with_action_masks_trains_in_a_batch():
    """Taxi: one-hot states, the masks of its info kept per seed and respected."""
    config = dict(hidden=(32,), learning_starts=200, select_every=0, n_step=1)
    agents, results = DQN(**config).fit_many("taxi", seeds=[0, 1], steps=1000)
    for agent, result in zip(agents, results, strict=True):
        assert result.steps == 1000 and agent.policy().shape == (500,)
        assert agent.mask_table is not None and not agent.mask_table.all()
        allowed = agent.mask_table[np.arange(500), agent.policy()]
        assert allowed.all()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: DQN().fit_many("CartPole-v1", seeds=[], steps=10), "seeds is empty"),
        (lambda: DQN().fit_many("CartPole-v1", seeds=[1, 1], steps=10), "1 is given twice"),
        (lambda: DQN().fit_many("CartPole-v1", seeds=[-1], steps=10), "non-negative"),
        (lambda: DQN().fit_many("CartPole-v1", seeds="012", steps=10), "list of integers"),
        (lambda: DQN().fit_many("CartPole-v1", seeds=[0], steps=0), "steps"),
        (lambda: DQN().fit_many("NoSuchEnv-v0", seeds=[0], steps=10), "unknown environment"),
        (
            lambda: DQN().fit_many(
                gym.make("CartPole-v1").unwrapped.__class__(), seeds=[0], steps=10
            ),
            "not made from a Gymnasium id",
        ),
        (lambda: DQN().fit_many("Pendulum-v1", seeds=[0], steps=10), "Discrete action"),
        (
            lambda: DQN(buffer_size=10**9).fit_many("CartPole-v1", seeds=range(1000), steps=1),
            "GiB of memory",
        ),
    ],
)
def test_bad_batches_are_refused(call, message):
    with pytest.raises(qlearn.UserError, match=message):
        call()


def test_a_config_change_is_a_new_batch():
    config = DQN(hidden=(8,)).config
    assert dataclasses.replace(config, lr=0.1) != config  # grouping by config is by value


def test_with_separate_copies_a_seed_s_numbers_are_its_own_whatever_its_batch():
    """vectorization="sync" (each copy its seed's own env stream): seed 1 in the batch
    [0, 1, 2] is seed 1 alone in a batch of one, bit for bit, on 1 thread or 2."""
    from qlearn.agents.dqn import fit_batch

    config = dict(hidden=(32, 32), learning_starts=200, select_every=400, select_episodes=2)
    for threads in (1, 2):
        three = [DQN(**config) for _ in range(3)]
        r3 = fit_batch(three, "CartPole-v1", {}, [0, 1, 2], steps=1200, progress=False,
                       threads=threads, vectorization="sync")  # fmt: skip
        one = [DQN(**config)]
        r1 = fit_batch(one, "CartPole-v1", {}, [1], steps=1200, progress=False,
                       threads=threads, vectorization="sync")  # fmt: skip
        pairs = zip(_weights(three[1]), _weights(one[0]), strict=True)
        assert all(np.array_equal(u, v) for u, v in pairs)
        assert np.array_equal(r3[1].returns, r1[0].returns)
        assert np.array_equal(r3[1].eval_returns, r1[0].eval_returns)


def test_a_sweep_trains_each_setting_s_seeds_as_one_batch():
    from qlearn.sweep.run import _batches  # noqa: PLC2701  (the sweep's own grouping)
    from qlearn.sweep.spec import parse_spec
    from qlearn.sweep.trials import run_dqn

    spec = parse_spec({"env": "CartPole-v1", "algo": "dqn", "steps": 400, "seeds": 3,
                       "grid": {"lr": [0.001, 0.01]},
                       "fixed": {"hidden": [16], "learning_starts": 100}})  # fmt: skip
    batches = _batches(spec, spec.trials())
    assert [len(b) for b in batches] == [3, 3]
    assert all(len({t.settings["lr"] for t in b}) == 1 for b in batches)
    whole = run_dqn(spec, batches[1])
    alone = run_dqn(spec, batches[1][2:])  # a resumed sweep's batch: the same numbers
    assert whole[2] == alone[0]
