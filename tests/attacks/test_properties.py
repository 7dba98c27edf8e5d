"""Property tests: any input to FiniteMDP.from_arrays and to the layout readers gives a
valid object or a UserError, nothing else."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from qlearn import FiniteMDP, UserError
from qlearn.apps.factory import load_layout

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
SETTINGS = settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@st.composite
def problems(draw):
    S, A = draw(st.integers(1, 4)), draw(st.integers(1, 3))
    P = draw(
        hnp.arrays(
            np.float64,
            (S, A, S),
            elements=st.one_of(st.sampled_from([0.0, 0.5, 1.0, 0.25]), FLOATS),
        )
    )
    R = draw(
        hnp.arrays(np.float64, draw(st.sampled_from([(S, A), (S, A, S), (S,)])), elements=FLOATS)
    )
    kwargs = {}
    if draw(st.booleans()):
        kwargs["terminal"] = draw(
            st.one_of(
                st.lists(st.integers(-2, S + 2), max_size=3),
                st.lists(st.floats(-1, S), max_size=2),
                hnp.arrays(bool, (S,)),
            )
        )
    if draw(st.booleans()):
        kwargs["allowed"] = draw(hnp.arrays(bool, draw(st.sampled_from([(S, A), (A, S)]))))
    if draw(st.booleans()):
        kwargs["initial"] = draw(hnp.arrays(np.float64, (S,), elements=FLOATS))
    if draw(st.booleans()):
        kwargs["max_steps"] = draw(st.one_of(st.integers(-2, 5), st.floats(0, 3)))
    return P, R, kwargs


@SETTINGS
@given(problem=problems())
def test_from_arrays_gives_an_mdp_or_a_user_error(problem):
    P, R, kwargs = problem
    try:
        mdp = FiniteMDP.from_arrays(P, R, **kwargs)
    except UserError:
        return
    assert np.isfinite(mdp.reward).all() or not mdp.allowed.all()
    assert np.allclose(mdp.prob.sum(axis=2)[mdp.allowed], 1.0)
    assert ((mdp.next_state >= 0) & (mdp.next_state < mdp.n_states)).all()


NAMES = st.text(min_size=0, max_size=4)
JSON_LAYOUTS = st.one_of(
    st.dictionaries(
        st.sampled_from(["corridors", "rewards", "locations"]),
        st.recursive(
            st.one_of(st.none(), st.integers(-2, 3), st.floats(allow_nan=True), NAMES),
            lambda inner: st.lists(inner, max_size=4),
            max_leaves=20,
        ),
    ),
    st.lists(NAMES, max_size=3),
    st.integers(),
)


@SETTINGS
@given(layout=JSON_LAYOUTS)
def test_a_json_layout_reads_or_is_a_user_error(layout, tmp_path):
    path = tmp_path / "layout.json"
    path.write_text(json.dumps(layout))
    try:
        names, R = load_layout(path)
    except UserError:
        return
    assert R.shape == (len(names), len(names)) and np.isfinite(R).all() and (R >= 0).all()


@SETTINGS
@given(text=st.text(alphabet=st.sampled_from(list('AB01,.\n -x\ufeff"')), max_size=60))
def test_a_csv_layout_reads_or_is_a_user_error(text, tmp_path):
    path = tmp_path / "layout.csv"
    path.write_text(text, encoding="utf-8")
    try:
        names, R = load_layout(path)
    except UserError:
        return
    assert R.shape == (len(names), len(names)) and np.isfinite(R).all()
    assert not any(n.startswith("\ufeff") for n in names)


@pytest.mark.parametrize(
    "text,names",
    [("A,B\n0,1\n1,0\n", ("A", "B")), ("\ufeffA,B\nB,C\n", ("A", "B", "C"))],
)
def test_a_two_location_matrix_is_a_matrix_and_a_bom_is_not_a_name(text, names, tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(text, encoding="utf-8")
    assert load_layout(path)[0] == names
