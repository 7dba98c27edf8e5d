"""DQN: it learns (CartPole solved, Taxi against value iteration), it is reproducible,
it resumes exactly, and its files are safe."""

import dataclasses
import re

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import qlearn  # noqa: E402
from qlearn import ModelFileError, UserError, evaluate  # noqa: E402
from qlearn.agents.dqn import DQN  # noqa: E402
from qlearn.agents.dqn.config import DQNConfig  # noqa: E402
from qlearn.agents.dqn.replay import ReplayBuffer  # noqa: E402
from qlearn.agents.dqn.selection import Selection  # noqa: E402
from qlearn.agents.dqn.training import stacked_greedy  # noqa: E402
from qlearn.agents.dqn.vector import copies_of  # noqa: E402
from qlearn.io import load_safetensors, save_safetensors  # noqa: E402


def test_cartpole_is_solved_in_50k_steps():
    """Where the table cannot go (continuous state): mean return >= 475 of 500, with the
    evaluation episodes of training counted apart from its steps."""
    agent = DQN()
    result = agent.fit("CartPole-v1", steps=50_000, seed=0, progress=False)
    assert result.steps <= 50_000 and result.episodes > 100
    # The training steps are the episodes' own (the last one may be cut short).
    assert result.lengths.sum() <= result.steps < result.lengths.sum() + 500
    assert result.eval_episodes == 10 * len(result.eval_steps) and result.eval_env_steps > 0
    if result.reached_threshold:  # stopped at the evaluation that reached 475 in each episode
        assert result.best_step == result.steps == result.eval_steps[-1]
    early = result.returns[:20].mean()
    report = agent.evaluate("CartPole-v1", episodes=100, seed=1)
    assert early < 50 and report.mean_return >= 475


def test_fit_keeps_the_weights_of_the_best_evaluation():
    """The agent fit leaves plays the selection episodes exactly as the best evaluation
    did; with selection off it is the last network, and nothing is evaluated."""
    agent = DQN(learning_starts=300, select_every=1000, select_episodes=4)
    result = agent.fit("CartPole-v1", steps=6000, seed=5, progress=False)
    assert list(result.eval_steps) == [1000, 2000, 3000, 4000, 5000, 6000]
    best = int(np.flatnonzero(result.eval_returns == result.eval_returns.max())[-1])
    assert result.best_step == result.eval_steps[best]  # equal means: the later one
    # the selection's own episodes (copies of the env reset from the run's selection
    # seeds), played again by the agent fit left
    again = Selection(lambda k: copies_of(gym.spec("CartPole-v1"), k), [result.seed], 4, None)
    cpu = torch.device("cpu")
    again.evaluate(np.array([0]), 0, lambda x, m: stacked_greedy(agent.online, x, m, cpu), None)
    assert again.returns[0] == [result.eval_returns.max()]
    last = DQN(learning_starts=300, select_every=0)
    plain = last.fit("CartPole-v1", steps=6000, seed=5, progress=False)
    assert plain.best_step is None and plain.eval_episodes == 0 and len(plain.eval_steps) == 0
    assert np.array_equal(plain.returns, result.returns)  # evaluation touches no stream
    if result.best_step != 6000:
        obs = np.random.default_rng(0).normal(size=(20, 4)).astype(np.float32)
        assert not np.array_equal(agent.q_values(obs), last.q_values(obs))


def test_training_stops_where_the_env_says_it_is_solved():
    """A spec whose reward threshold an evaluation reaches in every episode: fit stops
    there and keeps those weights; the same without the threshold runs to the end."""
    easy = dataclasses.replace(gym.spec("CartPole-v1"), reward_threshold=5.0)
    agent = DQN(learning_starts=300, select_every=1000, select_episodes=3)
    result = agent.fit(gym.make(easy), steps=5000, seed=1, progress=False)
    assert result.reached_threshold and result.steps == 1000 == result.best_step
    full = DQN(learning_starts=300, select_every=1000, select_episodes=3, stop_at_threshold=False)
    assert full.fit(gym.make(easy), steps=5000, seed=1, progress=False).steps == 5000


