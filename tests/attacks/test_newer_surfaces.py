"""The newer command lines attacked (sweeps, the applications, serve, bench, the
outputs of every command): each case exits 2 with one line on stderr, no traceback,
nothing written where the command line did not say, and no folder left behind."""

from __future__ import annotations

import hashlib
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import qlearn
from qlearn.cli import main
from qlearn.sweep.run import columns
from qlearn.sweep.spec import parse_spec, tomllib

PACKAGE = Path(qlearn.__file__).resolve().parent

SPEC = 'env = "taxi"\nalgo = "q"\nepisodes = 10\nseeds = 1\n'


def _spec(extra: str = "", head: str = SPEC) -> str:
    return head + extra


# name -> TOML text; each is refused by `qlearn sweep NAME.toml --dry-run` and without it.
SPECS = {
    "deep": 'env = "taxi"\nalgo = "q"\nepisodes = 10\nx = ' + "[" * 100_000 + "]" * 100_000,
    "seed too big": _spec(head=SPEC.replace("seeds = 1", "seeds = [18446744073709551616]")),
    "seed past int64": _spec(head=SPEC.replace("seeds = 1", "seeds = [9223372036854775808]")),
    "seeds 10**12": _spec(head=SPEC.replace("seeds = 1", "seeds = 1000000000000")),
    "gamma text": _spec('[fixed]\ngamma = "0.6"\n'),
    "gamma bool": _spec("[fixed]\ngamma = true\n"),
    "zero_sum text": _spec('[fixed]\nzero_sum = "yes"\n'),
    "penalty text": _spec('[fixed]\npenalty_threshold = "low"\n'),
    "random infinite": _spec("[random]\nsamples = 2\n[random.alpha]\nlow = -inf\nhigh = inf\n"),
    "random nan": _spec("[random]\nsamples = 2\n[random.alpha]\nlow = nan\nhigh = 0.5\n"),
    "random out of range": _spec("[random]\nsamples = 2\n[random.alpha]\nlow = 0.1\nhigh = 5\n"),
    "grid out of range": _spec("[grid]\nalpha = [0.1, 7.0]\n"),
    "grid text": _spec('[grid]\ngamma = [0.5, "high"]\n'),
    "optuna billion": _spec(
        'search = "optuna"\n[optuna]\ntrials = 1000000000\n[random.alpha]\nlow = 0.1\nhigh = 0.5\n'
    ),
    "unknown env": _spec(head=SPEC.replace('"taxi"', '"NoSuchEnv-v9"')),
    "huge env name": _spec(head=SPEC.replace('"taxi"', '"' + "x" * 1_000_000 + '"')),
}

# what the one line must say, where it matters
SAYS = {
    "deep": "nested too deep",
    "seed too big": "0..2**63-1",
    "seeds 10**12": "more trials than",
    "gamma text": "gamma must be in [0, 1], got '0.6'",
    "zero_sum text": "zero_sum must be True or False",
    "random infinite": "finite low and high",
    "random out of range": "[random.alpha] low = 0.1, high = 5",
    "grid out of range": "[grid] alpha = 7.0",
    "grid text": "[grid] gamma = 'high'",
    "optuna billion": "trials = 1,000,000,000 is more than",
    "unknown env": "unknown environment 'NoSuchEnv-v9'",
}

# (a sweep's stored results.csv, curves.json) that --resume must refuse
COLUMNS = ",".join(columns(parse_spec(tomllib.loads(SPEC)))) + "\n"
FOREIGN = {
    "random bytes": (bytes(range(256)) * 4, None),
    "latin-1": ("seed,é\n0,1\n".encode("latin-1"), None),
    "seed abc": ((COLUMNS + "abc,1,1,1,0,1,,10\n").encode(), None),
    "metric x": ((COLUMNS + "0,x,1,1,0,1,,10\n").encode(), None),
    "ragged row": ((COLUMNS + "0,1,1\n").encode(), None),
    "curves not json": (None, b"{not json"),
    "curves a list": (None, b"[1, 2, 3]"),
    "curves of text": (None, b'{"k": ["a"]}'),
}


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "__pycache__" not in p.parts
    }


