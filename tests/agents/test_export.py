"""Exports: a DQN's greedy network as ONNX (onnxruntime gives torch's Q-values within
1e-5 on 1,000 observations), a Q-table as JSON (read back equal, bit for bit)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

torch = pytest.importorskip("torch")
ort = pytest.importorskip("onnxruntime")
onnx = pytest.importorskip("onnx")

import qlearn  # noqa: E402
from qlearn import ModelFileError  # noqa: E402
from qlearn.agents.dqn import DQN  # noqa: E402
from qlearn.cli import main  # noqa: E402
from qlearn.io import load_q_table  # noqa: E402


def _run(path, x):
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return session.run(None, {"observation": x})


def _observations(agent, rng):
    spec = agent.spec
    if spec["one_hot"]:
        return rng.integers(0, spec["n_inputs"], 1000)
    return rng.normal(scale=2.0, size=(1000, *spec["shape"])).astype(np.float32)


@pytest.fixture(scope="module")
def trained():
    """A Box-observation DQN (CartPole), a one-hot one (Taxi), and one of 2-D
    observations (its network made by hand: Flatten in the graph)."""
    box = DQN(hidden=(32, 16), learning_starts=100)
    box.fit("CartPole-v1", steps=600, seed=0, progress=False)
    taxi = DQN(hidden=(24,), learning_starts=100)
    taxi.fit("taxi", steps=600, seed=0, progress=False)
    grid = DQN(hidden=(8,))
    grid.spec = {"shape": (2, 3), "dtype": "float32", "n_inputs": 6, "one_hot": False,
                 "n_actions": 5}  # fmt: skip
    grid.online = grid.build_network(grid.spec, [torch.Generator().manual_seed(3)])
    return {"cartpole": box, "taxi": taxi, "grid": grid}


@pytest.mark.parametrize("name", ["cartpole", "taxi", "grid"])
def test_onnx_gives_torch_s_q_values_within_1e_5(trained, name, tmp_path):
    agent = trained[name]
    path = tmp_path / f"{name}.onnx"
    agent.export_onnx(path)
    x = _observations(agent, np.random.default_rng(1))
    q, action = _run(path, x)
    want = agent.q_values(x)
    assert q.shape == want.shape == (1000, agent.spec["n_actions"])
    assert np.abs(q - want).max() <= 1e-5
    assert np.array_equal(action, q.argmax(axis=1))  # the graph's argmax, ties to the first
    assert (action == want.argmax(axis=1)).mean() >= 0.99  # near-ties may differ in 1e-7


def test_the_onnx_model_says_what_it_is(trained, tmp_path):
    path = tmp_path / "cartpole.onnx"
    trained["cartpole"].export_onnx(path)
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: json.loads(p.value) for p in model.metadata_props}
    assert meta["env_id"] == "CartPole-v1" and meta["config"]["hidden"] == [32, 16]
    assert [i.name for i in model.graph.input] == ["observation"]
    assert [o.name for o in model.graph.output] == ["q_values", "action"]


@pytest.mark.parametrize("algo", [qlearn.QLearning, qlearn.DoubleQLearning, qlearn.Sarsa,
                                  qlearn.DynaQ, qlearn.SarsaLambda])  # fmt: skip
def test_a_q_table_exported_as_json_reads_back_equal(algo, tmp_path):
    agent = algo()
    agent.fit("taxi", episodes=300, seed=2)
    path = tmp_path / "taxi.json"
    agent.export_json(path)
    q, meta = load_q_table(path)
    assert q.dtype == np.float64 and np.array_equal(q, agent.q)  # bit for bit
    assert meta["policy"] == agent.policy().tolist() and meta["algorithm"] == agent.algorithm
    assert meta["env_id"] == agent.env_id and meta["config"] == agent.config.to_json()
    assert np.array_equal(np.array(meta["allowed"]), agent.allowed)


def test_qlearn_export_prints_or_writes_the_table_and_the_network(trained, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    agent = qlearn.QLearning()
    agent.fit("taxi", episodes=300, seed=0)
    agent.save("taxi.npz")
    printed = CliRunner().invoke(main, ["export", "taxi.npz", "--json"])
    assert printed.exit_code == 0, printed.output
    assert np.array_equal(np.array(json.loads(printed.stdout)["q"]), agent.q)
    wrote = CliRunner().invoke(main, ["export", "taxi.npz", "--json", "--out", "t.json"])
    assert wrote.exit_code == 0 and np.array_equal(load_q_table("t.json")[0], agent.q)
    trained["cartpole"].save("cp.safetensors")
    for args in (["dqn", "export", "cp.safetensors", "--onnx", "a.onnx"],
                 ["export", "cp.safetensors", "--onnx", "b.onnx"]):  # fmt: skip
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
    x = _observations(trained["cartpole"], np.random.default_rng(2))
    assert np.array_equal(_run("a.onnx", x)[0], _run("b.onnx", x)[0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("not json", "not a JSON Q-table"),
        ('{"format": "other"}', "not a qlearn Q-table"),
        ('{"format": "qlearn-q-table", "q": [[1, 2]], "n_states": 2, "n_actions": 2}', "shape"),
        ('{"format": "qlearn-q-table", "q": [[1, NaN]], "n_states": 1, "n_actions": 2}', "finite"),
        (
            '{"format": "qlearn-q-table", "q": [[1], [2, 3]], "n_states": 2, "n_actions": 2}',
            "corrupt",
        ),
        ('{"format": "qlearn-q-table", "q": [["a"]], "n_states": 1, "n_actions": 1}', "corrupt"),
        ('{"format": "qlearn-q-table", "n_states": 1, "n_actions": 1}', "corrupt"),
        ("[" * 100_000 + "]" * 100_000, "not"),
    ],
)
def test_a_bad_q_table_file_is_refused(text, message, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ModelFileError, match=message) as refused:
        load_q_table(path)
    assert str(path) in str(refused.value) and "\n" not in str(refused.value)
