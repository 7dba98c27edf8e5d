"""The qlearn command: outputs and exit codes (run as a real process)."""

import json

import pytest

from cli_runner import run_cli

qlearn = run_cli  # the command in this process (tests/cli_runner.py)


def test_train_taxi_json_and_eval_round_trip(tmp_path):
    model = tmp_path / "taxi.npz"
    r = qlearn("train", "taxi", "--json", "--out", str(model))
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["episodes"] == 100_000 and data["steps"] > 1_000_000
    assert data["train_seconds"] > 0
    assert data["eval"]["mean_penalties"] == 0.0 and data["eval"]["success_rate"] == 1.0
    assert data["optimal"]["mean_steps"] == pytest.approx(13.07)
    assert data["policy_agreement"] >= 0.99
    assert data["random"]["mean_penalties"] > 100
    r = qlearn("eval", str(model), "--json")
    assert r.returncode == 0, r.stderr
    ev = json.loads(r.stdout)
    assert ev["mean_penalties"] == 0.0 and ev["optimality"]["agreement"] >= 0.99
    r = qlearn("eval", str(model))
    assert "optimality gap" in r.stdout


def test_train_text_output():
    r = qlearn("train", "taxi", "--episodes", "20000", "--algo", "double-q")
    assert r.returncode == 0, r.stderr
    assert "Random agent:" in r.stdout and "Trained agent, 100 episodes" in r.stdout
    assert "optimality gap" in r.stdout


def test_route():
    r = qlearn("route", "L1", "L9")
    assert r.returncode == 0
    assert "L1 -> L2 -> L5 -> L8 -> L9" in r.stdout
    assert "3996.00" in r.stdout and "2998.00" in r.stdout
    data = json.loads(qlearn("route", "L1", "L9", "--json").stdout)
    assert data["route"] == ["L1", "L2", "L5", "L8", "L9"]


def test_plan():
    r = qlearn("plan", "taxi", "--json")
    data = json.loads(r.stdout)
    assert data["mean_steps"] == pytest.approx(13.07) and data["states"] == 500
    r = qlearn("plan", "frozenlake", "--method", "pi", "--gamma", "0.99")
    assert r.returncode == 0 and "policy iteration on FrozenLake-v1" in r.stdout
    plans = {
        m: json.loads(qlearn("plan", "taxi", "--method", m, "--json").stdout)
        for m in "vi pi mpi".split()
    }
    assert len({tuple(p["policy"]) for p in plans.values()}) == 1  # one optimal policy
    assert plans["vi"]["bound"] <= 1e-10 and plans["mpi"]["bound"] <= 1e-10
    data = json.loads(qlearn("plan", "slipgrid", "--gamma", "0.95", "--json").stdout)
    assert data["env"] == "qlearn/SlipGrid-v0" and data["states"] == 12


