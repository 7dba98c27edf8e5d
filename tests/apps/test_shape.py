"""Every application has one shape (ARCHITECTURE.md, "One shape per app"), checked on
its source: the same parts under the same names, envs registered through the one
registry helper and handing their model over as arrays, reports on the one scored
type, commands on the one report sequence, and the shared statistics used, not
written again."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

import qlearn.apps
from qlearn.scores import Scored

APPS = Path(qlearn.apps.__file__).parent
NAMES = sorted(p.name for p in APPS.iterdir() if (p / "__init__.py").is_file())
PARTS = {"model", "env", "baselines", "report", "cli", "plots"}
# What an app has beyond the parts, and why (the same list as ARCHITECTURE.md's).
EXTRAS = {
    "factory": {"layout"},  # the layout files a user's factory is read from
    "news": {"offline"},  # offline evaluation from logged readers
    "tictactoe": {  # a game against a person: the game tree, play, the shipped agents
        "game",
        "opponents",
        "moves",
        "play",
        "training",
        "verify",
        "pettingzoo_env",
    },
}


def _modules(app: str) -> set[str]:
    return {p.stem for p in (APPS / app).glob("*.py") if p.stem != "__init__"}


def _source(app: str, part: str) -> str:
    return (APPS / app / f"{part}.py").read_text()


def test_the_apps_are_the_seminar_s():
    assert NAMES == ["factory", "news", "slipgrid", "tictactoe", "traffic", "webconfig"]


@pytest.mark.parametrize("app", NAMES)
def test_every_app_has_the_parts_and_nothing_unlisted(app):
    modules = _modules(app)
    assert "model" in modules, f"{app} has no model.py (the problem)"
    assert modules <= PARTS | EXTRAS.get(app, set()), modules - PARTS - EXTRAS.get(app, set())
    if "report" in modules:
        assert "cli" in modules, f"{app} has a report and no command"


@pytest.mark.parametrize("app", NAMES)
def test_envs_register_through_the_registry_helper(app):
    init = (APPS / app / "__init__.py").read_text()
    for path in (APPS / app).glob("*.py"):
        assert "gym.register(" not in path.read_text(), f"{path}: use envs.registry.register"
    if "env" in _modules(app):
        assert "register(" in init and "from qlearn.envs.registry import register" in init


def _env_classes(app: str) -> list[ast.ClassDef]:
    if "env" not in _modules(app):
        return []
    tree = ast.parse(_source(app, "env"))
    return [
        n
        for n in tree.body
        if isinstance(n, ast.ClassDef) and any(ast.unparse(b) == "gym.Env" for b in n.bases)
    ]


@pytest.mark.parametrize("app", NAMES)
def test_an_env_hands_its_model_over_as_arrays_and_checks_render_mode_once(app):
    for cls in _env_classes(app):
        methods = {n.name: n for n in cls.body if isinstance(n, ast.FunctionDef)}
        init = ast.unparse(methods["__init__"])
        if "render_mode" in [a.arg for a in methods["__init__"].args.args]:
            assert "check_render_mode(" in init, f"{cls.name}: envs.toytext.check_render_mode"
        if "P" in methods:  # a toy-text table: derived from the model, never built apart
            assert "finite_mdp" in methods, f"{cls.name} shows P but hands over no arrays"
            assert "p_table(" in ast.unparse(methods["P"]), f"{cls.name}.P: envs.toytext.p_table"


@pytest.mark.parametrize("app", NAMES)
def test_reports_build_on_the_one_scored_type(app):
    for part in {"report", "offline", "baselines"} & _modules(app):
        module = __import__(f"qlearn.apps.{app}.{part}", fromlist=["_"])
        for name, obj in vars(module).items():
            if not inspect.isclass(obj) or obj.__module__ != module.__name__:
                continue
            fields = set(getattr(obj, "__dataclass_fields__", {}))
            if {"value", "low", "high"} & fields or name.endswith(("Score", "Estimate")):
                assert issubclass(obj, Scored), f"{app}.{part}.{name} is not a qlearn.Scored"


@pytest.mark.parametrize("app", NAMES)
def test_commands_with_a_report_run_the_one_sequence(app):
    if "report" in _modules(app):
        cli = _source(app, "cli")
        assert "run_report(" in cli, f"{app}/cli.py: console.run_report"
        assert "print_report_json(" not in cli and "writable_file(" not in cli


# The shared statistics, each written once in the core (qlearn.scores, qlearn.longrun).
WRITTEN_ONCE = {
    "np.searchsorted(": "scores.categorical",
    "categorical_sample(": "envs.toytext.sample_outcome",
    "1.96": "scores.Z95 / scores.mean_interval",
    "np.linalg.eig": "longrun.chain_distribution",
    "std(ddof=1)": "scores.mean_interval",
}


@pytest.mark.parametrize("app", NAMES)
def test_the_shared_statistics_are_not_written_again(app):
    for path in (APPS / app).glob("*.py"):
        text = path.read_text()
        for pattern, use in WRITTEN_ONCE.items():
            assert pattern not in text, f"{path.name} writes {pattern}: use {use}"
