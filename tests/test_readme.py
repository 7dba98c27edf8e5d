"""README.md is the repository's front page: it starts with the Quickstart's two
commands, every code block it keeps runs as written (each Python block in a namespace
of its own; each paragraph of a bash block in a fresh folder, the Quickstart's make
excepted), and each of its links to the documentation names a file that exists."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from blocks import FENCE, bash_paragraphs, commands, python_blocks, run_paragraph

ROOT = Path(__file__).resolve().parents[1]
TEXT = (ROOT / "README.md").read_text()
PYTHON = python_blocks(TEXT)
BASH = bash_paragraphs(TEXT)


def test_the_readme_starts_with_the_two_commands():
    lang, first = FENCE.findall(TEXT)[0]
    assert TEXT.index("## Quickstart") < TEXT.index("```")
    assert lang == "bash" and [c.split("#")[0].strip() for c in commands(first)] == [
        "make demo",
        "make test",
    ]


def test_the_readme_keeps_an_example_and_a_picture():
    assert PYTHON and BASH
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", TEXT)
    assert pictures and all((ROOT / p).is_file() for p in pictures)


def test_every_link_of_the_readme_is_to_a_file_that_exists():
    links = [x for x in re.findall(r"\]\(([^)#]+)", TEXT) if "://" not in x]
    assert len(links) >= 25  # each part of the site
    missing = [x for x in links if not (ROOT / x).exists()]
    assert not missing, missing


@pytest.mark.parametrize("index", range(len(PYTHON)))
def test_python_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(PYTHON[index], f"README.md python block {index}", "exec"), {})


@pytest.mark.parametrize("index", range(len(BASH)))
def test_bash_block_runs(index, tmp_path):
    run_paragraph(BASH[index], tmp_path)
