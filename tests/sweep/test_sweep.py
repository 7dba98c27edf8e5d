"""Sweeps: the spec's checks, the local backend against single fits, the table, resume
after kill -9, the summary's intervals, and Ray against local (a real local cluster,
started once)."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import qlearn
from qlearn.sweep import bootstrap, parse_spec, sweep

SPEC = """env = "taxi"
algo = "q"
episodes = {episodes}
seeds = {seeds}
[grid]
alpha = [0.05, 0.1, 0.2]
epsilon = [0.05, 0.1]
[fixed]
gamma = 0.6
"""


def spec_file(tmp_path, episodes=3000, seeds=2):
    p = tmp_path / "spec.toml"
    p.write_text(SPEC.format(episodes=episodes, seeds=seeds))
    return p


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "qlearn", "sweep", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


def test_the_issue_s_spec_works_as_written_and_each_row_is_a_single_fit(tmp_path):
    r = cli(str(spec_file(tmp_path)), "--out", str(tmp_path / "out"), "--json")
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 12
    assert {
        "alpha",
        "epsilon",
        "gamma",
        "seed",
        "policy_agreement",
        "optimality_gap",
        "eval_mean_return",
    } <= set(rows[0])
    row = next(
        x for x in rows if x["alpha"] == "0.1" and x["epsilon"] == "0.05" and x["seed"] == "1"
    )
    agent = qlearn.QLearning(alpha=0.1, epsilon=0.05, gamma=0.6)
    agent.fit("taxi", episodes=3000, seed=1)
    cert = qlearn.optimality(qlearn.from_gymnasium("taxi"), agent.policy(), gamma=0.6)
    report = qlearn.evaluate(agent, "taxi", episodes=100, seed=2, certify=False)
    assert float(row["policy_agreement"]) == cert.agreement
    assert float(row["optimality_gap"]) == pytest.approx(cert.gap, abs=1e-12)
    assert float(row["eval_mean_return"]) == report.mean_return
    summary = json.loads(r.stdout)["summary"]
    assert len(summary) == 6 and sum(s["best"] for s in summary) == 1
    assert (tmp_path / "out" / "summary.csv").exists() and (
        tmp_path / "out" / "curves.json"
    ).exists()


def test_threads_and_one_core_give_the_same_table():
    spec = parse_spec(
        {
            "env": "FrozenLake-v1",
            "algo": "double-q",
            "episodes": 2000,
            "seeds": 3,
            "grid": {"alpha": [0.1, 0.5]},
            "fixed": {"gamma": 0.95},
        }
    )
    one, two = sweep(spec, workers=1), sweep(spec, workers=2)
    strip = [{k: v for k, v in r.items()} for r in one.rows]
    assert strip == two.rows and one.curves == two.curves


def test_dry_run_lists_the_trials(tmp_path):
    r = cli(str(spec_file(tmp_path)), "--dry-run")
    assert r.returncode == 0 and r.stdout.strip().endswith("12 trials")
    assert "gamma=0.6, alpha=0.05, epsilon=0.05, seed=0" in r.stdout
    assert not (tmp_path / "sweeps").exists()


def test_resume_after_kill_minus_9_runs_only_what_is_missing(tmp_path):
    spec = spec_file(tmp_path, episodes=50_000, seeds=8)  # 48 trials
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "qlearn", "sweep", str(spec), "--out", str(out), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    table = out / "results.csv"
    for _ in range(600):
        if table.exists() and len(table.read_text().splitlines()) > 1:
            break
        time.sleep(0.05)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    kept = len(table.read_text().splitlines()) - 1
    assert 0 < kept < 48  # a batch or so landed, whole
    again = cli(str(spec), "--out", str(out), "--resume", "--json")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["ran"] == 48 - kept
    whole = cli(str(spec), "--out", str(tmp_path / "whole"))
    assert whole.returncode == 0
    assert table.read_text() == (tmp_path / "whole" / "results.csv").read_text()


BASE = SPEC.format(episodes=10, seeds=1)
BAD = {
    "unknown key": ("bogus = 1\n" + BASE, "unknown key 'bogus'"),
    "unknown fixed": (BASE + "bogus = 1\n", "[fixed] bogus: not a setting of q"),
    "unknown setting": (BASE.replace("epsilon = [", "lr = ["), "[grid] lr: not a setting of q"),
    "empty grid": (BASE.replace("[0.05, 0.1]", "[]"), "[grid] epsilon must be a non-empty list"),
    "bad value": (
        BASE.replace("alpha = [0.05", "alpha = [2.0"),
        "alpha must be in (0, 1], got 2.0",
    ),
    "bad seeds": (SPEC.format(episodes=10, seeds=0), "seeds must be a whole number >= 1"),
    "budget": (BASE.replace("episodes = 10", "steps = 10"), "steps is not a budget of q"),
    "not toml": ("env = ", "not TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_specs_are_refused_in_one_line_naming_the_key(tmp_path, case):
    text, expected = BAD[case]
    p = tmp_path / "spec.toml"
    p.write_text(text)
    r = cli(str(p), "--dry-run")
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], r.stderr


def test_bootstrap_interval_covers_and_is_seeded():
    rng = np.random.default_rng(0)
    held = 0
    for _ in range(200):
        x = rng.normal(1.0, 1.0, size=30)
        low, high = bootstrap(x, resamples=1_000)
        held += low <= 1.0 <= high
    assert 180 <= held <= 200  # about 95%
    assert bootstrap([1.0, 2.0, 5.0]) == bootstrap([1.0, 2.0, 5.0])


def test_ray_gives_the_local_table(ray_cluster, tmp_path):
    spec = parse_spec(
        {
            "env": "taxi",
            "algo": "sarsa",
            "episodes": 3000,
            "seeds": 4,
            "grid": {"alpha": [0.1, 0.3], "epsilon": [0.05, 0.2]},
            "fixed": {"gamma": 0.6},
        }
    )
    local = sweep(spec, out=tmp_path / "local", workers=2)
    remote = sweep(spec, out=tmp_path / "ray", backend="ray")
    assert local.rows == remote.rows and local.curves == remote.curves
    assert (tmp_path / "local" / "results.csv").read_text() == (
        tmp_path / "ray" / "results.csv"
    ).read_text()


def test_dqn_trials_are_the_same_on_both_backends(ray_cluster):
    """The issue's 2 x 2 x 3 DQN sweep on CartPole, on a small budget."""
    spec = parse_spec(
        {
            "env": "CartPole-v1",
            "algo": "dqn",
            "steps": 1_000,
            "seeds": 3,
            "grid": {"lr": [1e-3, 2.5e-3], "batch_size": [32, 64]},
            "metrics": {"eval_episodes": 5},
        }
    )
    local, remote = sweep(spec, workers=2), sweep(spec, backend="ray")
    assert local.rows == remote.rows and len(local.rows) == 12
    assert all(r["optimality_gap"] is None and r["eval_mean_return"] > 0 for r in local.rows)
    assert len({r["eval_mean_return"] for r in local.rows}) > 1  # the settings matter


