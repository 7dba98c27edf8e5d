"""The factory robot: the seminar's route, the Bellman fixed point, layouts and refusals."""

import json

import numpy as np
import pytest

from qlearn import UserError
from qlearn.apps.factory import LOCATIONS, factory_mdp, load_layout, optimal_route, reward_matrix
from qlearn.planning import value_iteration

GAMMA = 0.75


def fixed_point():
    """Q*(L9, L9) = 999 / (1 - gamma) = 3996; each corridor step: 1 + gamma * V(next)."""
    return value_iteration(factory_mdp("L9"), GAMMA, tol=1e-14).Q


def test_route_and_fixed_point():
    result = optimal_route("L1", "L9")
    assert result.route == ["L1", "L2", "L5", "L8", "L9"]
    Q = fixed_point()
    assert Q[8, 8] == pytest.approx(999 / (1 - GAMMA))
    assert Q[7, 8] == pytest.approx(1 + GAMMA * 3996)
    i = {n: k for k, n in enumerate(LOCATIONS)}
    for a, b in zip(result.route, result.route[1:] + ["L9"], strict=True):
        assert result.q[i[a], i[b]] == pytest.approx(Q[i[a], i[b]], rel=0.01)


def test_matrix_has_the_corridor_the_printed_matrix_lacks():
    R = reward_matrix()
    assert R[1, 4] == 1 and R[4, 1] == 1
    assert (R == R.T).all() and R.sum() == 16


def test_other_routes():
    assert optimal_route("L9", "L1").route == ["L9", "L8", "L5", "L2", "L1"]
    assert optimal_route("L4", "L6").route == ["L4", "L7", "L8", "L5", "L2", "L3", "L6"]


@pytest.mark.parametrize(
    "start,end,message",
    [
        ("L10", "L9", "unknown location 'L10'; valid: L1, L2, .*L9"),
        ("L1", "X", "unknown location 'X'"),
    ],
)
def test_unknown_location_lists_the_valid_ones(start, end, message):
    with pytest.raises(UserError, match=message):
        optimal_route(start, end)


def test_unreachable_end_is_an_error(tmp_path):
    layout = tmp_path / "split.csv"
    layout.write_text("A,B\nC,D\n")
    with pytest.raises(UserError, match="D cannot be reached from A"):
        optimal_route("A", "D", layout=layout)


def test_too_few_iterations_is_an_error_not_a_hang():
    with pytest.raises(UserError, match="loops .* train for more iterations"):
        optimal_route("L1", "L9", iterations=3)


def _matrix_csv():
    rows = [",".join(str(int(v)) for v in r) for r in reward_matrix()]
    return ",".join(LOCATIONS) + "\n" + "\n".join(rows)


@pytest.mark.parametrize(
    "name,text,start,end,route",
    [
        (
            "c.json",
            json.dumps({"corridors": [["A", "B"], ["B", "C"], ["A", "C"]]}),
            "A",
            "C",
            ["A", "C"],
        ),
        (
            "r.json",
            json.dumps({"locations": list(LOCATIONS), "rewards": reward_matrix().tolist()}),
            "L1",
            "L9",
            ["L1", "L2", "L5", "L8", "L9"],
        ),
        ("m.csv", _matrix_csv(), "L1", "L9", ["L1", "L2", "L5", "L8", "L9"]),
        ("c.csv", "A,B\nB,C\nC,D\nB,D\n", "A", "D", ["A", "B", "D"]),
    ],
)
def test_layout_files(tmp_path, name, text, start, end, route):
    path = tmp_path / name
    path.write_text(text)
    assert optimal_route(start, end, layout=path).route == route


def test_a_matrix_file_reads_back_the_matrix(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(_matrix_csv())
    locs, R = load_layout(path)
    assert locs == LOCATIONS and np.array_equal(R, reward_matrix())


@pytest.mark.parametrize(
    "name,text,message",
    [("bad.json", "{", "not valid JSON"), ("none.csv", None, "cannot read layout")],
)
def test_bad_layout_files(tmp_path, name, text, message):
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(UserError, match=message):
        load_layout(path)
