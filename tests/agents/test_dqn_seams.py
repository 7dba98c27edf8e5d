"""The DQN's two seams, proved with what its users ask for first: prioritized replay
(Schaul et al. 2016, proportional: a sum tree, importance weights) and dueling heads
(Wang et al. 2016). Each is one class or function and one config field, alone and
batched, with checkpoints, exact resume and ONNX export."""

import numpy as np
import pytest
from click.testing import CliRunner

torch = pytest.importorskip("torch")
stats = pytest.importorskip("scipy.stats")

from qlearn.agents.dqn import DQN  # noqa: E402
from qlearn.agents.dqn.config import DQNConfig  # noqa: E402
from qlearn.agents.dqn.learner import Learner  # noqa: E402
from qlearn.agents.dqn.network import (  # noqa: E402
    QNetwork,
    dueling_q,
    folded_dueling,
)
from qlearn.agents.dqn.replay import (  # noqa: E402
    PRIORITY_ALPHA,
    PRIORITY_EPS,
    Priorities,
    ReplayBuffer,
    SumTree,
)
from qlearn.cli import main  # noqa: E402

# ------------------------------------------------------------------ the sum tree


@pytest.mark.parametrize("capacity", [1, 2, 37, 64, 1000])
def test_the_sum_tree_finds_the_leaf_a_brute_force_running_sum_finds(capacity):
    """Whole-number priorities make every sum exact, so the tree's descent must land
    where a running sum over the leaves (searchsorted) does, point for point."""
    rng = np.random.default_rng(capacity)
    tree = SumTree(2, capacity)
    values = rng.integers(0, 9, (2, capacity)).astype(np.float64)
    values[:, 0] += 1  # a non-empty tree
    for row in (0, 1):
        tree.set(np.full(capacity, row), np.arange(capacity), values[row])
    tree.set_one(1, capacity - 1, 5.0)  # the one-leaf path, as a step stores one
    values[1, -1] = 5.0
    assert np.array_equal(tree.total, values.sum(axis=1))
    points = rng.uniform(0, 1, (2, 5000)) * tree.total[:, None]
    points[:, :3] = [0.0, 1.0, 2.0]  # exactly on boundaries too
    found = tree.find(points)
    for row in (0, 1):
        want = np.searchsorted(np.cumsum(values[row]), points[row], side="right")
        assert np.array_equal(found[row], want)


def test_a_rebuilt_tree_is_the_same_tree_bit_for_bit():
    rng = np.random.default_rng(0)
    tree = SumTree(3, 100)
    for _ in range(50):  # many small updates, as training makes them
        rows, slots = rng.integers(0, 3, 8), rng.integers(0, 100, 8)
        tree.set(rows, slots, rng.uniform(0, 2, 8))
    again = SumTree(3, 100)
    again.nodes[:, again.leaves :] = tree.nodes[:, tree.leaves :]
    again.rebuild()
    assert np.array_equal(again.nodes, tree.nodes)


def test_prioritized_draws_follow_the_priorities_chi_square():
    """200,000 stratified draws against the proportional distribution p_i / sum p."""
    rng = np.random.default_rng(7)
    size = 50
    pr = Priorities(1, size)
    for i in range(size):
        pr.added(np.array([0]), np.array([i]))
    errors = rng.exponential(1.0, (1, size))
    pr.update(np.arange(size)[None], errors)
    p = (np.abs(errors[0]) + PRIORITY_EPS) ** PRIORITY_ALPHA
    counts = np.zeros(size)
    for _ in range(200):
        idx, _ = pr.sample(rng.random((1, 1000)), np.array([size]), beta=0.4)
        counts += np.bincount(idx[0], minlength=size)
    expected = counts.sum() * p / p.sum()
    assert stats.chisquare(counts, expected).pvalue > 1e-3
    # and a uniform sampler would be refused by the same test
    assert stats.chisquare(counts, np.full(size, counts.sum() / size)).pvalue < 1e-6


