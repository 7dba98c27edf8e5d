"""``qlearn dqn train ENV --seeds``: a batch of seeds, its table and its JSON."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("torch")

from qlearn.agents.dqn import DQN, evaluate_batch  # noqa: E402
from qlearn.cli import main  # noqa: E402

ARGS = ["dqn", "train", "CartPole-v1", "--seeds", "0-2,5", "--steps", "600", "--hidden", "16",
        "--learning-starts", "100", "--eval-episodes", "3", "--run-dir", "run"]  # fmt: skip


def test_seeds_train_as_one_batch_and_report_each(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, [*ARGS, "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["seeds"] == [0, 1, 2, 5] and data["threshold"] == 475
    runs = data["runs"]
    assert [r["seed"] for r in runs] == [0, 1, 2, 5]
    agents = [DQN.load(r["saved"]) for r in runs]
    again = evaluate_batch(agents, "CartPole-v1", {}, episodes=3, seed=1)
    assert [r["final_mean_return"] for r in runs] == pytest.approx(again.mean(axis=1).tolist())
    finals = [r["final_mean_return"] for r in runs]
    s = data["summary"]
    assert s["solved"] == sum(f >= 475 for f in finals) and s["min"] == min(finals)
    assert s["median"] == pytest.approx(float(np.median(finals)))
    assert all(r["steps"] <= 600 for r in runs)


def test_the_table_names_every_seed_and_the_summary(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ARGS)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["seed", "solved", "final", "mean", "return", "steps"]
    assert [line.split()[0] for line in lines[1:5]] == ["0", "1", "2", "5"]
    assert "4 seeds in one batch" in result.stdout and "solved" in lines[5]
