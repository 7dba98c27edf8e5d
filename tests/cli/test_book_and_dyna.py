"""``qlearn book FIGURE`` and ``qlearn train --algo dyna-q``: the output people read,
the JSON, the plot."""

from __future__ import annotations

import json

import numpy as np

from cli_runner import run_cli

qlearn = run_cli  # the command in this process (tests/cli_runner.py)


def test_book_8_2_json_and_plot(tmp_path):
    r = qlearn(
        "book", "8.2", "--runs", "3", "--seed", "4", "--json", "--plot", "f.png", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["figure"] == "8.2" and d["runs"] == 3 and d["seeds"] == [4, 5, 6]
    assert sorted(d["series"]) == ["0", "5", "50"] and d["x"][:3] == [1, 2, 3]
    runs = np.asarray(d["series"]["0"]["runs"])
    assert runs.shape == (3, 50) and np.allclose(runs.mean(axis=0), d["series"]["0"]["mean"])
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG" and d["plot"] == "f.png"
    again = qlearn("book", "8.2", "--runs", "3", "--seed", "4", "--json", cwd=tmp_path)
    assert json.loads(again.stdout)["series"] == d["series"]  # same seed, same figure


def test_book_text_is_a_table_of_each_series():
    r = qlearn("book", "8.4", "--runs", "2")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("Figure 8.4: Dyna-Q and Dyna-Q+ on the blocking maze")
    assert "3,000" in lines[1] and lines[2].split()[0] == "Dyna-Q" and "Dyna-Q+" in lines[3]


def test_train_dyna_q_reports_its_learned_model():
    r = qlearn("train", "dynamaze", "--algo", "dyna-q", "--planning-steps", "50",
               "--episodes", "50", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    m = d["learned_model"]
    assert d["algo"] == "dyna-q" and m["planning_steps"] == 50 and m["states"] == 54
    assert m["updates"] == 51 * d["steps"]  # one real and 50 planned updates a step
    assert m["optimality"]["gap"] == 0.0 and m["optimality"]["policy_mean_steps"] == 14.0
    assert d["optimality_gap"] == 0.0 and "model_optimality" not in d["eval"]
    text = qlearn("train", "dynamaze", "--algo", "prioritized-sweeping", "--episodes", "30")
    assert text.returncode == 0, text.stderr
    assert text.stdout.splitlines()[-1].startswith("Learned model: ")


def test_train_a_maze_whose_wall_moves(tmp_path):
    """The blocking maze trains with its wall moving (a live env to the command); the
    report is on the walls in force at the end."""
    r = qlearn("train", "blockingmaze", "--algo", "dyna-q-plus", "--kappa", "1e-4",
               "--alpha", "1", "--planning-steps", "10", "--model", "last",
               "--episodes", "300", "--json", "--out", "plus.npz", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["steps"] > 1_000 and d["optimal"]["mean_steps"] == 16.0  # the new walls
    assert d["learned_model"]["optimality"]["policy_mean_steps"] == 16.0
    back = qlearn("eval", "plus.npz", "--episodes", "5", "--json", cwd=tmp_path)
    assert back.returncode == 0, back.stderr