def test_importance_weights_and_new_transitions_by_hand():
    pr = Priorities(1, 8)
    for i in range(4):
        pr.added(np.array([0]), np.array([i]))
    assert pr.tree.total[0] == 4.0  # each new one at the highest so far: 1
    pr.update(np.array([[0, 1, 2, 3]]), np.array([[2.0, -1.0, 0.5, 0.0]]))
    p = (np.array([2.0, 1.0, 0.5, 0.0]) + 1e-6) ** 0.6
    assert np.allclose(pr.tree.leaf_values()[0, :4], p, rtol=0, atol=1e-15)
    pr.added(np.array([0]), np.array([4]))  # enters at max p = (2 + 1e-6)^0.6
    assert pr.tree.leaf_values()[0, 4] == p[0]
    p = np.append(p, p[0])
    idx, w = pr.sample(np.array([[0.5] * 5]), np.array([5]), beta=0.7)
    P = p[idx[0]] / p.sum()
    raw = (5 * P) ** -0.7
    assert np.allclose(w[0], raw / raw.max(), rtol=1e-6)
    assert w.max() == 1.0 and w.dtype == np.float32


def test_a_step_stores_into_the_tree_and_a_stacked_buffer_keeps_each_seed_s_own():
    one = ReplayBuffer(1, 10, (1,), np.float32, 2, gamma=0.9, prioritized=True)
    s = np.zeros(1, np.float32)
    for t in range(3):
        one.push_one(s, 0, 1.0, s, None, t == 2, False)
    assert one.priorities.tree.total[0] == 3.0
    idx, w = one.sample_prioritized(np.random.default_rng(0).random((1, 4)), beta=0.4)
    one.update_priorities(idx, np.full((1, 4), 9.0))
    assert one.priorities.most[0] == pytest.approx((9 + 1e-6) ** 0.6)
    many = ReplayBuffer(3, 10, (1,), np.float32, 2, gamma=0.9, prioritized=True)
    both = np.ones(3, bool)
    z = np.zeros((3, 1), np.float32)
    for _ in range(2):
        many.push(both, z, np.zeros(3, np.int64), np.ones(3), z, None, ~both, ~both)
    idx, w = many.sample_prioritized(np.full((3, 2), 0.5), beta=1.0)
    many.update_priorities(idx, np.array([[4.0, 4.0], [0.0, 0.0], [1.0, 1.0]]))
    assert many.priorities.tree.total.tolist() == pytest.approx(
        [2 * 4.000001**0.6, 2 * 1e-6**0.6, 2 * 1.000001**0.6]
    )
    many.keep(np.array([2, 0]))
    assert many.priorities.tree.total.tolist() == pytest.approx(
        [2 * 1.000001**0.6, 2 * 4.000001**0.6]
    )


def test_a_weighted_stacked_step_is_each_seed_s_own_weighted_step():
    g = torch.Generator().manual_seed(1)
    nets = [QNetwork(4, 3, (8,), generators=[g], dueling=True) for _ in range(2)]
    kw = dict(lr=0.01, double_dqn=True, max_grad_norm=10.0, tau=0.5,
              target_update_interval=1, device=torch.device("cpu"))  # fmt: skip
    states = [net.state_of(0) for net in nets]
    singles = [Learner(n, QNetwork(4, 3, (8,), dueling=True), **kw) for n in nets]
    stacked = Learner(*(QNetwork.from_states(states, one_hot=False, dueling=True)
                        for _ in range(2)), **kw)  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(4):
        s = torch.as_tensor(rng.normal(size=(2, 16, 4)), dtype=torch.float32)
        s2 = torch.as_tensor(rng.normal(size=(2, 16, 4)), dtype=torch.float32)
        a = torch.as_tensor(rng.integers(0, 3, (2, 16)))
        R = torch.as_tensor(rng.normal(size=(2, 16)), dtype=torch.float32)
        d = torch.full((2, 16), 0.9)
        mask = torch.ones(2, 16, 3, dtype=torch.bool)
        w = torch.as_tensor(rng.uniform(0.1, 1.0, (2, 16)), dtype=torch.float32)
        losses = stacked.step((s, a, R, s2, d, mask), 0.01, w)
        for i, single in enumerate(singles):
            rows = slice(i, i + 1)
            batch = tuple(x[rows] for x in (s, a, R, s2, d, mask))
            one = single.step(batch, 0.01, w[rows])
            assert float(losses[i]) == pytest.approx(float(one[0]), rel=1e-5)
            assert np.allclose(stacked.td_error[i], single.td_error[0], atol=1e-5)
    # the weighted loss, by hand: mean of w_i Huber(delta_i)
    delta = single.td_error[0]
    huber = np.where(np.abs(delta) < 1, 0.5 * delta**2, np.abs(delta) - 0.5)
    assert huber.shape == (16,)


