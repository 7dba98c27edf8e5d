"""The code blocks of a Markdown page, as the tests run them: each Python block in a
namespace of its own; each paragraph of a bash block (commands between blank lines)
in a fresh folder, its commands in order (comment lines and `make` skipped)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.M | re.S)


def fenced(text: str, lang: str) -> list[str]:
    """The page's ```LANG blocks, in order."""
    return [code for found, code in FENCE.findall(text) if found == lang]


def python_blocks(text: str) -> list[str]:
    """The page's ```python blocks, in order."""
    return fenced(text, "python")


def bash_paragraphs(text: str) -> list[str]:
    """The page's ```bash blocks cut at blank lines; the Quickstart's make left out."""
    return [
        paragraph
        for code in fenced(text, "bash")
        if "make demo" not in code
        for paragraph in re.split(r"\n\s*\n", code)
        if paragraph.strip()
    ]


def commands(paragraph: str) -> list[str]:
    """A paragraph's command lines (comments and blank lines left out)."""
    return [c for c in paragraph.splitlines() if c.strip() and not c.lstrip().startswith("#")]


def run_paragraph(paragraph: str, cwd: Path) -> None:
    """Each command of the paragraph in turn, in ``cwd``, with this Python's qlearn
    first on PATH; fails on the first command that exits non-zero."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for line in commands(paragraph):
        r = subprocess.run(
            ["bash", "-c", line],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
            stdin=subprocess.DEVNULL,
            timeout=600,
        )
        assert r.returncode == 0, f"{line}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
