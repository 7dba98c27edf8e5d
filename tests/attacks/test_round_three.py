"""The third hostile round, over what issues 24-28 added (the book, bench dyna and
traces, the Dyna, n-step, trace and linear learners, `dqn train --seeds`, the exports,
eval of linear models, and their Python API): every case that gave a traceback, hung,
or was accepted ends as a one-line error (exit 2 at the command line; a ValueError,
TypeError or UserError in Python), or as a documented acceptance."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from safetensors.numpy import load_file, save_file

import qlearn
from cli_runner import run_cli
from qlearn.envs.mazes import maze_mdp
from qlearn.errors import UserError
from qlearn.io import load_npz, save_npz

pytestmark = pytest.mark.xdist_group("round-three")  # the models below are made once


def refused(r, *words: str) -> None:
    assert r.returncode == 2, (r.stdout[-500:], r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(w in r.stderr for w in words), r.stderr


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A linear Mountain Car model, a DQN, and hostile variants of each."""
    d = tmp_path_factory.mktemp("round3")
    assert run_cli("train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes", "2",
                   "--out", d / "car.npz").returncode == 0  # fmt: skip
    r = run_cli("dqn", "train", "CartPole-v1", "--steps", "60", "--learning-starts", "20",
                "--batch-size", "8", "--eval-episodes", "1", "--hidden", "8",
                "--run-dir", d / "run", "--out", d / "pole.safetensors")  # fmt: skip
    assert r.returncode == 0, r.stderr
    arrays, meta = load_npz(d / "car.npz", kind="linear")
    n_features = arrays["weights"].size // meta["n_actions"]

    def linear(name, change):
        a, m = {k: v.copy() for k, v in arrays.items()}, json.loads(json.dumps(meta))
        change(a, m)
        save_npz(d / name, a, m)

    linear(
        "a5.npz", lambda a, m: (m.update(n_actions=5), a.update(weights=np.zeros(5 * n_features)))
    )
    linear(
        "a2.npz", lambda a, m: (m.update(n_actions=2), a.update(weights=np.zeros(2 * n_features)))
    )
    linear("tiles19.npz", lambda a, m: m["features"].update(tiles_per_dim=[10**19] * 2))
    linear("tilings19.npz", lambda a, m: m["features"].update(tilings=10**19))
    linear("config4.npz", lambda a, m: m["config"].update(tilings=4))
    weights = load_file(d / "pole.safetensors")
    with open(d / "pole.safetensors", "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
    first = sorted(weights)[0]
    save_file({**weights, first: weights[first].view(np.int32)}, d / "i32.safetensors",
              metadata=header["__metadata__"])  # fmt: skip
    save_file({**weights, first: np.zeros((3, 3), np.float32)}, d / "shape.safetensors",
              metadata=header["__metadata__"])  # fmt: skip
    (d / "loop").symlink_to(d / "loop2")
    (d / "loop2").symlink_to(d / "loop")
    return d


# ------------------------------------------------------------------ command lines
TRACEBACKS = {
    "bench dyna seed 2**32": ["bench", "dyna", "--seed", str(2**32)],
    "bench dyna seed 2**64": ["bench", "dyna", "--seed", str(2**64)],
    "bench dyna seed 10**30": ["bench", "dyna", "--seed", str(10**30)],
    "bench traces seed 2**32": ["bench", "traces", "--seed", str(2**32)],
    "tilings 10**19": ["train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes", "1",
                       "--tilings", str(10**19)],
    "tiles 10**19": ["train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes", "1",
                     "--tiles-per-dim", str(10**19)],
    "tiles 10**19 hashed": ["train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes",
                            "1", "--tiles-per-dim", str(10**19), "--hashed-size", "2048"],
    "seeds superscript": ["dqn", "train", "CartPole-v1", "--seeds", "²"],
    "seeds range superscript": ["dqn", "train", "CartPole-v1", "--seeds", "0-³"],
    "kappa on dyna-q": ["train", "dynamaze", "--algo", "dyna-q", "--kappa", "1"],
    "kappa on sweeping": ["train", "dynamaze", "--algo", "prioritized-sweeping", "--kappa", "1"],
    "theta on dyna-q": ["train", "dynamaze", "--algo", "dyna-q", "--theta", "1"],
}  # fmt: skip


@pytest.mark.parametrize("name", TRACEBACKS)
def test_a_bad_command_line_is_one_line(name, tmp_path):
    r = run_cli(*TRACEBACKS[name], cwd=tmp_path)
    refused(r)
    assert not any(tmp_path.iterdir())


FILES = {
    "onnx of a symlink loop": (["dqn", "export", "loop", "--onnx", "o.onnx"], "loop of symbolic"),
    "eval on a Box action env": (["eval", "car.npz", "--env", "MountainCarContinuous-v0"],
                                 "Discrete actions"),
    "eval on Pendulum": (["eval", "car.npz", "--env", "Pendulum-v1"], "Discrete actions"),
    "eval on Acrobot": (["eval", "car.npz", "--env", "Acrobot-v1"], "2 variables x 3 actions"),
    "eval 5 actions on 3": (["eval", "a5.npz"], "5 actions, MountainCar-v0 2 x 3"),
    "eval 2 actions on 3": (["eval", "a2.npz"], "2 actions, MountainCar-v0 2 x 3"),
    "eval tiles 10**19": (["eval", "tiles19.npz"], "tiles_per_dim must be an integer"),
    "export tiles 10**19": (["export", "tiles19.npz", "--json"], "tiles_per_dim must be"),
    "eval tilings 10**19": (["eval", "tilings19.npz"], "tilings must be an integer"),
    "onnx of an I32 weight": (["dqn", "export", "i32.safetensors", "--onnx", "o.onnx"],
                              "is int32 (8,), the network's is float32"),
    "eval of a wrong shape": (["eval", "shape.safetensors"], "is float32 (3, 3), the network's"),
}  # fmt: skip


@pytest.mark.parametrize("name", FILES)
def test_a_hostile_model_file_is_one_line(name, files):
    args, words = FILES[name]
    refused(run_cli(*args, cwd=files), words)
    assert not (files / "o.onnx").exists()


def test_a_linear_file_plays_its_own_features_whatever_its_config_says(files):
    """Documented acceptance (docs/reference/files.md): a linear model's saved tile
    coder is the one it plays; the config's tiling fields build a coder only for a
    new fit, so a file whose config says 4 tilings and features 8 plays as saved."""
    saved = qlearn.LinearSarsa.load(files / "car.npz")
    odd = qlearn.LinearSarsa.load(files / "config4.npz")
    assert odd.config.tilings == 4 and odd.features.tilings == 8
    point = [-0.5, 0.01]
    assert np.array_equal(odd.q_values(point), saved.q_values(point))


def test_a_maze_with_no_time_limit_ends_its_greedy_episodes(tmp_path):
    args = ["dqn", "train", "dynamaze", "--steps", "30", "--learning-starts", "5",
            "--batch-size", "4", "--eval-episodes", "1", "--hidden", "8"]  # fmt: skip
    alone = run_cli(*args, "--run-dir", tmp_path / "one", cwd=tmp_path)
    assert alone.returncode == 0, alone.stderr
    batch = run_cli(*args, "--seeds", "0-1", "--run-dir", tmp_path / "two", cwd=tmp_path)
    assert batch.returncode == 0, batch.stderr
    assert "2 seeds in one batch" in batch.stdout


def test_a_batch_past_what_the_machine_holds_is_refused_before_any_work(tmp_path):
    for extra in (["--buffer-size", "100"], []):  # too many seeds; too much memory
        r = run_cli("dqn", "train", "CartPole-v1", "--steps", "20", "--hidden", "8",
                    *extra, "--seeds", "0-99999", cwd=tmp_path)  # fmt: skip
        refused(r, "100,000 seeds")
    r = run_cli("dqn", "train", "CartPole-v1", "--steps", "20", "--buffer-size", "1000000",
                "--seeds", "0-4095", cwd=tmp_path)  # fmt: skip
    refused(r, "4,096 seeds", "GiB of memory")
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------ Python API
def _hashed():
    return qlearn.TileCoder([0], [1], hashed_size=64)


def _twice():
    a = qlearn.QLearning()
    return qlearn.fit_many([a, a], "frozenlake", episodes=5, seeds=[0, 1])


def _box():
    return qlearn.TileCoder([-1e308], [1e308])


API = {
    "TileCoder 2**31 tilings": lambda: qlearn.TileCoder([0], [1], tilings=2**31),
    "TileCoder 10**19 tilings": lambda: qlearn.TileCoder([0], [1], tilings=10**19),
    "TileCoder 10**19 tiles": lambda: qlearn.TileCoder([0], [1], tiles_per_dim=10**19),
    "TileCoder box 1e308": _box,
    "tiles ints 1.5": lambda: _hashed().tiles([0.5], ints=[1.5]),
    "tiles ints 2**70": lambda: _hashed().tiles([0.5], ints=[2**70]),
    "tiles ints text": lambda: _hashed().tiles([0.5], ints="ab"),
    "DynaQ kappa": lambda: qlearn.DynaQ(kappa=1.0),
    "DynaQ theta": lambda: qlearn.DynaQ(theta=0.5),
    "PrioritizedSweeping kappa": lambda: qlearn.PrioritizedSweeping(kappa=0.5),
    "DynaQPlus complex kappa": lambda: qlearn.DynaQPlus(kappa=np.complex128(1)),
    "fit_many one agent twice": lambda: _twice(),
    "fit_many workers 0": lambda: qlearn.fit_many([qlearn.QLearning()], "frozenlake", episodes=5,
                                                  seeds=[0], workers=0),
    "fit_many workers 1.5": lambda: qlearn.fit_many([qlearn.QLearning()], "frozenlake",
                                                    episodes=5, seeds=[0], workers=1.5),
    "fit_many a string": lambda: qlearn.fit_many("ab", "frozenlake", episodes=5, seeds=[0, 1]),
    "DQN fit_many steps 0": lambda: qlearn.DQN(hidden=(8,)).fit_many("CartPole-v1", seeds=[0],
                                                                     steps=0),
    "from_function p text": lambda: qlearn.FiniteMDP.from_function(
        2, 2, lambda s, a: [("1.0", 0, 0.0, True)], initial=0),
    "from_function p bool": lambda: qlearn.FiniteMDP.from_function(
        2, 2, lambda s, a: [(True, 0, 0.0, True)], initial=0),
    "from_function r text": lambda: qlearn.FiniteMDP.from_function(
        2, 2, lambda s, a: [(1.0, 0, "1", True)], initial=0),
    "from_function max_steps bool": lambda: qlearn.FiniteMDP.from_function(
        2, 2, lambda s, a: [(1.0, 0, 0.0, True)], initial=0, max_steps=True),
    "from_function 10**12 states": lambda: qlearn.FiniteMDP.from_function(
        10**12, 2, lambda s, a: [(1.0, 0, 0.0, True)], initial=0),
    "maze_mdp scale 10**9": lambda: maze_mdp(scale=10**9),
    "DynaMaze scale 10**4": lambda: gym.make("qlearn/DynaMaze-v0", scale=10**4),
    "DynaMaze scale 10**12": lambda: gym.make("qlearn/DynaMaze-v0", scale=10**12),
    "DynaQ on an unreachable goal": lambda: qlearn.DynaQ().fit(maze_mdp(["S.#G"]), episodes=1),
    "QLearning on an unreachable goal": lambda: qlearn.QLearning().fit(maze_mdp(["S.#G"]),
                                                                       episodes=1),
    "evaluate a linear agent on a Box action env": lambda: _linear().evaluate(
        "MountainCarContinuous-v0"),
    "act with a mask that allows nothing (linear)": lambda: _linear().act([-0.5, 0.0], [False] * 3),
    "act with a mask of another length (linear)": lambda: _linear().act([-0.5, 0.0], [True] * 2),
    "act with a mask that allows nothing (table)": lambda: _table().act(0, [False] * 4),
}  # fmt: skip


def _linear():
    agent = qlearn.LinearSarsa()
    agent.fit("MountainCar-v0", episodes=1, seed=0)
    return agent


def _table():
    agent = qlearn.QLearning()
    agent.fit("frozenlake", episodes=5, seed=0)
    return agent


@pytest.mark.parametrize("name", API)
def test_a_bad_call_is_a_value_error(name):
    with pytest.raises((UserError, ValueError, TypeError)) as caught:
        API[name]()
    assert "\n" not in str(caught.value)


def test_a_box_of_1e308_warns_nothing():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UserError, match="past 2\\*\\*53"):
            _box()


def test_gymnasium_int8_masks_still_act():
    assert _linear().act([-0.5, 0.0], np.array([0, 1, 0], np.int8)) == 1


ENVS = ["qlearn/DynaMaze-v0", "qlearn/BlockingMaze-v0", "qlearn/ShortcutMaze-v0",
        "qlearn/SlipGrid-v0", "qlearn/NewsBandit-v0", "qlearn/TicTacToe-v0",
        "qlearn/Traffic-v0", "qlearn/TrafficCorridor-v0"]  # fmt: skip


@pytest.mark.parametrize("action", [-1, 1.5, "1", 10**30, True, None, 99])
@pytest.mark.parametrize("env_id", ENVS)
def test_an_action_outside_the_space_is_refused(env_id, action):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(UserError, match="is not in the action space"):
        env.unwrapped.step(action)


@pytest.mark.parametrize("env_id", ENVS)
def test_every_action_of_the_space_steps(env_id):
    env = gym.make(env_id)
    for a in range(int(env.action_space.n)):
        env.reset(seed=0)
        assert len(env.unwrapped.step(np.int64(a))) == 5
