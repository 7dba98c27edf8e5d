"""The learner registry (agents/registry.py): every learner declared once, and every
surface that offers learners reading it."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from cli_runner import run_cli
from qlearn.agents.registry import (
    FAMILIES,
    Learner,
    declare_learner,
    learner,
    learners,
    saved_class,
)
from qlearn.cli.train import ALGOS
from qlearn.errors import UserError
from qlearn.io import load_npz
from qlearn.sweep.spec import parse_spec
from qlearn.sweep.trials import run_tabular

NAMES = [x.name for x in learners()]
EPISODIC = [x for x in learners() if x.budget == "episodes"]


def test_every_learner_class_is_declared_once_under_its_own_name():
    assert NAMES == [
        "q", "sarsa", "expected-sarsa", "double-q",
        "n-step-sarsa", "tree-backup", "sarsa-lambda", "watkins-q-lambda",
        "dyna-q", "dyna-q-plus", "prioritized-sweeping",
        "linear-sarsa", "linear-q", "dqn",
    ]  # fmt: skip
    assert len(set(NAMES)) == len(NAMES)
    for x in EPISODIC:  # (the DQN's class loads torch: its name is checked in test_dqn)
        cls = x.load()
        assert cls.algorithm == x.name and cls.config_class is x.config_class


@pytest.mark.parametrize("name", NAMES)
def test_a_learner_s_options_and_settings_are_fields_of_its_config(name):
    x = learner(name)
    fields = {f.name for f in dataclasses.fields(x.config_class)}
    assert set(x.options) <= fields and set(x.settings()) <= fields
    assert set(x.options) <= set(x.settings())
    for other in learners():  # an option only another learner reads is not a setting
        if other.config == x.config:
            for option in set(other.options) - set(x.options):
                assert option not in x.settings(), (name, option)


def test_families_say_what_a_learner_can_do():
    assert {x.family for x in learners()} == set(FAMILIES)
    assert [x.name for x in learners("dqn")] == ["dqn"]
    assert learner("dqn").budget == "steps" and not learner("dqn").table
    assert learner("linear-q").file_kind == "linear" and learner("dyna-q").file_kind == "tabular"
    with pytest.raises(UserError, match="unknown learner 'banana'; valid: q, sarsa"):
        learner("banana")
    with pytest.raises(UserError, match="unknown family 'deep'"):
        learners("deep")
    with pytest.raises(UserError, match="unknown family 'gpt'"):
        Learner("x", "gpt", "a:b", "a:c")


def test_a_learner_declared_again_differently_is_refused():
    declare_learner("q", "one-step", "qlearn.agents.tabular:QLearning",
                    "qlearn.agents.config:TabularConfig")  # fmt: skip
    with pytest.raises(UserError, match="declared twice"):
        declare_learner("q", "dyna", "qlearn.agents.dyna:DynaQ", "qlearn.agents.dyna:DynaConfig")
    assert learner("q").family == "one-step"


def test_declaring_the_dqn_loads_no_torch():
    code = (
        "import sys, qlearn; from qlearn.agents.registry import learner; "
        "x = learner('dqn'); print(x.config_class.__name__, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["DQNConfig", "False"]


@pytest.mark.parametrize("x", EPISODIC, ids=lambda x: x.name)
def test_a_saved_file_names_its_learner_and_loads_as_its_class(x, tmp_path):
    env = "MountainCar-v0" if x.family == "linear" else "frozenlake"
    agent = x.load()()
    agent.fit(env, episodes=2, seed=0, progress=False)
    agent.save(tmp_path / "m.npz")
    _, meta = load_npz(tmp_path / "m.npz")
    assert meta["kind"] == x.file_kind and meta["algorithm"] == x.name
    assert saved_class(meta["algorithm"], meta["kind"]) is type(agent)
    assert saved_class(meta["algorithm"], "dqn") is None and saved_class(7, "tabular") is None


def test_qlearn_train_offers_every_learner_trained_for_episodes():
    assert list(ALGOS) == [x.name for x in EPISODIC]
    r = run_cli("train", "--help")
    for x in EPISODIC:
        assert x.name in r.stdout


@pytest.mark.parametrize("x", EPISODIC, ids=lambda x: x.name)
def test_a_sweep_takes_every_table_and_linear_learner(x):
    env = "MountainCar-v0" if x.family == "linear" else "frozenlake"
    spec = parse_spec({"env": env, "algo": x.name, "episodes": 3, "seeds": 2})
    rows = run_tabular(spec, spec.trials(), workers=1)
    agents = [x.load()() for _ in range(2)]
    for seed, (row, agent) in enumerate(zip(rows, agents, strict=True)):
        result = agent.fit(env, episodes=3, seed=seed, progress=False)  # a trial is its fit
        assert row["train_mean_return"] == float(np.mean(result.returns))
        assert (row["optimality_gap"] is None) == (x.family == "linear")


def test_sweep_and_train_refuse_an_option_another_learner_reads():
    with pytest.raises(UserError, match="kappa: not a setting of dyna-q"):
        parse_spec({"env": "dynamaze", "algo": "dyna-q", "episodes": 2, "fixed": {"kappa": 1.0}})
    r = run_cli("train", "dynamaze", "--algo", "dyna-q", "--kappa", "1", "--episodes", "2")
    assert r.returncode == 2 and "--kappa is for dyna-q-plus, not dyna-q" in r.stderr
    good = run_cli("train", "dynamaze", "--algo", "dyna-q-plus", "--kappa", "0.001",
                   "--episodes", "2", "--json")  # fmt: skip
    assert json.loads(good.stdout)["algo"] == "dyna-q-plus"
