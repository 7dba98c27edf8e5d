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


def test_unknown_location_lists_the_valid_ones():
    with pytest.raises(UserError, match="unknown location 'L10'; valid: L1, L2, .*L9"):
        optimal_route("L10", "L9")
    with pytest.raises(UserError, match="unknown location 'X'"):
        optimal_route("L1", "X")


def test_unreachable_end_is_an_error(tmp_path):
    layout = tmp_path / "split.csv"
    layout.write_text("A,B\nC,D\n")
    with pytest.raises(UserError, match="D cannot be reached from A"):
        optimal_route("A", "D", layout=layout)


def test_too_few_iterations_is_an_error_not_a_hang():
    with pytest.raises(UserError, match="loops .* train for more iterations"):
        optimal_route("L1", "L9", iterations=3)


def test_layout_files(tmp_path):
    corridors = tmp_path / "c.json"
    corridors.write_text(json.dumps({"corridors": [["A", "B"], ["B", "C"], ["A", "C"]]}))
    assert optimal_route("A", "C", layout=corridors).route == ["A", "C"]
    matrix = tmp_path / "m.csv"
    R = reward_matrix()
    matrix.write_text(",".join(LOCATIONS) + "\n" + "\n".join(",".join(map(str, map(int, r)))
                                                             for r in R))  # fmt: skip
    locs, R2 = load_layout(matrix)
    assert locs == LOCATIONS and np.array_equal(R, R2)
    rewards = tmp_path / "r.json"
    rewards.write_text(json.dumps({"locations": list(LOCATIONS), "rewards": R.tolist()}))
    assert optimal_route("L1", "L9", layout=rewards).route == ["L1", "L2", "L5", "L8", "L9"]
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(UserError, match="not valid JSON"):
        load_layout(bad)
    with pytest.raises(UserError, match="cannot read layout"):
        load_layout(tmp_path / "none.csv")