def test_schedules_and_the_generated_options():
    r = qlearn(
        "train",
        "frozenlake",
        "--episodes",
        "3000",
        "--epsilon",
        "linear:1:0.05:2000",
        "--alpha",
        "exponential:0.5:0.05:0.999",
        "--penalty-threshold",
        "-1",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["episodes"] == 3000
    r = qlearn("train", "taxi", "--epsilon", "linear:1:0.05")
    assert r.returncode == 2 and "'linear:1:0.05' is not a schedule" in r.stderr


@pytest.mark.parametrize(
    "command,sections,absent",
    [
        (["train"], ["Agent (TabularConfig):", "Run:", "Output:"], ["--lr", "--opponent"]),
        (["dqn", "train"], ["Agent (DQNConfig):", "Run:", "Output:"], ["--alpha", "--opponent"]),
        (["tictactoe", "train"], ["Training (TicTacToeTraining):"], ["--lr", "--algo"]),
    ],
)
def test_help_is_grouped_and_each_command_has_only_its_options(command, sections, absent):
    r = qlearn(*command, "--help")
    assert r.returncode == 0, r.stderr
    for section in sections:
        assert section in r.stdout
    for option in absent:
        assert option not in r.stdout


@pytest.mark.parametrize(
    "args,message",
    [
        (["train", "nope"], "unknown environment 'nope'"),
        (["train", "taxi", "--alpha", "1.5"], "alpha must be in (0, 1], got 1.5"),
        (["train", "taxi", "--alpha", "0"], "alpha must be in (0, 1]"),
        (["train", "taxi", "--gamma", "2"], "gamma must be in [0, 1], got 2.0"),
        (["train", "taxi", "--episodes", "0"], "0 is not in the range x>=1"),
        (["train", "taxi", "--episodes", "-5"], "-5 is not in the range x>=1"),
        (["train", "taxi", "--algo", "bogus"], "bogus"),
        (["train", "taxi", "--seed", "-1"], "seed"),
        (["eval", "/nonexistent/model.npz"], "no such file"),
        (["route", "L1", "L99"], "unknown location 'L99'; valid: L1"),
        (["plan", "CartPole-v1"], "no P table"),
        (["plan", "taxi", "--gamma", "1.5"], "gamma must be in [0, 1]"),
        (["bench", "pong"], "pong"),
        (["frobnicate"], "No such command"),
        (["train", "taxi", "--lr", "0.1"], "No such option '--lr'"),
        (["train", "taxi", "--opponent", "perfect"], "No such option '--opponent'"),
        (["train", "taxi", "--alpha", "fast"], "'fast' is not a schedule"),
        (["play", "chess"], "No such command 'chess'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message):
    r = qlearn(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert message in lines[0]
    assert "Traceback" not in r.stderr


def test_corrupt_model_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"\x00garbage")
    r = qlearn("eval", str(bad))
    assert r.returncode == 2 and "not a qlearn model file" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "command",
    [
        ["train"],
        ["eval"],
        ["plan"],
        ["route"],
        ["traffic"],
        ["corridor"],
        ["news"],
        ["webconfig"],
        ["bench", "taxi"],
        ["bench", "planning"],
        ["bench", "scale"],
        ["dqn", "train"],
        ["tictactoe", "train"],
        ["tictactoe", "verify"],
    ],
)
def test_every_command_has_help_with_json(command):
    r = qlearn(*command, "--help")
    assert r.returncode == 0 and "--json" in r.stdout
    assert "--seed" in r.stdout or command == ["plan"]


def test_bench_small():
    r = qlearn(
        "bench", "taxi", "--episodes", "5000", "--python-episodes", "20", "--seeds", "4",
        "--repeats", "2", "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["speedup"] > 1 and data["many_seeds"]["runs"] == 4
    # each side's fastest of 2 runs: the ratio of the fastest lies within the runs' range
    assert data["repeats"] == 2 and len(data["speedups"]) == 2
    assert data["kernel"]["steps"] > 5000 and data["python_loop"]["steps"] > 20


def test_bench_scale_small():
    """Both layouts learn the same table (checked inside), on a model big enough (2.4 MB)
    that the packed side prefetches; the bytes of the model do not grow."""
    r = qlearn(
        "bench",
        "scale",
        "--sizes",
        "300,12000",
        "--rules",
        "q,double-q",
        "--episodes",
        "30",
        "--repeats",
        "1",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["cases"]
    assert [(x["case"], x["rule"]) for x in rows] == [
        ("taxi", "q"),
        ("300", "q"),
        ("300", "double-q"),
        ("12000", "q"),
        ("12000", "double-q"),
    ]
    for x in rows:
        assert x["identical"] and x["steps"] > 0 and x["separate_ns_per_step"] > 0
        assert x["model_mb_packed"] == x["model_mb_separate"]
    big = rows[-1]
    assert big["model_mb_packed"] == pytest.approx(12_000 * 4 * 2 * 25 / 2**20)
    assert big["peak_build_mb"] >= big["model_mb_packed"] and big["peak_fit_mb"] > 0
    assert [x["packed_reads"] for x in rows] == ["step table"] + ["outcomes"] * 4
    # no floor where an action has one outcome: the fit reads the step table instead
    assert rows[0]["floor_ns_per_step"] is None and rows[0]["kernel_to_floor"] is None
    for x in rows[1:]:
        assert x["floor_ns_per_step"] > 0
        assert x["kernel_to_floor"] == x["packed_ns_per_step"] / x["floor_ns_per_step"]
    assert big["step_table_mb"] == 0
    # One outcome an action: float32 rewards, so the packed side reads the step table.
    r = qlearn(
        "bench", "scale", "--sizes", "2000", "--outcomes", "1", "--rules", "sarsa",
        "--episodes", "30", "--repeats", "1", "--no-taxi", "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(r.stdout)["cases"]
    assert row["identical"] and row["packed_reads"] == "step table"
    assert row["floor_ns_per_step"] is None
    assert row["step_table_mb"] == pytest.approx(2000 * 4 * 8 / 2**20)
    assert row["model_mb_packed"] == pytest.approx(2000 * 4 * 25 / 2**20)
    r = qlearn("bench", "scale", "--rules", "q,nope")
    assert r.returncode == 2 and "'nope': give TD rules from q, sarsa" in r.stderr


# ------------------------------------------------------------------ tic-tac-toe
def test_train_tictactoe_remakes_and_verifies_both_sides(tmp_path):
    import numpy as np

    from qlearn.apps.tictactoe import SHIPPED, load_model

    r = qlearn("tictactoe", "train", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert [run["side"] for run in data["runs"]] == ["x", "o"]
    assert [run["flaws"] for run in data["runs"]] == [{"x": 0}, {"o": 0}]
    for side in ("x", "o"):
        made, shipped = load_model(tmp_path / f"{side}.npz"), load_model(SHIPPED[side])
        assert np.array_equal(made.tables, shipped.tables)
    r = qlearn("tictactoe", "train", "--out", str(tmp_path), "--opponent", "self", "--side", "x")
    assert r.returncode == 0, r.stderr
    assert "flawed moves: X 0, O 0" in r.stdout and (tmp_path / "self.npz").exists()


def test_verify_tictactoe_shipped_and_a_flawed_model(tmp_path):
    r = qlearn("tictactoe", "verify", "--games", "2000", "--perfect-games", "200")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("0 flawed moves") == 2 and "PASSED" in r.stdout
    assert "0 losses in 2,000 games" in r.stdout and "200 draws" in r.stdout
    weak = tmp_path / "weak"
    r = qlearn("tictactoe", "train", "--out", str(weak), "--episodes", "1", "--side", "x")
    assert r.returncode == 0, r.stderr
    r = qlearn("tictactoe", "verify", str(weak / "x.npz"), "--games", "500", "--json")
    assert r.returncode == 1
    report = json.loads(r.stdout)
    assert not report["passed"] and report["reports"][0]["flaws"] > 0


@pytest.mark.parametrize(
    "args,message",
    [
        (["tictactoe", "train", "--opponent", "clever"], "unknown opponent 'clever'"),
        (["tictactoe", "train", "--starts", "some"], "unknown starts 'some'"),
        (["tictactoe", "train", "--algo", "sarsa"], "No such option '--algo'"),
        (["tictactoe", "verify", "/nonexistent/x.npz"], "no such file"),
    ],
)
def test_tictactoe_bad_input_exits_2(args, message):
    r = qlearn(*args)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------ DQN
def test_train_dqn_run_folder_resume_and_plot(tmp_path):
    pytest.importorskip("torch")
    run = tmp_path / "run"
    args = [
        "dqn",
        "train",
        "CartPole-v1",
        "--steps",
        "2500",
        "--learning-starts",
        "300",
        "--run-dir",
        str(run),
        "--checkpoint-every",
        "1000",
        "--eval-episodes",
        "5",
        "--select-every",
        "1000",
        "--select-episodes",
        "3",
    ]
    r = qlearn(*args, "--json", "--plot", str(tmp_path / "curve.png"))
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["steps"] == 2500 and data["algo"] == "dqn" and data["eval"]["episodes"] == 5
    sel = data["selection"]  # at 1000, 2000 and the end, 3 episodes each, apart from the 2500
    assert sel["evaluations"] == 3 and sel["episodes"] == 9 and sel["env_steps"] >= 9
    assert sel["best_step"] in (1000, 2000, 2500) and sel["reached_threshold"] is False
    for name in ("metrics.csv", "checkpoint.safetensors", "model.safetensors"):
        assert (run / name).is_file()
    assert (tmp_path / "curve.png").read_bytes()[:4] == b"\x89PNG"
    header = (run / "metrics.csv").read_text().splitlines()[0]
    assert header.startswith("step,episode,return,length,epsilon")
    # Resuming a finished run: nothing left to do, the same result.
    r2 = qlearn(*args, "--json", "--resume")
    assert r2.returncode == 0, r2.stderr
    assert json.loads(r2.stdout)["final_returns"] == data["final_returns"]
    assert json.loads(r2.stdout)["selection"] == sel
    assert json.loads(r2.stdout)["eval"] == data["eval"]  # the same kept weights
    r3 = qlearn("eval", str(run / "model.safetensors"), "--episodes", "3", "--json")
    assert r3.returncode == 0, r3.stderr
    assert json.loads(r3.stdout)["algo"] == "dqn" and json.loads(r3.stdout)["episodes"] == 3
    r4 = qlearn("eval", str(run / "model.safetensors"), "--episodes", "3")
    assert r4.returncode == 0 and "mean return" in r4.stdout
    assert "success" not in r4.stdout  # CartPole defines no success


@pytest.mark.parametrize(
    "args,message",
    [
        (["--lr", "-1"], "lr must be a positive number"),
        (["--hidden", "a,b"], "give layer sizes like 64,64"),
        (["--device", "tpu"], "unknown device 'tpu'"),
        (["--alpha", "0.1"], "No such option '--alpha'"),
        (["--steps", "0"], "0 is not in the range x>=1"),
    ],
)
def test_dqn_bad_input_exits_2(args, message):
    pytest.importorskip("torch")
    r = qlearn("dqn", "train", "CartPole-v1", "--steps", "10", *args)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_train_and_route_draw_their_pictures(tmp_path):
    curve, policy, route = tmp_path / "c.png", tmp_path / "p.png", tmp_path / "r.png"
    r = qlearn(
        "train",
        "frozenlake",
        "--episodes",
        "3000",
        "--plot",
        str(curve),
        "--plot-seeds",
        "3",
        "--plot-policy",
        str(policy),
        "--json",
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["plot"] == str(curve) and data["plot_policy"] == str(policy)
    assert curve.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and policy.stat().st_size > 10_000
    r = qlearn("route", "L1", "L9", "--plot", str(route))
    assert r.returncode == 0 and route.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args,message",
    [
        (["train", "CartPole-v1", "--plot-policy", "x.png"], "has no policy picture"),
        (["train", "CartPole-v1", "--plot-seeds", "3", "--plot", "x.png"], "needs an environment"),
        (["train", "taxi", "--plot-seeds", "0"], "0 is not in the range"),
        (["route", "L1", "L9", "--plot", "/nonexistent/r.png"], "does not exist"),
    ],
)
def test_picture_options_refuse_bad_input(args, message, tmp_path):
    r = qlearn(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert not (tmp_path / "x.png").exists()
