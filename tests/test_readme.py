"""Every code block of README.md runs as written: each Python block in a namespace of
its own, and every command of the bash blocks (the Quickstart's make excepted): each
paragraph (commands between blank lines) in a fresh folder, its commands in order."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README.read_text(), flags=re.M | re.S)
PYTHON = [code for lang, code in BLOCKS if lang == "python"]
BASH = [
    paragraph
    for lang, code in BLOCKS
    if lang == "bash" and "make demo" not in code
    for paragraph in re.split(r"\n\s*\n", code)
    if paragraph.strip()
]


def test_the_readme_has_examples():
    assert len(PYTHON) >= 4 and len(BASH) >= 7
    commands = [line for p in BASH for line in p.splitlines() if line.startswith("qlearn ")]
    assert len(commands) >= 20


@pytest.mark.parametrize("index", range(len(PYTHON)))
def test_python_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(PYTHON[index], f"README.md python block {index}", "exec"), {})


@pytest.mark.parametrize("index", range(len(BASH)))
def test_bash_block_runs(index, tmp_path):
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for line in BASH[index].splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        r = subprocess.run(
            ["bash", "-c", line],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            stdin=subprocess.DEVNULL,
            timeout=600,
        )
        assert r.returncode == 0, f"{line}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