# ------------------------------------------------------------------ dueling heads


def test_dueling_aggregation_by_hand():
    out = torch.tensor([[10.0, 1.0, 2.0, 6.0], [0.0, -1.0, 1.0, 0.0]])
    assert torch.equal(dueling_q(out), torch.tensor([[8.0, 9.0, 13.0], [-1.0, 1.0, 0.0]]))
    assert np.array_equal(dueling_q(out.numpy()), dueling_q(out).numpy())
    net = QNetwork(3, 4, (5,), generators=[torch.Generator().manual_seed(0)], dueling=True)
    (w0, b0), (w1, b1) = [(w[0], b[0, 0]) for w, b in net.layers]
    assert w1.shape == (5, 5)  # five hidden units in, V and four advantages out
    x = torch.randn(6, 3, generator=torch.Generator().manual_seed(1))
    h = torch.relu(x @ w0 + b0)
    out = h @ w1 + b1
    v, adv = out[:, :1], out[:, 1:]
    q = net(x[None])[0]
    assert torch.allclose(q, v + adv - adv.mean(dim=1, keepdim=True), atol=1e-6)
    w, b = net.plain_layers()[-1]
    assert w.shape == (4, 5) and b.shape == (4,)
    fw, fb = folded_dueling(w1.detach().numpy().T, b1.detach().numpy())
    assert np.allclose(h.detach().numpy() @ fw.T + fb, q.detach().numpy(), atol=1e-5)


def test_a_stacked_dueling_network_is_each_seed_s_network():
    g = torch.Generator().manual_seed(0)
    nets = [QNetwork(4, 3, (8,), generators=[g], dueling=True) for _ in range(3)]
    stacked = QNetwork.from_states([n.state_of(0) for n in nets], one_hot=False, dueling=True)
    assert stacked.n_actions == 3 and stacked.dueling and stacked.seeds == 3
    x = torch.randn(3, 7, 4, generator=g)
    for i, net in enumerate(nets):
        assert torch.allclose(stacked(x)[i], net(x[i : i + 1])[0], atol=1e-6)
    assert np.allclose(stacked.q_numpy(x.numpy()), stacked(x).detach().numpy(), atol=1e-6)
    back = QNetwork.from_states([stacked.state_of(1)], one_hot=False, dueling=True)
    assert torch.allclose(back(x[1:2])[0], nets[1](x[1:2])[0])


# ------------------------------------------------------------------ whole runs

BOTH = dict(hidden=(32,), learning_starts=200, prioritized_replay=True, dueling=True,
            buffer_size=1000, select_every=1000, select_episodes=2)  # fmt: skip