def test_the_pictures_are_the_summary_s_numbers(tmp_path):
    from figures import assert_looks_like
    from qlearn.sweep.plots import curves, heatmap

    spec = parse_spec(
        {
            "env": "taxi",
            "algo": "q",
            "episodes": 3000,
            "seeds": 3,
            "grid": {"alpha": [0.1, 0.3], "epsilon": [0.05, 0.2]},
            "fixed": {"gamma": 0.6},
        }
    )
    result = sweep(spec, out=tmp_path / "s")
    assert (tmp_path / "s" / "heatmap.png").exists() and (tmp_path / "s" / "curves.png").exists()
    summary = result.summary()
    table = heatmap(summary, "alpha", "epsilon", "policy_agreement", tmp_path / "h.png")
    cell = next(s for s in summary if s["alpha"] == 0.3 and s["epsilon"] == 0.05)
    assert table[0, 1] == cell["policy_agreement"]
    mean = np.mean(
        [r["policy_agreement"] for r in result.rows if r["alpha"] == 0.3 and r["epsilon"] == 0.05]
    )
    assert cell["policy_agreement"] == pytest.approx(mean)
    assert cell["policy_agreement_low"] <= mean <= cell["policy_agreement_high"]
    assert curves(result, tmp_path / "c.png") == 4
    assert_looks_like(tmp_path / "h.png", "sweep_heatmap.png")