def test_taxi_one_hot_policy_against_value_iteration():
    """Where both can go: DQN's greedy policy is optimal in >= 95% of reachable states.
    Seed 0 gets there in 40,000 steps (98.25%; 81.75% at 30,000); the budget the docs
    recommend for any seed is 100,000 (docs/explanation/dqn.md)."""
    agent = DQN(gamma=0.99)
    agent.fit("taxi", steps=40_000, seed=0, progress=False)
    report = evaluate(agent, "taxi", episodes=100, seed=1)
    assert report.optimality is not None
    assert report.optimality.agreement >= 0.95
    assert report.mean_penalties == 0.0
    pi = agent.policy()
    assert agent.mask_table is not None and agent.mask_table[np.arange(500), pi].all()
    assert isinstance(agent, qlearn.Agent) and isinstance(agent, qlearn.TableAgent)
    assert agent.evaluate("taxi", episodes=100, seed=1) == report


def test_same_seed_same_learning_curve_and_weights():
    runs = []
    for _ in range(2):
        agent = DQN(learning_starts=200)
        result = agent.fit("CartPole-v1", steps=3000, seed=7, progress=False)
        runs.append((result.returns, result.losses, agent.online.state_dict()))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert np.array_equal(runs[0][1], runs[1][1], equal_nan=True)
    for k, v in runs[0][2].items():
        assert torch.equal(v, runs[1][2][k])
    other = DQN(learning_starts=200).fit("CartPole-v1", steps=3000, seed=8, progress=False)
    assert not np.array_equal(other.returns, runs[0][0])


def test_resume_after_a_crash_gives_the_uninterrupted_run(tmp_path):
    # The buffer wraps before the crash; two evaluations (and a best) precede it.
    cfg = dict(learning_starts=200, buffer_size=1000, select_every=1000, select_episodes=2)
    whole = DQN(**cfg)
    ref = whole.fit("CartPole-v1", steps=4000, seed=3, progress=False)

    class Crash(Exception):
        pass

    def crash(step, partial):
        if step >= 2500:
            raise Crash

    ck, csv = tmp_path / "ck.safetensors", tmp_path / "m.csv"
    first = DQN(**cfg)
    with pytest.raises(Crash):
        first.fit(
            "CartPole-v1",
            steps=4000,
            seed=3,
            progress=False,
            checkpoint=ck,
            checkpoint_every=1000,
            metrics=csv,
            callback=crash,
        )
    assert ck.is_file()
    second = DQN(**cfg)
    res = second.fit(
        "CartPole-v1",
        steps=4000,
        seed=3,
        progress=False,
        checkpoint=ck,
        checkpoint_every=1000,
        metrics=csv,
        resume=True,
    )
    assert np.array_equal(res.returns, ref.returns)
    assert np.array_equal(res.eval_returns, ref.eval_returns) and res.best_step == ref.best_step
    assert list(res.eval_steps) == [1000, 2000, 3000, 4000]
    assert res.eval_episodes == ref.eval_episodes and res.eval_env_steps == ref.eval_env_steps
    for k, v in whole.online.state_dict().items():
        assert torch.equal(v, second.online.state_dict()[k])
    rows = csv.read_text().strip().splitlines()
    assert len(rows) == 1 + len(ref.returns)  # no duplicate rows from the crashed run
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(ref.end_steps)


def test_checkpoint_of_other_hyperparameters_is_refused(tmp_path):
    ck = tmp_path / "ck.safetensors"
    DQN(learning_starts=100).fit("CartPole-v1", steps=600, seed=0, progress=False, checkpoint=ck)
    with pytest.raises(ModelFileError, match="other hyperparameters"):
        DQN(learning_starts=100, lr=1e-4).fit(
            "CartPole-v1", steps=600, seed=0, progress=False, checkpoint=ck, resume=True
        )