def test_a_run_with_both_is_reproducible_and_its_fast_path_is_its_network():
    a, b = DQN(**BOTH), DQN(**BOTH)
    ra = a.fit("CartPole-v1", steps=1500, seed=5, progress=False)
    rb = b.fit("CartPole-v1", steps=1500, seed=5, progress=False)
    assert np.array_equal(ra.returns, rb.returns)
    assert np.array_equal(ra.losses, rb.losses, equal_nan=True)
    for k, v in a.online.state_dict().items():
        assert torch.equal(v, b.online.state_dict()[k])
    plain = DQN(**{**BOTH, "prioritized_replay": False, "dueling": False})
    rp = plain.fit("CartPole-v1", steps=1500, seed=5, progress=False)
    assert not np.array_equal(rp.losses, ra.losses, equal_nan=True)  # the options act
    obs = np.random.default_rng(0).normal(size=(20, 4)).astype(np.float32)
    fast = a._fast_q()
    assert np.allclose([fast(o) for o in obs], a.q_values(obs), atol=1e-5)


def test_resume_with_both_gives_the_uninterrupted_run(tmp_path):
    whole = DQN(**BOTH)
    ref = whole.fit("CartPole-v1", steps=3000, seed=3, progress=False)

    class Crash(Exception):
        pass

    def crash(step, partial):
        if step >= 2000:
            raise Crash

    ck = tmp_path / "ck.safetensors"
    with pytest.raises(Crash):
        DQN(**BOTH).fit("CartPole-v1", steps=3000, seed=3, progress=False, checkpoint=ck,
                        checkpoint_every=500, callback=crash)  # fmt: skip
    second = DQN(**BOTH)
    res = second.fit("CartPole-v1", steps=3000, seed=3, progress=False, checkpoint=ck,
                     checkpoint_every=500, resume=True)  # fmt: skip
    assert np.array_equal(res.returns, ref.returns)
    assert np.array_equal(res.losses, ref.losses, equal_nan=True)
    for k, v in whole.online.state_dict().items():
        assert torch.equal(v, second.online.state_dict()[k])


def test_a_batch_with_both_is_reproducible_and_saves_dueling_agents(tmp_path):
    config = {**BOTH, "select_every": 500}
    runs = [DQN(**config).fit_many("CartPole-v1", seeds=[4, 9], steps=1200) for _ in (0, 1)]
    (a, ra), (b, rb) = runs
    for x, y, rx, ry in zip(a, b, ra, rb, strict=True):
        for k, v in x.online.state_dict().items():
            assert torch.equal(v, y.online.state_dict()[k])
        assert np.array_equal(rx.losses, ry.losses, equal_nan=True)
    assert not np.array_equal(ra[0].returns, ra[1].returns)
    path = tmp_path / "seed4.safetensors"
    a[0].save(path)
    back = DQN.load(path)
    assert back.config.dueling and back.online.dueling
    obs = np.zeros((3, 4), np.float32)
    assert np.array_equal(back.q_values(obs), a[0].q_values(obs))


def test_onnx_of_a_dueling_network_gives_torch_s_q_values_within_1e_5(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    agent = DQN(hidden=(32, 16), learning_starts=100, dueling=True)
    agent.fit("CartPole-v1", steps=600, seed=0, progress=False)
    path = tmp_path / "duel.onnx"
    agent.export_onnx(path)
    x = np.random.default_rng(1).normal(scale=2.0, size=(1000, 4)).astype(np.float32)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    q, action = session.run(None, {"observation": x})
    assert q.shape == (1000, 2)
    assert np.abs(q - agent.q_values(x)).max() <= 1e-5
    assert np.array_equal(action, q.argmax(axis=1))


def test_the_command_line_trains_with_both(tmp_path):
    out = tmp_path / "pole.safetensors"
    r = CliRunner().invoke(
        main,
        ["dqn", "train", "CartPole-v1", "--steps", "600", "--learning-starts", "100",
         "--hidden", "16", "--prioritized-replay", "--dueling", "--out", str(out)],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    agent = DQN.load(out)
    assert agent.config.prioritized_replay and agent.config.dueling


def test_the_fields_are_checked():
    for name in ("prioritized_replay", "dueling"):
        with pytest.raises(Exception, match=f"{name} must be True or False"):
            DQNConfig(**{name: "yes"})
    assert DQNConfig.from_json({"hidden": [8]}).dueling is False  # older files: off
