"""`qlearn play tictactoe` driven through a real pseudo-terminal, as a person would."""

import re
import subprocess
import sys

import pexpect
import pytest

ROW, COL, CELL = "Input your action row: ", "Input your action col: ", r"Input your cell \(1-9\): "
AGAIN, SIDE = r"Play again\? \[y/n\]: ", r"\[x/o\]: "
BOARD_ROW = re.compile(r"^ ([0-2])   (.*)$", re.M)


def spawn(*args):
    child = pexpect.spawn(
        sys.executable,
        ["-m", "qlearn", "play", "tictactoe", *args],
        encoding="utf-8",
        timeout=60,
        dimensions=(50, 120),
    )
    child.transcript = ""
    return child


def expect(child, patterns):
    i = child.expect(patterns)
    child.transcript += child.before + (child.after if isinstance(child.after, str) else "")
    return i


def board_now(child):
    """The last board drawn: nine cells, ' ' where empty."""
    rows = BOARD_ROW.findall(child.transcript)[-3:]
    cells = []
    for _, line in rows:
        parts = (line + "   ").split("|")
        cells += [p.strip() or " " for p in parts[:3]]
    return cells


def pick(cells, me):
    """Win if possible, else block, else the first empty cell."""
    lines = [(0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6)]
    them = "O" if me == "X" else "X"
    for who in (me, them):
        for line in lines:
            marks = [cells[i] for i in line]
            if marks.count(who) == 2 and marks.count(" ") == 1:
                return line[marks.index(" ")]
    return cells.index(" ")


def play_out(child, me, *, cells_mode=False):
    """Answer move questions until the game ends; returns the announcement."""
    endings = ["You win!", "The agent wins.", "A draw."]
    while True:
        i = expect(child, [CELL if cells_mode else ROW, *map(re.escape, endings)])
        if i > 0:
            return endings[i - 1]
        cell = pick(board_now(child), me)
        if cells_mode:
            child.sendline(str(cell + 1))
        else:
            child.sendline(str(cell // 3))
            expect(child, [COL])
            child.sendline(str(cell % 3))


def finish(child):
    child.expect(pexpect.EOF)
    child.close()
    return child.exitstatus


def test_every_kind_of_bad_answer_then_a_full_game():
    child = spawn("--side", "x", "--seed", "0")
    expect(child, [ROW])
    for answer, message in [
        ("", "Please type a row"),
        ("abc", "'abc' is not a number"),
        ("-1", "There is no row -1"),
        ("12", "There is no row 12"),
    ]:
        child.sendline(answer)
        expect(child, [re.escape(message)])
        expect(child, [ROW])  # the same question again
    child.sendline("1")
    for answer, message in [
        ("3", "There is no column 3"),
        ("x", "'x' is not a number"),
        ("", "Please type a column"),
    ]:
        expect(child, [COL])
        child.sendline(answer)
        expect(child, [re.escape(message)])
    expect(child, [COL])
    child.sendline("1")  # the centre
    expect(child, [r"The agent plays row \d, col \d\."])
    expect(child, [ROW])
    assert board_now(child)[4] == "X"
    child.sendline("1")
    expect(child, [COL])
    child.sendline("1")  # taken
    expect(child, [re.escape("Row 1, col 1 is taken")])
    result = play_out(child, "X")
    assert result in ("The agent wins.", "A draw.")  # it never loses
    expect(child, [r"Score: you 0, agent \d, draws \d"])
    expect(child, [AGAIN])
    child.sendline("maybe")
    expect(child, [re.escape("type y or n")])
    expect(child, [AGAIN])
    child.sendline("n")
    expect(child, ["Goodbye."])
    assert finish(child) == 0


def test_cell_numbers_at_the_row_question():
    child = spawn("--side", "x", "--seed", "0")
    expect(child, [ROW])
    child.sendline("9")  # a cell 3-9 at the row question: bottom right
    expect(child, [r"The agent plays"])
    expect(child, [ROW])
    assert board_now(child)[8] == "X"
    child.sendeof()
    expect(child, ["Goodbye."])
    assert finish(child) == 0


@pytest.mark.parametrize("stop", ["eof", "intr"])
def test_end_of_input_and_ctrl_c_say_goodbye(stop):
    child = spawn("--side", "o", "--seed", "2")
    expect(child, [ROW])  # the agent (X) has already moved
    child.sendeof() if stop == "eof" else child.sendintr()
    expect(child, ["Goodbye."])
    assert finish(child) == 0


def test_side_question_cells_mode_q_values_and_a_second_game():
    child = spawn("--cells", "--show-q", "--seed", "1")
    expect(child, [SIDE])
    child.sendline("z")
    expect(child, [re.escape("'z' is not a side")])
    expect(child, [SIDE])
    child.sendline("o")
    expect(child, [re.escape("The agent's Q-values here")])
    expect(child, [r"The agent plays"])
    expect(child, [CELL])
    for answer, message in [
        ("0", "There is no cell 0"),
        ("10", "There is no cell 10"),
        ("five", "is not a number"),
    ]:
        child.sendline(answer)
        expect(child, [re.escape(message)])
        expect(child, [CELL])
    taken = board_now(child).index("X") + 1
    child.sendline(str(taken))
    expect(child, [re.escape("is taken")])
    result = play_out(child, "O", cells_mode=True)
    assert result != "You win!"
    expect(child, [AGAIN])
    child.sendline("y")
    expect(child, [SIDE])  # the question comes again for the next game
    child.sendline("x")
    expect(child, [CELL])
    child.sendeof()
    expect(child, ["Goodbye."])
    assert finish(child) == 0


def test_a_win_is_announced_and_scored(tmp_path):
    """Against an untrained agent (random moves) the person wins some games."""
    from qlearn.apps.tictactoe import TicTacToeTraining, train_tictactoe

    weak, _ = train_tictactoe("x", TicTacToeTraining(episodes=1, starts="empty"))
    path = tmp_path / "weak.npz"
    weak.save(path)
    child = spawn("--model", str(path), "--seed", "5")
    wins = 0
    for _ in range(40):
        if play_out(child, "O") == "You win!":
            wins += 1
            expect(child, [rf"Score: you {wins}, agent \d+, draws \d+"])
            break
        expect(child, [AGAIN])
        child.sendline("y")
    assert wins == 1
    expect(child, [AGAIN])
    child.sendline("n")
    assert finish(child) == 0


@pytest.mark.parametrize(
    "args,message",
    [
        (["tictactoe", "--side", "z"], "Invalid value for '--side'"),
        (["chess"], "No such command 'chess'"),
        (["tictactoe", "--model", "/nonexistent/m.npz"], "m.npz"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(args, message):
    cmd = [sys.executable, "-m", "qlearn", "play", *args]
    p = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert p.returncode == 2
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr


def test_a_one_side_model_gives_the_person_the_other_side():
    from qlearn.apps.tictactoe import SHIPPED

    cmd = [
        sys.executable,
        "-m",
        "qlearn",
        "play",
        "tictactoe",
        "--model",
        str(SHIPPED["x"]),
        "--side",
        "x",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert p.returncode == 2 and "plays only X" in p.stderr