@pytest.mark.parametrize(
    "key, forge, says",
    [
        ("online.weights.0", lambda a: a.astype(np.int32), "online.weights.0 is int32"),
        ("target.biases.1", lambda a: a[..., :1], "target.biases.1 is float32 (1, 1, 1)"),
        ("adam.0.exp_avg", lambda a: a.astype(np.float64), "adam.0.exp_avg is float64"),
    ],
)
def test_a_checkpoint_tensor_of_another_dtype_or_shape_is_refused(tmp_path, key, forge, says):
    """torch would cast a relabelled tensor in silently: resuming refuses it by name,
    and the checkpoint is left as it was."""
    ck = tmp_path / "ck.safetensors"
    cfg = dict(hidden=(8,), learning_starts=50, select_every=0)
    DQN(**cfg).fit("CartPole-v1", steps=300, seed=0, progress=False, checkpoint=ck)
    arrays, meta = load_safetensors(ck, kind="dqn-checkpoint")
    arrays[key] = forge(arrays[key])
    save_safetensors(ck, arrays, meta)
    before = ck.read_bytes()
    with pytest.raises(ModelFileError, match=re.escape(says)):
        DQN(**cfg).fit("CartPole-v1", steps=300, seed=0, progress=False, checkpoint=ck,
                       resume=True)  # fmt: skip
    assert ck.read_bytes() == before


def test_a_checkpoint_of_the_single_seed_loop_is_refused_by_name(tmp_path):
    """Before fit was the one training loop with one seed, a checkpoint held a plain
    network's tensors (online.body.0.weight, ...): such a file cannot resume, and
    says so in one line, left as it was."""
    ck = tmp_path / "ck.safetensors"
    cfg = dict(hidden=(8,), learning_starts=50, select_every=0)
    DQN(**cfg).fit("CartPole-v1", steps=300, seed=0, progress=False, checkpoint=ck)
    arrays, meta = load_safetensors(ck, kind="dqn-checkpoint")
    old = {k.replace("weights.0", "body.0.weight"): v for k, v in arrays.items()}
    del old["draws"]
    save_safetensors(ck, old, meta)
    before = ck.read_bytes()
    with pytest.raises(ModelFileError, match=r"another layout \(online.weights.0 missing\)") as e:
        DQN(**cfg).fit("CartPole-v1", steps=600, seed=0, progress=False, checkpoint=ck,
                       resume=True)  # fmt: skip
    assert "\n" not in str(e.value) and ck.read_bytes() == before


def test_save_load_round_trip_and_refusals(tmp_path):
    agent = DQN(learning_starts=100)
    agent.fit("CartPole-v1", steps=800, seed=0, progress=False)
    path = tmp_path / "cp.safetensors"
    agent.save(path)
    back = DQN.load(path)
    obs = np.random.default_rng(0).normal(size=(50, 4)).astype(np.float32)
    assert np.array_equal(agent.q_values(obs), back.q_values(obs))
    assert [agent.act(o) for o in obs] == [back.act(o) for o in obs]
    assert back.env_id == "CartPole-v1" and back.config == agent.config
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json}")
    with pytest.raises(ModelFileError, match="not a qlearn model file"):
        DQN.load(bad)
    with pytest.raises(ModelFileError, match="no such file"):
        DQN.load(tmp_path / "missing.safetensors")
    from qlearn.apps.tictactoe import SHIPPED

    with pytest.raises(ModelFileError):
        DQN.load(SHIPPED["x"])  # an npz, not safetensors


def _as_older_format(path, key="config"):
    """Rewrite a file's hyperparameters as the format before tau and
    target_update_interval wrote them: one target_update."""
    arrays, meta = load_safetensors(path)
    config = dict(meta[key])
    tau, interval = config.pop("tau"), config.pop("target_update_interval")
    config["target_update"] = tau if tau < 1 else interval
    save_safetensors(path, arrays, {**meta, key: config})


@pytest.mark.parametrize(
    "old,tau,interval", [(0.01, 0.01, 1), (0.5, 0.5, 1), (1, 1.0, 1), (500, 1.0, 500)]
)
def test_the_older_target_update_reads_as_tau_and_interval(old, tau, interval):
    config = DQNConfig.from_json({**DQNConfig().to_json(), "target_update": old})
    assert (config.tau, config.target_update_interval) == (tau, interval)
    with pytest.raises(UserError, match="target_update must be below 1 or a whole number"):
        DQNConfig.from_json({"target_update": 2.5})


