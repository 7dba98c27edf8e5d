"""Attacks on what the learner registry opened: a sweep's algo is now any learner
(n-step, traces, Dyna, linear over tiles, dqn), each with its own settings. Every bad
combination is refused in one line, exit 2, before any work (with --dry-run too), and
no sweep folder is left behind."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from qlearn.cli import main

pytestmark = pytest.mark.timeout(120)


def _spec(env: str, algo: str, body: str = "", budget: str = "episodes = 5") -> str:
    return f'env = "{env}"\nalgo = "{algo}"\n{budget}\nseeds = 1\n{body}'


# name -> (spec, what the one line must say)
SPECS = {
    "kappa on dyna-q": (
        _spec("dynamaze", "dyna-q", "[fixed]\nkappa = 0.001\n"),
        "kappa: not a setting of dyna-q",
    ),
    "theta on dyna-q-plus": (
        _spec("dynamaze", "dyna-q-plus", "[grid]\ntheta = [0.1]\n"),
        "theta: not a setting of dyna-q-plus",
    ),
    "n on sarsa-lambda": (
        _spec("taxi", "sarsa-lambda", "[fixed]\nn = 3\n"),
        "n: not a setting of sarsa-lambda",
    ),
    "lam on tree-backup": (
        _spec("taxi", "tree-backup", "[fixed]\nlam = 0.5\n"),
        "lam: not a setting of tree-backup",
    ),
    "planning on linear": (
        _spec("MountainCar-v0", "linear-q", "[fixed]\nplanning_steps = 5\n"),
        "planning_steps: not a setting of linear-q",
    ),
    "tilings on q": (_spec("taxi", "q", "[fixed]\ntilings = 8\n"), "tilings: not a setting of q"),
    "n zero": (_spec("taxi", "n-step-sarsa", "[grid]\nn = [2, 0]\n"), "[grid] n = 0"),
    "n huge": (_spec("taxi", "tree-backup", "[fixed]\nn = 1e300\n"), "n must be"),
    "lam 2": (_spec("taxi", "sarsa-lambda", "[grid]\nlam = [0.5, 2.0]\n"), "[grid] lam = 2.0"),
    "lam text": (_spec("taxi", "watkins-q-lambda", '[fixed]\nlam = "high"\n'), "lam"),
    "trace banana": (
        _spec("taxi", "sarsa-lambda", '[fixed]\ntrace = "banana"\n'),
        "trace must be one of",
    ),
    "tilings zero": (
        _spec("MountainCar-v0", "linear-sarsa", "[fixed]\ntilings = 0\n"),
        "tilings must be",
    ),
    "tilings past the bound": (
        _spec("MountainCar-v0", "linear-sarsa", "[fixed]\ntilings = 10000000000000000000\n"),
        "tilings must be",
    ),
    "kappa negative": (
        _spec("dynamaze", "dyna-q-plus", "[fixed]\nkappa = -1.0\n"),
        "kappa must be",
    ),
    "planning negative": (
        _spec(
            "dynamaze",
            "dyna-q",
            "[random]\nsamples = 2\n[random.planning_steps]\nlow = -5\nhigh = -1\ninteger = true\n",
        ),  # fmt: skip
        "planning_steps",
    ),
    "linear on taxi": (_spec("taxi", "linear-sarsa"), "linear-sarsa learns over a flat Box"),
    "dyna on mountain car": (_spec("MountainCar-v0", "dyna-q"), "a Q-table needs Discrete"),
    "traces on cartpole": (_spec("CartPole-v1", "sarsa-lambda"), "a Q-table needs Discrete"),
    "dqn on pendulum": (
        _spec("Pendulum-v1", "dqn", budget="steps = 5"),
        "dqn needs Discrete actions",
    ),
    "agreement on linear": (
        _spec("MountainCar-v0", "linear-q", "[metrics]\nagreement_level = 0.9\n"),
        "agreement_level is for a table's trials",
    ),
    "agreement on dqn": (
        _spec("CartPole-v1", "dqn", "[metrics]\nagreement_level = 0.9\n", budget="steps = 5"),
        "not dqn's",
    ),
    "steps for dyna": (_spec("dynamaze", "dyna-q", budget="steps = 5"), "give episodes"),
    "episodes for dqn": (_spec("CartPole-v1", "dqn"), "give steps"),
    "prioritized replay as text": (
        _spec("CartPole-v1", "dqn", '[fixed]\nprioritized_replay = "yes"\n', budget="steps = 5"),
        "prioritized_replay must be True or False",
    ),
    "dueling as a number": (
        _spec("CartPole-v1", "dqn", "[grid]\ndueling = [true, 1]\n", budget="steps = 5"),
        "dueling",
    ),
    "prioritized replay on q": (
        _spec("taxi", "q", "[fixed]\nprioritized_replay = true\n"),
        "prioritized_replay: not a setting of q",
    ),
    "dueling on linear": (
        _spec("MountainCar-v0", "linear-q", "[fixed]\ndueling = true\n"),
        "dueling: not a setting of linear-q",
    ),
    "unknown learner": (_spec("taxi", "q-lambda"), "valid: q, sarsa, expected-sarsa"),
    "learner not a string": ('env = "taxi"\nalgo = 3\nepisodes = 5\n', 'algo = "..."'),
}


@pytest.mark.parametrize("dry_run", [True, False], ids=["dry-run", "run"])
@pytest.mark.parametrize("name", sorted(SPECS))
def test_a_bad_learner_spec_is_refused_before_any_work(name, dry_run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text, says = SPECS[name]
    (tmp_path / "spec.toml").write_text(text)
    args = ["sweep", "spec.toml", *(["--dry-run"] if dry_run else [])]
    result = CliRunner().invoke(main, args)
    err = result.stderr
    assert result.exit_code == 2, (name, result.exit_code, err[-800:], result.stdout[-300:])
    assert "Traceback" not in err + result.stdout, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qlearn: error: "), (name, err[-800:])
    assert says in lines[0], (says, lines[0])
    assert not (tmp_path / "sweeps").exists()  # no folder left behind


# The DQN's two newest options at the command line and in its files.
@pytest.mark.parametrize(
    "args, says",
    [
        (["--dueling=yes"], "dueling"),
        (["--prioritized-replay", "3"], "Got unexpected extra argument"),
        (["--no-dueling", "--dueling", "--steps", "0"], "steps"),
    ],
)
def test_bad_dqn_options_are_refused_in_one_line(args, says, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["dqn", "train", "CartPole-v1", *args])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and says in result.output
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_model_whose_head_is_not_its_config_s_is_refused(tmp_path):
    """A file that says dueling over plain weights (or the reverse) is refused as
    corrupt, never loaded into a network of the other shape."""
    torch = pytest.importorskip("torch")
    from qlearn import ModelFileError
    from qlearn.agents.dqn import DQN
    from qlearn.io import load_safetensors, save_safetensors

    agent = DQN(hidden=(8,), learning_starts=50, select_every=0)
    agent.fit("CartPole-v1", steps=100, seed=0, progress=False)
    path = tmp_path / "plain.safetensors"
    agent.save(path)
    arrays, meta = load_safetensors(path, kind="dqn")
    meta["config"]["dueling"] = True
    forged = tmp_path / "forged.safetensors"
    save_safetensors(forged, arrays, meta)
    with pytest.raises(ModelFileError, match="corrupt qlearn DQN file"):
        DQN.load(forged)
    assert torch.is_tensor(DQN.load(path).online.weights[0])