@pytest.fixture(scope="module")
def package_before():
    return _snapshot(PACKAGE)


def _refused(args: list[str], says: str | None = None) -> str:
    result = CliRunner().invoke(main, args)
    err = result.stderr
    assert result.exit_code == 2, (args[:4], result.exit_code, err[-800:], result.stdout[-300:])
    assert "Traceback" not in err + result.stdout, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qlearn: error: "), (args[:4], err[-800:])
    assert len(lines[0]) < 600, "an error names the bad value, never echoes all of it"
    if says is not None:
        assert says in lines[0], (says, lines[0])
    return lines[0]


pytestmark = pytest.mark.timeout(120)  # no case may hang


@pytest.mark.parametrize("name", sorted(SPECS))
@pytest.mark.parametrize("dry_run", [True, False], ids=["dry-run", "run"])
def test_a_bad_sweep_spec_is_refused_before_any_work(name, dry_run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPECS[name])
    _refused(["sweep", "spec.toml", *(["--dry-run"] if dry_run else [])], SAYS.get(name))
    assert not (tmp_path / "sweeps").exists()  # no folder left behind


@pytest.mark.parametrize("name", sorted(FOREIGN))
def test_resume_over_another_table_is_refused(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPEC)
    folder = tmp_path / "out"
    results, curves = FOREIGN[name]
    folder.mkdir()
    (folder / "results.csv").write_bytes(results or COLUMNS.encode())
    if curves is not None:
        (folder / "curves.json").write_bytes(curves)
    before = _snapshot(folder)
    _refused(["sweep", "spec.toml", "--out", "out", "--resume"], "not this sweep's")
    assert _snapshot(folder) == before


@pytest.mark.parametrize(
    "address,says",
    [
        ("banana", "--address must be HOST:PORT"),
        ("ray://127.0.0.1:1", "no Ray cluster at 'ray://127.0.0.1:1'"),
        ("127.0.0.1:1", "no Ray cluster at '127.0.0.1:1'"),
        ("127.0.0.1:99999", "--address must be HOST:PORT"),
        ("no-such-host.invalid:6379", "no Ray cluster"),
    ],
)
def test_a_ray_address_with_no_cluster_is_refused_at_once(address, says, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPEC)
    _refused(["sweep", "spec.toml", "--backend", "ray", "--address", address], says)
    assert not (tmp_path / "sweeps").exists()


LINES = [
    (["traffic", "--arrival-rate", "1e-300"], "0.001<=x<0.5"),
    (["traffic", "--arrival-rate", "nan"], "0.001<=x<0.5"),
    (["traffic", "--queue-cap", "60"], "1<=x<=40"),
    (["corridor", "--episodes", "1"], "2<=x<=10000"),
    (["bench", "planning", "--frozen-lake", "1"], "2<=x<=2000"),
    (["bench", "planning", "--sizes", "abc"], "give state counts"),
    (["bench", "planning", "--tol", "nan"], "1e-15<=x<=0.01"),
    (["bench", "scale", "--rules", ""], "give TD rules"),
    (["bench", "scale", "--rules", "q,nope"], "'nope'"),
    (["serve", "--host", "no-such-host.invalid"], "--host 'no-such-host.invalid'"),
    (["serve", "--host", "8.8.8.8"], "cannot listen on '8.8.8.8'"),
    (["train", "taxi", "--episodes", "5", "--out", "same.npz", "--plot", "same.npz"],
     "--out and --plot are the same file"),
    (["train", "frozenlake", "--episodes", "5", "--plot", "x.png", "--plot-policy", "./x.png"],
     "--plot and --plot-policy are the same file"),
    (["train", "taxi", "--episodes", "5", "--plot", str(PACKAGE / "x.png")],
     "inside the installed qlearn package"),
    (["train", "taxi", "--episodes", "5", "--out", str(PACKAGE / "apps" / "x.npz")],
     "inside the installed qlearn package"),
    (["dqn", "train", "CartPole-v1", "--steps", "10", "--run-dir", str(PACKAGE / "runs")],
     "inside the installed qlearn package"),
    (["dqn", "train", "CartPole-v1", "--steps", "10", "--out", "m.npz", "--plot", "m.npz"],
     "--out and --plot are the same file"),
    (["sweep", "spec.toml", "--out", str(PACKAGE / "sweeps")], "inside the installed qlearn"),
    (["sweep", "spec.toml", "--out", "file.txt"], "'file.txt' is a file"),
]  # fmt: skip


