"""What only a real process shows: Ctrl-C at any moment, a closed pipe, registration
on import, a locked run folder, writes that stay where the user said."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from qlearn.apps.tictactoe.training import MODELS
from qlearn.cli import main
from qlearn.io import folder_lock

QLEARN = [sys.executable, "-m", "qlearn"]
LAUNCHER = [sys.executable, "-c", "import qlearn_launcher; qlearn_launcher.main()"]


def _launcher_loaded_after() -> float:
    """Seconds from a process's start until the launcher module has loaded (the
    interpreter's own start-up and the search for the module, in which Python handles
    Ctrl-C itself): the least of three, on this machine as it is now."""
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import qlearn_launcher"], check=True)
        times.append(time.perf_counter() - t0)
    return min(times)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("after", [0.02, 0.08, 0.15, 0.3, 0.6, 0.9])
def test_ctrl_c_at_any_moment_is_one_line_and_exit_130(after, tmp_path):
    """From the launcher's first line (the heavy imports included) to the work itself:
    never a traceback, never a command that goes on to report success. ``after``
    counts from the moment the launcher has loaded, measured on the machine as it is
    (30 ms on a quiet one, over 80 under load): before it, Python handles Ctrl-C."""
    start = _launcher_loaded_after()
    p = subprocess.Popen(
        [*LAUNCHER, "train", "taxi", "--episodes", "5000000", "--eval-episodes", "5"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(start + after)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, out, err)
    assert err.strip().splitlines() == ["qlearn: interrupted"]
    assert "Training finished" not in out


def test_a_closed_pipe_ends_quietly(tmp_path):
    cmd = " ".join(LAUNCHER[:2]) + ' "import qlearn_launcher; qlearn_launcher.main()"'
    r = subprocess.run(
        ["bash", "-c", f"{cmd} route L1 L9 | head -1; exit ${{PIPESTATUS[0]}}"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.startswith("Optimal route")


def test_import_qlearn_registers_its_environments():
    code = (
        "import gymnasium as gym, qlearn; gym.make('qlearn/SlipGrid-v0'); "
        "gym.make('qlearn/TicTacToe-v0'); print('ok')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "ok", r.stderr


def test_a_run_folder_in_use_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with folder_lock(tmp_path / "run"):
        result = CliRunner().invoke(
            main, ["dqn", "train", "CartPole-v1", "--steps", "20", "--run-dir", "run"]
        )
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        "qlearn: error: run folder run is in use by another run; wait for it or give another folder"
    )


def test_a_plot_into_a_missing_folder_fails_before_training(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["train", "taxi", "--out", "m.npz", "--plot", "no/c.png"])
    assert result.exit_code == 2 and "the folder no does not exist" in result.stderr
    assert not (tmp_path / "m.npz").exists()  # nothing trained, nothing saved


def _digest(folder: Path) -> str:
    return hashlib.sha256(
        b"".join(p.read_bytes() for p in sorted(folder.glob("*.npz")))
    ).hexdigest()


def test_training_tictactoe_never_writes_into_the_package(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = _digest(MODELS)
    result = CliRunner().invoke(
        main, ["tictactoe", "train", "--opponent", "random", "--episodes", "2000"]
    )
    assert result.exit_code == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.npz", "x.npz"]
    assert _digest(MODELS) == shipped
    result = CliRunner().invoke(main, ["tictactoe", "verify", "x.npz", "--games", "100"])
    assert "x.npz as X" in result.stdout  # verify names the model it checks


def test_the_game_says_which_model_it_plays(tmp_path):
    r = subprocess.run(
        [*QLEARN, "play", "tictactoe", "--side", "x"],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        cwd=tmp_path,
    )
    assert r.returncode == 0 and f"The agent's model: {MODELS / 'x.npz'}" in r.stdout


@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is not None,
    reason="Stable-Baselines3 is installed here",
)
def test_the_dqn_benchmark_says_what_is_missing_at_once():
    script = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_dqn_cartpole.py"
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "Stable-Baselines3 is not installed" in r.stderr
    assert time.perf_counter() - t0 < 60  # it did not train first


def test_the_dqn_benchmark_refuses_to_report_on_its_tuning_seeds():
    script = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_dqn_cartpole.py"
    r = subprocess.run(
        [sys.executable, str(script), "--first-seed", "30", "--seeds", "20", "--no-sb3"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "seeds 30-49 overlap the tuning seeds 0-39" in r.stderr


def test_the_slip_grid_learns_its_planned_policy_by_default(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["train", "slipgrid", "--json"])
    data = json.loads(result.stdout)
    assert data["optimality_gap"] == pytest.approx(0.0, abs=1e-12)
    assert data["policy_agreement"] == 1.0


def test_pettingzoo_self_play_forfeits_an_illegal_move_onto_the_opponent():
    from qlearn.apps.tictactoe.game import X, game
    from qlearn.apps.tictactoe.pettingzoo_env import PettingZooSelfPlay

    env = PettingZooSelfPlay()
    env.reset(seed=0)
    env.step(4)  # X in the centre
    s, r, terminated, _, _ = env.step(4)  # O onto X's square: illegal, O loses
    assert terminated and r == -1.0
    assert tuple(game().boards[s]) == (0, 0, 0, 0, X, 0, 0, 0, 0)  # the board as it was


def test_stdin_that_is_not_utf8_is_asked_again(tmp_path):
    env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict"}
    r = subprocess.run(
        [*QLEARN, "play", "tictactoe", "--side", "x"],
        input=b"\xff\xfe\n",
        capture_output=True,
        env=env,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert b"is not a number" in r.stdout and b"Goodbye." in r.stdout
