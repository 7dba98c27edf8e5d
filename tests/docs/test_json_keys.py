"""docs/reference/json.md lists each command's top-level `--json` keys: every command
there is run here (small settings, in process) and prints exactly those keys."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from cli_runner import run_cli

PAGE = Path(__file__).resolve().parents[2] / "docs" / "reference" / "json.md"
HEADING = re.compile(r"^## `(qlearn [^`]+)`\n(.*?)(?=^## |\Z)", re.M | re.S)
SECTIONS = dict(HEADING.findall(PAGE.read_text()))
SPEC = 'env = "taxi"\nalgo = "q"\nepisodes = 500\nseeds = 1\n[grid]\nalpha = [0.1]\n'
DQN = "--steps 300 --hidden 8 --learning-starts 100"

# Each section's command line (--json added), at sizes that take a moment; the folder
# holds taxi.npz and spec.toml.
COMMANDS = {
    "qlearn train": "train taxi --episodes 2000 --out taxi.npz",
    "qlearn dqn train": f"dqn train CartPole-v1 {DQN}",
    "qlearn dqn train --seeds": f"dqn train CartPole-v1 --seeds 0-1 {DQN}",
    "qlearn eval": "eval taxi.npz --episodes 5",
    "qlearn plan": "plan taxi",
    "qlearn route": "route L1 L9",
    "qlearn tictactoe train": "tictactoe train --episodes 2000 --out ttt",
    "qlearn tictactoe verify": "tictactoe verify --games 10 --perfect-games 5",
    "qlearn traffic": "traffic --queue-cap 4 --episodes 50",
    "qlearn corridor": "corridor --steps 300 --episodes 2",
    "qlearn news": "news --rounds 500 --sessions 500",
    "qlearn webconfig": "webconfig --chunks 2",
    "qlearn sweep": "sweep spec.toml --out sweep",
    "qlearn bench taxi": "bench taxi --episodes 200 --python-episodes 20 --repeats 1",
    "qlearn bench scale": "bench scale --sizes 500 --episodes 20 --repeats 1 --no-taxi",
    "qlearn bench planning": "bench planning --sizes 100 --frozen-lake 5",
    "qlearn bench traces": "bench traces --episodes 1 --repeats 1",
    "qlearn bench dyna": "bench dyna --episodes 1 --repeats 1",
    "qlearn book": "book 8.2 --runs 1",
    "qlearn export --json": "export taxi.npz",
}


def documented_keys(section: str) -> set[str]:
    """The keys a section lists: the `key`s of each bullet before its colon (`a`, `b`: ...)."""
    keys: set[str] = set()
    for line in re.findall(r"^- (.*)$", section, re.M):
        keys |= set(re.findall(r"`(\w+)`", line.split(":")[0]))
    return keys


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    here = tmp_path_factory.mktemp("json")
    (here / "spec.toml").write_text(SPEC)
    made = run_cli("train", "taxi", "--episodes", "2000", "--out", "taxi.npz", cwd=here)
    assert made.returncode == 0, made.stderr
    return here


def test_every_section_has_a_command_and_every_command_a_section():
    assert set(SECTIONS) == set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_command_prints_exactly_the_documented_keys(name, folder):
    if "planning" in name:
        pytest.importorskip("quantecon", reason="qlearn bench planning needs the bench extra")
    r = run_cli(*COMMANDS[name].split(), "--json", cwd=folder)
    assert r.returncode == 0, r.stderr
    printed, documented = set(json.loads(r.stdout)), documented_keys(SECTIONS[name])
    assert printed == documented, (name, printed ^ documented)
