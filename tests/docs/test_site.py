"""The documentation site: `mkdocs build --strict` (a warning fails it), every public
name of qlearn in the reference, search that finds "certificate", and every Python
block of the pages run as written."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import qlearn

ROOT = Path(__file__).resolve().parents[2]
PAGES = sorted((ROOT / "docs").rglob("*.md"))
BLOCKS = [
    pytest.param(code, id=f"{page.relative_to(ROOT)}[{i}]")
    for page in PAGES
    for i, code in enumerate(re.findall(r"^```python\n(.*?)^```", page.read_text(), re.M | re.S))
]


# Names documented from their own modules (loaded lazily, or shadowed by a module).
ELSEWHERE = {
    "DQN": "qlearn.agents.dqn.agent.DQN",
    "DQNConfig": "qlearn.agents.dqn.config.DQNConfig",
    "evaluate": "qlearn.evaluate.evaluate",
}


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install '.[docs]'")
    pytest.importorskip("material", reason="the docs extra (mkdocs-material) is not installed")
    pytest.importorskip("mkdocstrings", reason="the docs extra (mkdocstrings) is not installed")
    out = tmp_path_factory.mktemp("site")
    built = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert built.returncode == 0, built.stderr[-3000:]
    assert "WARNING" not in built.stderr, built.stderr[-3000:]
    return out


def test_the_site_builds_strictly_with_every_page(site):
    for page in ("index.html", "getting-started/index.html", "ray/index.html",
                 "reference/api/index.html", "gallery/index.html"):  # fmt: skip
        assert (site / page).is_file(), page


def test_the_reference_holds_every_public_name(site):
    html = (site / "reference" / "api" / "index.html").read_text()
    ids = set(re.findall(r'id="(qlearn\.[\w.]+)"', html))
    home = {**{n: f"qlearn.{n}" for n in qlearn.__all__}, **ELSEWHERE}
    missing = [n for n in qlearn.__all__ if not n.startswith("__") and home[n] not in ids]
    assert not missing, missing


def test_search_finds_the_certificate(site):
    index = json.loads((site / "search" / "search_index.json").read_text())
    hits = [doc["location"] for doc in index["docs"] if "certificate" in doc["text"].lower()]
    assert any(h.startswith("getting-started/") for h in hits), hits


def test_the_gallery_page_shows_every_picture():
    page = (ROOT / "docs" / "gallery.md").read_text()
    shown = set(re.findall(r"\(gallery/([\w.]+\.png)\)", page))
    assert shown == {p.name for p in (ROOT / "docs" / "gallery").glob("*.png")}


@pytest.mark.parametrize("code", BLOCKS)
def test_a_python_block_of_the_pages_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs block", "exec"), {})