@pytest.mark.parametrize("args,says", LINES, ids=[" ".join(a[:3]) for a, _ in LINES])
def test_a_bad_command_line_is_refused(args, says, tmp_path, monkeypatch, package_before):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPEC)
    (tmp_path / "file.txt").write_text("a file")
    _refused(args, says)
    assert not (tmp_path / "sweeps").exists() and not (tmp_path / "runs").exists()
    assert not (tmp_path / "same.npz").exists()
    assert _snapshot(PACKAGE) == package_before  # nothing written into the package


# Every option of the newer commands, with values no option of its kind takes
# (tests/attacks/test_command_lines.py does the same for the older ones): each a
# command that runs quickly when every value is fine (the controls below run them).
NOT_A_NUMBER = ["", "abc", "1,5", "0x10", "--", "1e", "three"]
BAD_COUNT = ["0", "-1", "1.5", "nan", "inf", "1e400", "True", *NOT_A_NUMBER]
HUGE = ["1000000000000", "99999999999999999999"]
BAD_SEED = ["-1", "1.5", "nan", "abc", ""]
BAD_PLOT = ["nofolder/x.png", "."]
FAST = {
    "traffic": ["traffic", "--queue-cap", "3", "--episodes", "2"],
    "news": ["news", "--rounds", "50", "--sessions", "20"],
    "webconfig": ["webconfig", "--chunks", "1"],
    "corridor": ["corridor", "--intersections", "2", "--steps", "10", "--episodes", "2"],
    "bench planning": ["bench", "planning", "--sizes", "50", "--frozen-lake", "4"],
    "bench scale": ["bench", "scale", "--sizes", "50", "--episodes", "2", "--repeats", "1",
                    "--no-taxi", "--rules", "q"],
    "train dyna-q": ["train", "dynamaze", "--algo", "dyna-q", "--episodes", "3"],
    "train dyna-q-plus": ["train", "blockingmaze", "--algo", "dyna-q-plus", "--episodes", "3"],
    "train prioritized-sweeping": ["train", "dynamaze", "--algo", "prioritized-sweeping",
                                   "--episodes", "3"],
    "train q": ["train", "dynamaze", "--episodes", "3"],
    "book": ["book", "8.2", "--runs", "2"],
    "book example": ["book", "example-8.4", "--runs", "1"],
    "bench dyna": ["bench", "dyna", "--episodes", "1", "--repeats", "1"],
    "train sarsa-lambda": ["train", "frozenlake", "--algo", "sarsa-lambda", "--episodes", "3"],
    "train tree-backup": ["train", "frozenlake", "--algo", "tree-backup", "--episodes", "3"],
    "train n-step-sarsa": ["train", "frozenlake", "--algo", "n-step-sarsa", "--episodes", "3"],
    "train linear-sarsa": ["train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes", "2"],
    "book 10.2": ["book", "10.2", "--runs", "1"],
    "bench traces": ["bench", "traces", "--episodes", "1", "--repeats", "1"],
}  # fmt: skip
BAD_UNIT = ["-0.1", "1.5", "nan", "inf", "1e400", *NOT_A_NUMBER]
BAD_WEIGHT = ["-1", "-1e-9", "nan", "inf", "1e400", *NOT_A_NUMBER]
BAD_PLANNING = ["-1", "1.5", "nan", "inf", "10001", "1000001", *NOT_A_NUMBER, *HUGE]
OPTIONS = [
    ("traffic", "--arrival-rate", ["0", "-0.1", "0.5", "1", "nan", "inf", *NOT_A_NUMBER]),
    ("traffic", "--queue-cap", [*BAD_COUNT, "41", *HUGE]),
    ("traffic", "--episodes", BAD_COUNT + HUGE),
    ("traffic", "--seed", BAD_SEED),
    ("traffic", "--plot", BAD_PLOT),
    ("news", "--rounds", BAD_COUNT + HUGE),
    ("news", "--sessions", BAD_COUNT + HUGE),
    ("news", "--seed", BAD_SEED),
    ("news", "--plot", BAD_PLOT),
    ("webconfig", "--chunks", BAD_COUNT + HUGE),
    ("webconfig", "--seed", BAD_SEED),
    ("webconfig", "--plot", BAD_PLOT),
    ("corridor", "--intersections", ["0", "1", "7", "-1", "1.5", "abc", ""]),
    ("corridor", "--steps", BAD_COUNT + HUGE),
    ("corridor", "--episodes", ["0", "1", "10001", "-1", "1.5", "abc"]),
    ("corridor", "--seed", BAD_SEED),
    ("bench planning", "--sizes", ["", "0", "-5", "1,,2", "1.5", "abc", "100000000000"]),
    ("bench planning", "--frozen-lake", ["0", "1", "-1", "2001", "1.5", "abc"]),
    ("bench planning", "--tol", ["0", "-1", "1", "nan", "inf", "abc"]),
    ("bench planning", "--seed", BAD_SEED),
    ("bench scale", "--sizes", ["", "0", "-5", "abc", "1e400", "100000000000"]),
    ("bench scale", "--outcomes", ["0", "-1", "1.5", "abc", "1000"]),
    ("bench scale", "--episodes", ["0", "-1", "abc", "10000001"]),
    ("bench scale", "--repeats", ["0", "-1", "abc"]),
    ("bench scale", "--rules", ["", "nope", "q,,", "Q"]),
    ("bench scale", "--seed", BAD_SEED),
    ("train dyna-q", "--planning-steps", BAD_PLANNING),
    ("train dyna-q", "--model", ["", "exact", "Counts", "last,counts"]),
    ("train dyna-q-plus", "--kappa", BAD_WEIGHT),
    ("train dyna-q-plus", "--planning-steps", ["-5", "abc"]),
    ("train prioritized-sweeping", "--theta", BAD_WEIGHT),
    ("train prioritized-sweeping", "--planning-steps", ["-5", "2.5"]),
    # a Dyna option given to a TD rule: refused, naming it, not ignored
    ("train q", "--planning-steps", ["5", "0"]),
    ("train q", "--kappa", ["0.001"]),
    ("train q", "--theta", ["0"]),
    ("train q", "--model", ["last"]),
    ("book", "--runs", [*BAD_COUNT, "10001", *HUGE]),
    ("book", "--seed", BAD_SEED),
    ("book", "--plot", BAD_PLOT),
    ("book example", "--runs", ["0", "-3", "abc"]),
    ("bench dyna", "--episodes", [*BAD_COUNT, "10001", *HUGE]),
    ("bench dyna", "--repeats", ["0", "-1", "1.5", "abc", "101"]),
    ("bench dyna", "--seed", BAD_SEED),
    # issue 26: n-step returns, traces, tile coding
    ("train n-step-sarsa", "--n", ["0", "-1", "1.5", "10001", "abc", "", *HUGE]),
    ("train tree-backup", "--n", ["0", "2.5", "abc"]),
    ("train tree-backup", "--target-epsilon", BAD_UNIT),
    ("train sarsa-lambda", "--lam", BAD_UNIT),
    ("train sarsa-lambda", "--trace", ["", "sticky", "Replacing", "dutch,replacing"]),
    ("train linear-sarsa", "--lam", BAD_UNIT),
    ("train linear-sarsa", "--tilings", ["0", "-1", "1.5", "abc", ""]),
    ("train linear-sarsa", "--tiles-per-dim", ["0", "-3", "abc", "100000000"]),
    ("train linear-sarsa", "--hashed-size", ["0", "-1", "abc", "1000000000000000"]),
    ("train linear-sarsa", "--alpha", ["0", "-0.1", "1.5", "nan", "abc"]),
    ("train linear-sarsa", "--plot-policy", BAD_PLOT),
    # an option of other learners: refused, naming it, not ignored
    ("train q", "--n", ["4"]),
    ("train q", "--lam", ["0.5"]),
    ("train q", "--trace", ["dutch"]),
    ("train q", "--target-epsilon", ["0"]),
    ("train q", "--tilings", ["8"]),
    ("train sarsa-lambda", "--n", ["3"]),
    ("train sarsa-lambda", "--tilings", ["8"]),
    ("train n-step-sarsa", "--lam", ["0.5"]),
    ("train linear-sarsa", "--n", ["3"]),
    ("train linear-sarsa", "--planning-steps", ["5"]),
    ("train linear-sarsa", "--plot-seeds", ["2"]),
    ("book 10.2", "--runs", ["0", "-1", "abc", "10001"]),
    ("book 10.2", "--seed", BAD_SEED),
    ("bench traces", "--episodes", [*BAD_COUNT, "1001", *HUGE]),
    ("bench traces", "--repeats", ["0", "-1", "1.5", "abc", "101"]),
    ("bench traces", "--seed", BAD_SEED),
]
OPTION_CASES = [(c, o, v) for c, o, values in OPTIONS for v in values]