def test_random_samples_are_seeded_valid_and_crossed_with_the_grid(tmp_path):
    spec = parse_spec(
        {
            "env": "taxi",
            "algo": "q",
            "episodes": 2000,
            "seeds": 2,
            "grid": {"epsilon": [0.05, 0.1]},
            "random": {"samples": 3, "seed": 7, "alpha": {"low": 0.01, "high": 0.5, "log": True}},
            "fixed": {"gamma": 0.6},
        }
    )
    trials = spec.trials()
    assert len(trials) == 2 * 3 * 2
    alphas = [t.settings["alpha"] for t in trials]
    assert all(0.01 <= a <= 0.5 for a in alphas) and len(set(alphas)) == 3
    assert (
        parse_spec(
            {
                **{"env": "taxi", "algo": "q", "episodes": 2000, "seeds": 2},
                "random": {
                    "samples": 3,
                    "seed": 7,
                    "alpha": {"low": 0.01, "high": 0.5, "log": True},
                },
            }
        ).draws()
        == spec.draws()
    )
    result = sweep(spec, out=tmp_path / "r")
    assert (
        len(result.summary()) == 6
        and "alpha" in (tmp_path / "r" / "results.csv").read_text().splitlines()[0]
    )
    for bad, message in (
        ({"samples": 2}, "at least one setting"),
        ({"samples": 2, "alpha": {"low": 0.5, "high": 0.1}}, "low < high"),
        ({"samples": 2, "lr": {"low": 0.1, "high": 0.5}}, "[random] lr: not a setting of q"),
        ({"samples": 2, "alpha": {"low": 0, "high": 0.5, "log": True}}, "low > 0 with log"),
        ({"samples": 2, "alpha": {"low": 0.5, "high": 3.0}}, "alpha must be in (0, 1]"),
        ({"alpha": {"choices": [0.1]}}, "[random] samples must be a whole number"),
    ):
        with pytest.raises(qlearn.UserError) as e:
            parse_spec({"env": "taxi", "algo": "q", "episodes": 10, "random": bad})
        assert message in str(e.value)


OPTUNA = {
    "env": "taxi",
    "algo": "q",
    "episodes": 3000,
    "seeds": 2,
    "search": "optuna",
    "optuna": {"trials": 6, "batch": 3, "metric": "policy_agreement", "seed": 1},
    "random": {
        "alpha": {"low": 0.01, "high": 0.9, "log": True},
        "epsilon": {"low": 0.01, "high": 0.5},
    },
    "fixed": {"gamma": 0.6},
}


def test_optuna_search_is_seeded_resumable_and_the_same_on_ray(ray_cluster, tmp_path):
    spec = parse_spec(OPTUNA)
    local = sweep(spec, out=tmp_path / "a")
    assert len(local.rows) == 12 and local.ran == 12
    assert sweep(spec, workers=1).rows == local.rows  # seeded sampler, same results
    again = sweep(spec, out=tmp_path / "a", resume=True)
    assert again.ran == 0 and (tmp_path / "a" / "results.csv").read_text().count("\n") == 13
    remote = sweep(spec, backend="ray")
    assert remote.rows == local.rows
    settings = {(r["alpha"], r["epsilon"]) for r in local.rows}
    assert len(settings) == 6 and all(0.01 <= a <= 0.9 for a, _ in settings)
    for bad, message in (
        ({"grid": {"alpha": [0.1]}}, "give no [grid]"),
        ({"random": {}}, "search space as [random.NAME]"),
        ({"optuna": {"metric": "speed"}}, "[optuna] metric must be one of"),
        ({"search": "bayes"}, "search must be 'grid' or 'optuna'"),
    ):
        with pytest.raises(qlearn.UserError) as e:
            parse_spec({**OPTUNA, **bad})
        assert message in str(e.value)


def test_parquet_is_the_csv_s_table(tmp_path):
    import pyarrow.parquet as pq

    spec = parse_spec(
        {"env": "taxi", "algo": "q", "episodes": 2000, "seeds": 2, "grid": {"alpha": [0.1, 0.4]}}
    )
    sweep(spec, out=tmp_path / "p")
    table = pq.read_table(tmp_path / "p" / "results.parquet").to_pylist()
    with open(tmp_path / "p" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(table) == len(rows) == 4
    by_trial = sorted(table, key=lambda r: r["trial"])
    for csv_row, pq_row in zip(rows, by_trial, strict=True):
        assert float(csv_row["policy_agreement"]) == pq_row["policy_agreement"]
        assert int(csv_row["seed"]) == pq_row["seed"] and "curve" not in pq_row
