"""Every application has one shape (ARCHITECTURE.md, "One shape per app"), checked on
its source: the same parts under the same names, envs registered through the one
registry helper and handing their model over as arrays, reports on the one scored
type, commands on the one report sequence, and the shared statistics used, not
written again."""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import click
import pytest

import qlearn.application
import qlearn.apps
from qlearn.application import application, applications
from qlearn.cli import main
from qlearn.scores import Scored

APPS = Path(qlearn.apps.__file__).parent
NAMES = sorted(p.name for p in APPS.iterdir() if (p / "__init__.py").is_file())
PARTS = set(qlearn.application.PARTS)


def _modules(app: str) -> set[str]:
    return {p.stem for p in (APPS / app).glob("*.py") if p.stem != "__init__"}


def _source(app: str, part: str) -> str:
    return (APPS / app / f"{part}.py").read_text()


def test_the_apps_are_the_seminar_s_and_each_declares_itself():
    assert NAMES == ["factory", "news", "slipgrid", "tictactoe", "traffic", "webconfig"]
    assert [a.name for a in applications()] == NAMES  # every package, and only those


@pytest.mark.parametrize("app", NAMES)
def test_every_app_has_the_parts_and_exactly_its_declared_extras(app):
    modules, declared = _modules(app), set(application(app).extras)
    assert "model" in modules, f"{app} has no model.py (the problem)"
    assert modules - PARTS == declared, f"{app}: modules {modules - PARTS}, declared {declared}"
    if "report" in modules:
        assert "cli" in modules, f"{app} has a report and no command"


@pytest.mark.parametrize("app", NAMES)
def test_an_app_declares_the_commands_its_cli_defines_and_qlearn_has_each(app):
    declared = application(app).load_commands()
    top = set()
    if "cli" in _modules(app):
        module = importlib.import_module(f"qlearn.apps.{app}.cli")
        commands = [o for o in vars(module).values() if isinstance(o, click.Command)]
        nested = {
            id(c) for g in commands if isinstance(g, click.Group) for c in g.commands.values()
        }
        top = {c.name for c in commands if id(c) not in nested}
    assert {c.name for c in declared} == top, f"{app}: declared {declared}, its cli.py {top}"
    for command in declared:
        assert main.commands[command.name] is command


def test_architecture_md_lists_each_app_with_its_extras():
    text = (Path(__file__).resolve().parents[2] / "ARCHITECTURE.md").read_text()
    rows = {line.split("|")[1].strip(): line for line in text.splitlines() if line.startswith("| ")}
    for app in applications():
        row = rows.get(f"{app.name}/")
        assert row is not None, f"ARCHITECTURE.md's table of apps has no row for {app.name}/"
        for extra in app.extras:
            assert f"{extra}.py" in row, f"ARCHITECTURE.md: {app.name}/ does not name {extra}.py"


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
    return [n for n in ast.parse(_source(app, "env")).body if isinstance(n, ast.ClassDef)]


@pytest.mark.parametrize("app", NAMES)
def test_an_env_with_a_model_is_a_model_env_and_writes_no_p_nor_reset(app):
    for cls in _env_classes(app):
        bases = {ast.unparse(b) for b in cls.bases}
        methods = {n.name: n for n in cls.body if isinstance(n, ast.FunctionDef)}
        if "ModelEnv" in bases:  # reset, step, P and finite_mdp() are the base's
            assert not {"P", "finite_mdp", "render"} & set(methods), cls.name
            reset = methods.get("reset")
            if reset is not None:
                assert "super().reset(" in ast.unparse(reset), f"{cls.name}.reset"
            step = methods.get("step")
            if step is not None:
                assert "super().step(" in ast.unparse(step), f"{cls.name}.step"
        elif "gym.Env" in bases:  # no model: nothing to hand over, render_mode checked once
            assert not {"P", "finite_mdp"} & set(methods), f"{cls.name}: a model? ModelEnv"
            init = methods["__init__"]
            if "render_mode" in [a.arg for a in init.args.args]:
                assert "check_render_mode(" in ast.unparse(init), cls.name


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