@pytest.mark.parametrize(
    "command,option,value", OPTION_CASES, ids=[f"{c} {o}={v!r}" for c, o, v in OPTION_CASES]
)
def test_a_bad_option_value_is_refused(command, option, value, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [*FAST[command]]
    if option in args:  # the fast prefix's own value replaced
        i = args.index(option)
        del args[i : i + 2]
    _refused([*args, f"{option}={value}"])
    assert list(tmp_path.iterdir()) == []  # nothing written, no folder left


@pytest.mark.parametrize("figure", ["8.3", "", "8.2,8.4", "example-8.5", "10.3", "12.1", "8.2 "])
def test_an_unknown_book_figure_is_refused(figure, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(["book", figure, "--runs", "1"])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", sorted(FAST))
def test_each_fast_command_runs_with_good_values(command, tmp_path, monkeypatch):
    """The controls: each prefix above, every value fine, exits 0, so the refusals
    are the bad value's."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, [*FAST[command], "--json"])
    assert result.exit_code == 0, (command, result.stderr[-800:])


def test_serve_on_a_port_in_use_is_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        _refused(["serve", "--port", str(port)], f"port {port}: Address already in use")


@pytest.mark.parametrize(
    "command,redirect",
    [
        ("play tictactoe", "> /dev/full"),
        ("train frozenlake --episodes 10", "> /dev/full"),
        ("--help", "> /dev/full"),
        ("train frozenlake --episodes 10 --alpha 2", "2> /dev/full"),
    ],
)
def test_an_output_that_cannot_be_written_is_one_line_and_exit_2(command, redirect, tmp_path):
    line = f"{sys.executable} -m qlearn {command} {redirect} < /dev/null"
    r = subprocess.run(["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr
    if redirect.startswith(">"):  # stderr can be written: the one line
        assert r.stderr.strip() == "qlearn: error: cannot write the output: No space left on device"


def test_a_good_sweep_still_runs_and_makes_its_folder(tmp_path, monkeypatch):
    """A control: the same runner, a good spec, exit 0 and the folder made."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPEC)
    result = CliRunner().invoke(main, ["sweep", "spec.toml", "--out", "out"])
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "out" / "results.csv").is_file()


def test_the_attack_counts():
    cases = 2 * len(SPECS) + len(FOREIGN) + 5 + len(LINES) + 1 + 4 + len(OPTION_CASES)
    # issue 24's, Dyna's options, book's, bench dyna's, issue 26's
    assert cases >= 202 + 55 + 30 + 27 + 100


@pytest.mark.parametrize(
    "args, says",
    [
        (["train", "taxi", "--algo", "linear-sarsa", "--episodes", "2"], "finitely many states"),
        (["train", "Pendulum-v1", "--algo", "linear-q", "--episodes", "2"], "Discrete actions"),
        (["train", "CartPole-v1", "--algo", "sarsa-lambda", "--episodes", "2"], "Discrete"),
        (["train", "CartPole-v1", "--algo", "linear-sarsa", "--episodes", "2", "--plot-policy",
          "c.png"], "over two variables"),
        (["train", "MountainCar-v0", "--algo", "linear-sarsa", "--episodes", "2", "--plot-policy",
          "c.png", "--plot", "c.png"], "same file"),
    ],
)  # fmt: skip
def test_a_learner_on_an_env_it_cannot_learn_is_one_line(args, says, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(args, says)
    assert list(tmp_path.iterdir()) == []


# Issue 27's exports, on real models: (command line, what its one line says).
EXPORT_LINES = [
    (["export"], "Missing argument 'MODEL'"),
    (["export", "taxi.npz"], "give one of --json and --onnx"),
    (["export", "taxi.npz", "--json", "--onnx", "x.onnx"], "give one of --json and --onnx"),
    (["export", "taxi.npz", "--onnx", "x.onnx"], "--onnx is for a DQN"),
    (["export", "cp.safetensors", "--json"], "not a Q-table: use --onnx"),
    (["export", "car.npz", "--json"], "it has no table to export"),
    (["export", "car.npz", "--onnx", "x.onnx"], "--onnx is for a DQN"),
    (["export", "cp.safetensors", "--onnx", "x.onnx", "--out", "y.json"], "--out is where"),
    (["export", "taxi.npz", "--json", "--out", "nofolder/t.json"], "nofolder"),
    (["export", "taxi.npz", "--json", "--out", "taxi.npz"], "the same file"),
    (["export", "taxi.npz", "--json", "--out", "."], "'.'"),
    (["export", "taxi.npz", "--json", "--out", str(PACKAGE / "t.json")], "installed qlearn"),
    (["export", "missing.npz", "--json"], "missing.npz"),
    (["export", "junk.npz", "--json"], "junk.npz"),
    (["export", "junk.safetensors", "--onnx", "x.onnx"], "junk.safetensors"),
    (["export", "cp.safetensors", "--onnx", "cp.safetensors"], "the same file"),
    (["export", "cp.safetensors", "--onnx", "nofolder/x.onnx"], "nofolder"),
    (["dqn", "export"], "Missing argument 'MODEL'"),
    (["dqn", "export", "cp.safetensors"], "Missing option '--onnx'"),
    (["dqn", "export", "taxi.npz", "--onnx", "x.onnx"], "taxi.npz"),
    (["dqn", "export", "missing.safetensors", "--onnx", "x.onnx"], "missing.safetensors"),
    (["dqn", "export", "cp.safetensors", "--onnx", "cp.safetensors"], "the same file"),
    (["dqn", "export", "cp.safetensors", "--onnx", "."], "'.'"),
    (["dqn", "export", "cp.safetensors", "--onnx", str(PACKAGE / "x.onnx")], "installed qlearn"),
]


@pytest.fixture(scope="module")
def export_models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    table = qlearn.QLearning()
    table.fit("taxi", episodes=50, seed=0)
    table.save(folder / "taxi.npz")
    net = qlearn.DQN(hidden=(8,), learning_starts=10, batch_size=4)
    net.fit("CartPole-v1", steps=30, seed=0, progress=False)
    net.save(folder / "cp.safetensors")
    car = qlearn.LinearSarsa(tilings=2, tiles_per_dim=2)
    car.fit("MountainCar-v0", episodes=1, seed=0, progress=False)
    car.save(folder / "car.npz")
    return folder


@pytest.mark.parametrize("args,says", EXPORT_LINES, ids=[" ".join(a) for a, _ in EXPORT_LINES])
def test_a_bad_export_is_refused_and_writes_nothing(args, says, export_models, tmp_path,
                                                    monkeypatch, package_before):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    for p in export_models.iterdir():
        (tmp_path / p.name).write_bytes(p.read_bytes())
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not a zip")
    (tmp_path / "junk.safetensors").write_bytes(b"\x08\x00\x00\x00\x00\x00\x00\x00{}")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    _refused(args, says)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert after == before  # nothing written, nothing changed
    assert _snapshot(PACKAGE) == package_before