def test_models_and_checkpoints_of_the_older_format_still_load(tmp_path):
    cfg = dict(learning_starts=100, tau=1.0, target_update_interval=20)
    agent, ck = DQN(**cfg), tmp_path / "ck.safetensors"
    ref = agent.fit("CartPole-v1", steps=600, seed=0, progress=False, checkpoint=ck)
    path = tmp_path / "old.safetensors"
    agent.save(path)
    _as_older_format(path)
    back = DQN.load(path)
    assert back.config == agent.config
    obs = np.random.default_rng(1).normal(size=(20, 4)).astype(np.float32)
    assert np.array_equal(agent.q_values(obs), back.q_values(obs))
    _as_older_format(ck)
    again = DQN(**cfg).fit(
        "CartPole-v1", steps=600, seed=0, progress=False, checkpoint=ck, resume=True
    )
    assert np.array_equal(again.returns, ref.returns)


def test_fast_acting_path_matches_the_network():
    agent = DQN(learning_starts=50)
    agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
    obs = np.random.default_rng(1).normal(size=(20, 4)).astype(np.float32)
    with torch.inference_mode():
        ref = agent.online(torch.from_numpy(obs)[None])[0].numpy()
    assert [agent.act(o) for o in obs] == list(ref.argmax(axis=1))


def test_nstep_returns_and_truncation_in_the_buffer():
    """The same stores whether a step comes one at a time (``push_one``, a seed alone)
    or as a batch's row (``push``)."""
    one = ReplayBuffer(1, 10, (), np.int64, 2, gamma=0.5, n_step=3)
    row = ReplayBuffer(1, 10, (), np.int64, 2, gamma=0.5, n_step=3)
    live, no = np.ones(1, bool), np.zeros(1, bool)
    for t in range(4):
        one.push_one(t, 0, 1.0, t + 1, None, False, t == 3)
        row.push(live, np.array([t]), np.array([0]), np.array([1.0]), np.array([t + 1]), None,
                 no, np.array([t == 3]))  # fmt: skip
    for buf in (one, row):  # two full windows of 3, then the truncated tail from s' = 4
        n = int(buf.size[0])
        assert list(buf.reward[0, :n]) == [1.75, 1.75, 1.5, 1.0]
        assert list(buf.discount[0, :n]) == [0.125, 0.125, 0.25, 0.5]
        assert list(buf.next_obs[0, :n]) == [3, 4, 4, 4]


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"lr": -1}, "lr must be a positive number"),
        ({"gamma": 2}, "gamma"),
        ({"hidden": (0,)}, "hidden"),
        ({"device": "tpu"}, "unknown device 'tpu'"),
        ({"n_step": 0}, "n_step must be a positive integer"),
        ({"layers": 3}, r"unknown hyperparameters \['layers'\]"),
        ({"select_every": -5}, "select_every"),
        ({"select_episodes": 0}, "select_episodes"),
        ({"stop_at_threshold": "yes"}, "stop_at_threshold must be True or False, got 'yes'"),
        ({"target_update": 0.01}, "target_update was replaced by tau .* target_update_interval"),
        ({"tau": 1.5}, r"tau must be a rate in \(0, 1\], got 1.5"),
        ({"tau": "0.1"}, "tau must be a rate"),
        ({"target_update_interval": 0}, "target_update_interval must be a positive integer"),
    ],
)
def test_bad_hyperparameters(kwargs, message):
    with pytest.raises(UserError, match=message):
        DQN(**kwargs)


@pytest.mark.parametrize(
    "env,steps,message",
    [
        ("Pendulum-v1", 10, "Discrete action space"),
        ("CartPole-v1", 0, "steps must be a positive integer"),
    ],
)
def test_bad_runs_are_refused(env, steps, message):
    with pytest.raises(UserError, match=message):
        DQN().fit(env, steps=steps, progress=False)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_refused():
    with pytest.raises(UserError, match="CUDA is not available"):
        DQN(device="cuda").fit("CartPole-v1", steps=10, progress=False)


def test_a_box_observation_dqn_has_no_table_to_run_on_a_model():
    agent = DQN(learning_starts=50)
    agent.fit("CartPole-v1", steps=100, seed=0, progress=False)
    with pytest.raises(UserError, match="Discrete observation space"):
        evaluate(agent, "taxi", episodes=1)
