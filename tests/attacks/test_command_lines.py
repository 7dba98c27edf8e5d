"""The command line attacked: every command, every option, with values no option takes.

Each case runs the real command (in this process, through click's runner) in a
fresh folder and asserts: exit code 2, exactly one line on stderr, no traceback,
and no file changed that the command line did not name (the shipped models
included).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from qlearn.apps.tictactoe.training import MODELS
from qlearn.cli import main

# Values no option of the kind accepts.
NOT_A_NUMBER = ["", "abc", "1,5", "0x10", "--", "nan(", "1e", "three"]
BAD_POSITIVE_INT = ["0", "-1", "-100", "1.5", "nan", "inf", "1e400", "True", *NOT_A_NUMBER]
HUGE_INT = ["1000000000000", "99999999999999999999"]
BAD_UNIT = ["-0.1", "1.5", "nan", "inf", "-inf", "1e400", *NOT_A_NUMBER]
BAD_OPEN_UNIT = ["0", *BAD_UNIT]  # alpha: (0, 1]
BAD_SEED = ["-1", "1.5", "nan", "abc", ""]
BAD_SCHEDULE = [
    "linear:1:0.05",
    "linear:a:b:c",
    "exponential:1:0.1:2",
    "cubic:1:2:3",
    "linear:1:0:0",
]

# (command prefix that runs quickly when every value is fine, option, bad values)
FAST_TRAIN = ["train", "taxi", "--episodes", "20", "--eval-episodes", "2"]
FAST_DQN = ["dqn", "train", "CartPole-v1", "--steps", "30", "--learning-starts", "10",
            "--batch-size", "4", "--eval-episodes", "1", "--run-dir", "run"]  # fmt: skip
FAST_TTT = ["tictactoe", "train", "--episodes", "10", "--side", "x"]
FAST_ROUTE = ["route", "L1", "L9"]
FAST_BENCH = ["bench", "taxi", "--episodes", "10", "--python-episodes", "1", "--seeds", "1"]
FAST_VERIFY = ["tictactoe", "verify", "--games", "10", "--perfect-games", "10"]

OPTIONS = [
    (FAST_TRAIN, "--alpha", BAD_OPEN_UNIT + BAD_SCHEDULE),
    (FAST_TRAIN, "--gamma", BAD_UNIT),
    (FAST_TRAIN, "--epsilon", BAD_UNIT + BAD_SCHEDULE),
    (FAST_TRAIN, "--penalty-threshold", ["nan", "inf", "-inf", *NOT_A_NUMBER]),
    (FAST_TRAIN, "--episodes", BAD_POSITIVE_INT + HUGE_INT),
    (FAST_TRAIN, "--eval-episodes", BAD_POSITIVE_INT + HUGE_INT),
    (FAST_TRAIN, "--seed", BAD_SEED),
    (FAST_TRAIN, "--algo", ["", "Q", "dqn", "sarsa2"]),
    (FAST_DQN, "--hidden", ["", "0", "-1", "a,b", "64,,x", "1.5", "100000000000", "64;64"]),
    (FAST_DQN, "--lr", ["0", "-1", "nan", "inf", *NOT_A_NUMBER]),
    (FAST_DQN, "--lr-final", ["0", "-1", "nan", "inf", "abc"]),
    (FAST_DQN, "--gamma", BAD_UNIT),
    (FAST_DQN, "--buffer-size", ["0", "-1", "1.5", "abc", "10000000000", "2"]),
    (FAST_DQN, "--learning-starts", ["-1", "1.5", "abc", ""]),
    (FAST_DQN, "--train-freq", ["0", "-1", "1.5", "abc"]),
    (
        FAST_DQN,
        "--seeds",
        [
            "",
            "a",
            "-1",
            "3-1",
            "0-2,1",
            "1.5",
            "0-200000",
            "0--2",
            ",",
            "0-",
            "1,,2",
            " ",
            "0-1-2",
            "x-3",
        ],
    ),  # fmt: skip
    (FAST_DQN, "--gradient-steps", ["0", "-1", "1.5", "abc"]),
    (FAST_DQN, "--tau", ["0", "-1", "nan", "inf", "1.5", "abc"]),
    (FAST_DQN, "--target-update-interval", ["0", "-1", "1.5", "abc"]),
    (FAST_DQN, "--target-update", ["0.01", "500"]),  # renamed: no such option now
    (FAST_DQN, "--n-step", ["0", "-1", "1.5", "abc"]),
    (FAST_DQN, "--max-grad-norm", ["0", "-1", "nan", "abc"]),
    (FAST_DQN, "--epsilon-start", BAD_UNIT),
    (FAST_DQN, "--epsilon-end", BAD_UNIT),
    (FAST_DQN, "--exploration-fraction", BAD_UNIT),
    (FAST_DQN, "--device", ["tpu", "", "cuda:x"]),
    (FAST_DQN, "--threads", ["0", "-1", "abc"]),
    (FAST_DQN, "--steps", BAD_POSITIVE_INT),
    (FAST_DQN, "--eval-episodes", BAD_POSITIVE_INT),
    (FAST_DQN, "--checkpoint-every", BAD_POSITIVE_INT),
    (FAST_DQN, "--seed", BAD_SEED),
    (FAST_TTT, "--opponent", ["", "clever", "mixed:", "mixed:x", "mixed:1.5", "mixed:-0.1"]),
    (FAST_TTT, "--episodes", ["0", "-1", "1.5", "abc", "1000000000000"]),
    (FAST_TTT, "--alpha", BAD_OPEN_UNIT),
    (FAST_TTT, "--gamma", BAD_UNIT),
    (FAST_TTT, "--epsilon", BAD_UNIT),
    (FAST_TTT, "--starts", ["", "some", "ALL"]),
    (FAST_TTT, "--seed", ["-1", "abc"]),
    (FAST_TTT, "--side", ["", "z", "xo"]),
    (FAST_VERIFY, "--games", BAD_POSITIVE_INT + HUGE_INT),
    (FAST_VERIFY, "--perfect-games", ["0", "-1", "abc", "1000000000000"]),
    (FAST_VERIFY, "--seed", BAD_SEED),
    (FAST_ROUTE, "--gamma", BAD_UNIT),
    (FAST_ROUTE, "--alpha", BAD_OPEN_UNIT),
    (FAST_ROUTE, "--iterations", BAD_POSITIVE_INT + HUGE_INT),
    (FAST_ROUTE, "--seed", BAD_SEED),
    (["plan", "taxi"], "--gamma", BAD_UNIT),
    (["plan", "taxi"], "--method", ["", "value", "VI", "policy"]),
    (["plan", "taxi"], "--tol", ["0", "-1", "abc", "1", "nan"]),
    (FAST_BENCH, "--episodes", ["0", "-1", "abc"]),
    (FAST_BENCH, "--python-episodes", ["0", "-1", "abc", "1000000000000"]),
    (FAST_BENCH, "--seeds", ["0", "-1", "abc", "1000000000"]),
    (FAST_BENCH, "--seed", BAD_SEED),
    (["eval", "MISSING.npz"], "--episodes", ["0", "-1", "abc"]),
]

WHOLE_LINES = [
    ["frobnicate"],
    ["train"],
    ["train", "nope"],
    ["train", "CartPole-v1", "--episodes", "5"],  # a Q-table cannot hold CartPole
    ["train", "LunarLander-v3"],  # box2d is not installed
    ["train", "taxi", "--lr", "0.1"],
    ["train", "taxi", "--opponent", "perfect"],
    ["train", "taxi", "extra"],
    ["train", "taxi", "--out", "nofolder/x.npz"],
    ["train", "taxi", "--plot", "nofolder/x.png"],
    ["train", "taxi", "--out", "."],
    ["dqn"],
    ["dqn", "train"],
    ["dqn", "train", "taxi2"],
    ["dqn", "train", "Pendulum-v1", "--steps", "10"],
    ["dqn", "train", "CartPole-v1", "--batch-size", "100000", "--buffer-size", "100"],
    ["dqn", "train", "CartPole-v1", "--alpha", "0.1"],
    ["dqn", "train", "CartPole-v1", "--plot", "nofolder/c.png"],
    [*FAST_DQN, "--seeds", "0-1", "--resume"],
    [*FAST_DQN, "--seeds", "0-1", "--seed", "3"],
    [*FAST_DQN, "--seeds", "0-1", "--plot", "c.png"],
    [*FAST_DQN, "--seeds", "0-1", "--out", "m.safetensors"],
    [*FAST_DQN, "--seeds", "0-1", "--tensorboard"],
    [*FAST_DQN, "--seeds", "0-1", "--checkpoint-every", "100"],
    ["dqn", "train", "Nope-v0", "--seeds", "0-1"],
    ["dqn", "train", "Pendulum-v1", "--seeds", "0-1", "--steps", "10"],
    ["dqn", "train", "CartPole-v1", "--seeds", "0-3000", "--buffer-size", "100000000"],
    ["eval"],
    ["eval", "missing.npz"],
    ["eval", "."],
    ["eval", "layout.csv"],
    ["eval", "random.npz"],
    ["eval", "random.safetensors"],
    ["plan"],
    ["plan", "CartPole-v1"],
    ["plan", "nope"],
    ["route"],
    ["route", "L1"],
    ["route", "L1", "L99"],
    ["route", "L1", "L9", "--layout", "missing.csv"],
    ["route", "L1", "L9", "--layout", "."],
    ["route", "L1", "L9", "--iterations", "3"],  # too few to learn: the table loops
    ["tictactoe"],
    ["tictactoe", "train", "--algo", "sarsa"],
    ["tictactoe", "verify", "missing.npz"],
    ["tictactoe", "verify", "random.npz"],
    ["tictactoe", "verify", "layout.csv"],
    ["tictactoe", "play", "--side", "z"],
    ["tictactoe", "play", "--model", "missing.npz"],
    ["play"],
    ["play", "chess"],
    ["play", "tictactoe", "--model", "random.npz"],
    ["bench"],
    ["bench", "pong"],
]

LAYOUTS = {
    "ints.json": json.dumps({"corridors": [[1, 2], [2, 3]]}),
    "mixed.json": json.dumps({"corridors": [["A", "B"], ["B", 3]]}),
    "corridors5.json": json.dumps({"corridors": 5}),
    "rewards5.json": json.dumps({"rewards": 5}),
    "rewardsdict.json": json.dumps({"rewards": {"a": 1}}),
    "ragged.json": json.dumps({"rewards": [[0, 1], [1]]}),
    "nan.json": '{"rewards": [[0, NaN], [1, 0]]}',
    "negative.json": json.dumps({"rewards": [[0, -1], [1, 0]]}),
    "huge.json": json.dumps({"rewards": [[0, 1e308], [1e308, 0]]}),
    "array.json": json.dumps([["A", "B"]]),
    "nokeys.json": json.dumps({"paths": []}),
    "badnames.json": json.dumps({"locations": [1, 2], "rewards": [[0, 1], [1, 0]]}),
    "toomany.json": json.dumps({"locations": ["A", "B", "C"], "rewards": [[0, 1], [1, 0]]}),
    "deep.json": "[" * 100_000 + "]" * 100_000,
    "big.json": json.dumps({"corridors": [[f"A{i}", f"A{i + 1}"] for i in range(10_000)]}),
    "selfloop.csv": "A,A\n",
    "triple.csv": "A,B,C\nB,C\n",
    "empty.csv": "",
    "blank.csv": "\n\n  \n",
    "header_only.csv": "A,B,C\n",
    "nonsquare.csv": "A,B\n0,1\n",
    "text_matrix.csv": "A,B,C\nx,1,0\n1,0,1\n0,1,0\n",
    "short_matrix.csv": "A,B,C\n0,1,0\n1,0,1\n",
    "binary.csv": "\xff\xfe\x00garbage",
    "unreachable.csv": "A,B\nC,D\n",
}
LAYOUT_ROUTES = {"unreachable.csv": ("A", "D")}


def _files(tmp_path: Path) -> None:
    (tmp_path / "layout.csv").write_text("A,B\nB,C\n")
    (tmp_path / "random.npz").write_bytes(bytes(range(256)) * 8)
    (tmp_path / "random.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{bad json}")
    for name, text in LAYOUTS.items():
        path = tmp_path / name
        if name == "binary.csv":
            path.write_bytes(text.encode("latin-1"))
        else:
            path.write_text(text)


def _snapshot(*folders: Path) -> dict[str, str]:
    out = {}
    for folder in folders:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _attack(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str]) -> None:
    monkeypatch.chdir(tmp_path)
    _files(tmp_path)
    before = _snapshot(tmp_path, MODELS)
    result = CliRunner().invoke(main, args)
    err = result.stderr
    assert result.exit_code == 2, (args, result.exit_code, err, result.stdout[-500:])
    assert "Traceback" not in err and "Traceback" not in result.stdout, err
    assert isinstance(result.exception, SystemExit), repr(result.exception)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qlearn: error: "), (args, err)
    after = _snapshot(tmp_path, MODELS)
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    assert not changed, f"{args} changed {sorted(changed)}"


OPTION_CASES = [
    pytest.param([*prefix, option, value], id=f"{' '.join(prefix[:2])} {option}={value!r}")
    for prefix, option, values in OPTIONS
    for value in values
]


pytestmark = pytest.mark.timeout(120)  # no case may hang


@pytest.mark.parametrize("args", OPTION_CASES)
def test_a_bad_option_value_is_one_line_and_exit_2(args, tmp_path, monkeypatch):
    _attack(tmp_path, monkeypatch, args)


@pytest.mark.parametrize("args", WHOLE_LINES, ids=" ".join)
def test_a_bad_command_line_is_one_line_and_exit_2(args, tmp_path, monkeypatch):
    _attack(tmp_path, monkeypatch, args)


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_a_bad_layout_is_one_line_and_exit_2(layout, tmp_path, monkeypatch):
    start, end = LAYOUT_ROUTES.get(layout, ("A", "B"))
    _attack(tmp_path, monkeypatch, ["route", start, end, "--layout", layout])


def test_the_attack_counts():
    """Issue 9 asks for at least 300 distinct cases."""
    assert len(OPTION_CASES) + len(WHOLE_LINES) + len(LAYOUTS) >= 300


def test_the_attack_can_pass_a_good_command(tmp_path, monkeypatch):
    """A control: a good command exits 0 under the same runner."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, FAST_TRAIN)
    assert result.exit_code == 0, result.stderr
