"""The documentation site: `mkdocs build --strict` (a warning fails it), every public
name of qlearn and of each application in the reference, the CLI reference from
click's help, search that finds "certificate", and every code block of the pages run
as written: Python blocks each in a namespace of its own, bash blocks paragraph by
paragraph in a fresh folder, TOML sweep specs parsed."""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

import qlearn
from blocks import bash_paragraphs, fenced, python_blocks
from qlearn.application import applications
from qlearn.sweep.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
PAGES = sorted((ROOT / "docs").rglob("*.md"))
APPS = tuple(app.name for app in applications())


def _blocks(split):
    return [(page, i, code) for page in PAGES for i, code in enumerate(split(page.read_text()))]


def _params(blocks):
    return [pytest.param(code, id=f"{page.relative_to(ROOT)}[{i}]") for page, i, code in blocks]


PYTHON = _blocks(python_blocks)
RAY = [b for b in PYTHON if 'backend="ray"' in b[2]]  # on the session's Ray cluster
BASH = _blocks(bash_paragraphs)
TOML = _blocks(lambda text: fenced(text, "toml"))

# Names documented from their own modules (loaded lazily, or shadowed by a module).
ELSEWHERE = {
    "qlearn.DQN": "qlearn.agents.dqn.agent.DQN",
    "qlearn.DQNConfig": "qlearn.agents.dqn.config.DQNConfig",
    "qlearn.evaluate": "qlearn.evaluate.evaluate",
} | {  # an app's names documented from their modules, as it declares them
    f"{app.package}.{name.rsplit('.', 1)[1]}": f"{app.package}.{name}"
    for app in applications()
    for name in app.documented_apart
}


def _ids(site, page):
    return set(re.findall(r'id="(qlearn\.[\w.]+)"', (site / page / "index.html").read_text()))


def test_the_site_builds_strictly_with_every_page(docs_site):
    built = {p.relative_to(ROOT / "docs").with_suffix("") for p in PAGES}
    for page in built:
        where = docs_site / ("index.html" if page.name == "index" else page / "index.html")
        assert where.is_file(), page
    assert len(list((ROOT / "docs" / "tutorials").glob("*.md"))) == 10


def test_the_reference_holds_every_public_name_of_qlearn(docs_site):
    ids = _ids(docs_site, "reference/api")
    names = [f"qlearn.{n}" for n in qlearn.__all__ if not n.startswith("__")]
    missing = [n for n in names if ELSEWHERE.get(n, n) not in ids]
    assert not missing, missing


HOOKS = ("setup_live", "setup_tables", "step_learner", "learn_model", "reserve_model",
         "load_more", "arrays_to_save", "from_file", "meta_to_save", "provenance")  # fmt: skip
SAVED_HOOKS = ("provenance", "meta_to_save")  # SavedAgent's own, not overridden by tables


def test_the_reference_opens_with_what_a_user_calls(docs_site):
    """The agents and their verbs first; the hooks a learner family overrides only on
    the page for extenders."""
    ids = re.findall(r'id="(qlearn\.[\w.]+)"', (docs_site / "reference/api/index.html").read_text())
    assert ids[:5] == ["qlearn.QLearning", "qlearn.Sarsa", "qlearn.ExpectedSarsa",
                       "qlearn.DoubleQLearning", "qlearn.TabularAgent"]  # fmt: skip
    verbs = ("fit", "evaluate", "save", "load")  # save and load: SavedAgent's, inherited
    assert {f"qlearn.TabularAgent.{v}" for v in verbs} <= set(ids)
    assert {"qlearn.LinearAgent.save", "qlearn.LinearAgent.load"} <= set(ids)
    assert not [i for i in ids if i.rsplit(".", 1)[-1] in HOOKS]
    extending = _ids(docs_site, "reference/extending")
    table = [h for h in HOOKS if h != "reserve_model" and h not in SAVED_HOOKS]
    assert {f"qlearn.TabularAgent.{h}" for h in table} <= extending
    assert {f"qlearn.agents.base.SavedAgent.{h}" for h in SAVED_HOOKS} <= extending
    assert "qlearn.DynaAgent.reserve_model" in extending  # (a Dyna agent's alone)


def test_every_example_of_the_site_renders_as_code(docs_site):
    """A docstring's example is a code block on every page, never a paragraph of
    ``>>>`` lines (the numpydoc parser reads only an Examples section as code)."""
    as_text = [
        (page.relative_to(docs_site), p[:80])
        for page in docs_site.rglob("*.html")
        for p in re.findall(r"<p>(.*?)</p>", page.read_text(), re.S)
        if "&gt;&gt;&gt;" in p
    ]
    assert not as_text, as_text


@pytest.mark.parametrize("app", APPS)
def test_the_reference_holds_every_public_name_of_each_app(docs_site, app):
    ids = _ids(docs_site, "reference/apps")
    package = importlib.import_module(f"qlearn.apps.{app}")
    names = [f"qlearn.apps.{app}.{n}" for n in package.__all__]
    missing = [n for n in names if ELSEWHERE.get(n, n) not in ids]
    assert not missing, missing


def test_the_cli_reference_holds_every_command_and_option(docs_site):
    from qlearn.cli import main

    html = (docs_site / "reference" / "cli" / "index.html").read_text()

    def walk(group, path):
        for name, command in group.commands.items():
            yield f"{path} {name}", command
            if hasattr(command, "commands"):
                yield from walk(command, f"{path} {name}")

    commands = list(walk(main, "qlearn"))
    assert len(commands) >= 25
    for path, command in commands:
        assert f"{path}" in html, path
        for param in command.params:
            for opt in getattr(param, "opts", []):
                if opt.startswith("--"):
                    assert opt in html, (path, opt)


def test_search_finds_the_certificate(docs_site):
    index = json.loads((docs_site / "search" / "search_index.json").read_text())
    hits = [
        doc["location"]
        for doc in index["docs"]
        if "certificate" in (doc["title"] + doc["text"]).lower()
    ]
    assert any(h.startswith("getting-started/") for h in hits), hits
    assert any(h.startswith("tutorials/taxi/") for h in hits), hits


def test_the_gallery_page_shows_every_picture():
    page = (ROOT / "docs" / "gallery.md").read_text()
    shown = set(re.findall(r"\(gallery/([\w.]+\.png)\)", page))
    assert shown == {p.name for p in (ROOT / "docs" / "gallery").glob("*.png")}


@pytest.mark.parametrize("code", _params([b for b in PYTHON if b not in RAY]))
def test_a_python_block_of_the_pages_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs block", "exec"), {})


@pytest.mark.parametrize("code", _params(RAY))
def test_a_ray_block_of_the_pages_runs(code, ray_cluster, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs block", "exec"), {})


@pytest.mark.parametrize("paragraph", _params(BASH))
def test_a_bash_block_of_the_pages_runs(paragraph, tmp_path):
    from blocks import run_paragraph

    run_paragraph(paragraph, tmp_path)


BASE_SPEC = 'env = "taxi"\nalgo = "q"\nepisodes = 1000\nseeds = 2\n'


@pytest.mark.parametrize("code", _params(TOML))
def test_a_sweep_spec_of_the_pages_parses(code, tmp_path):
    text = code if re.search(r"^env = ", code, re.M) else BASE_SPEC + code
    (tmp_path / "spec.toml").write_text(text)
    assert load_spec(tmp_path / "spec.toml").trials()
