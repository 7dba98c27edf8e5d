"""The terminal game attacked through a pseudo-terminal: garbage, a 100,000-character
line, control characters and bytes that are not UTF-8 at every question are
explained and asked again; end of input and Ctrl-C at every question say goodbye
with exit code 0."""

from __future__ import annotations

import os
import re
import sys

import pexpect
import pytest

from apps.tictactoe.test_play import AGAIN, CELL, COL, ROW, SIDE, expect, finish, play_out


def spawn(*args):
    """The game in a pseudo-terminal; what the terminal echoes back is read leniently,
    since the attack sends bytes that are not UTF-8."""
    child = pexpect.spawn(
        sys.executable,
        ["-m", "qlearn", "play", "tictactoe", *args],
        encoding="utf-8",
        codec_errors="replace",
        timeout=60,
        dimensions=(50, 120),
    )
    child.transcript = ""
    return child


GARBAGE = ["zzz", "x" * 100_000, "\x01\x02\x1b[A\x7f", b"\xff\xfe\xfa".decode("latin-1")]


def _to_question(question):
    """A game standing at ``question``, and the prompt's pattern."""
    if question == "side":
        child = spawn("--seed", "0")
        expect(child, [SIDE])
        return child, SIDE
    if question == "cell":
        child = spawn("--side", "x", "--cells", "--seed", "0")
        expect(child, [CELL])
        return child, CELL
    child = spawn("--side", "x", "--seed", "0")
    if question == "again":
        play_out(child, "X")
        expect(child, [AGAIN])
        return child, AGAIN
    expect(child, [ROW])
    if question == "col":
        child.sendline("1")
        expect(child, [COL])
        return child, COL
    return child, ROW


QUESTIONS = ["side", "row", "col", "cell", "again"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("question", QUESTIONS)
def test_garbage_at_a_question_is_explained_and_asked_again(question):
    child, prompt = _to_question(question)
    for answer in GARBAGE:
        if answer.startswith("\xff"):
            os.write(child.child_fd, b"\xff\xfe\xfa\n")  # raw bytes, not UTF-8
        else:
            child.sendline(answer)
        expect(child, [prompt])  # the same question, again
    assert "Traceback" not in child.transcript
    child.sendeof()
    expect(child, ["Goodbye."])
    assert finish(child) == 0


@pytest.mark.timeout(120)
@pytest.mark.parametrize("stop", ["eof", "ctrl-c"])
@pytest.mark.parametrize("question", QUESTIONS)
def test_leaving_at_any_question_says_goodbye(question, stop):
    child, _ = _to_question(question)
    child.sendeof() if stop == "eof" else child.sendintr()
    expect(child, ["Goodbye."])
    assert finish(child) == 0
    assert not re.search("Traceback|interrupted", child.transcript)
