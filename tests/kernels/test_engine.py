"""The episode engine (``kernels.engine``) with a learner written here, as a user
would plug one in: four units and two flags. Its loop's bookkeeping (lengths,
returns, penalties, endings, the step budget, the draws it makes) is checked on a
two-state chain whose every number is known, and a kernel over a closure of units
loads from numba's cache in a second process."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from numba import njit

from qlearn.kernels import engine
from qlearn.kernels.codes import NO_LIMIT, Ending
from qlearn.kernels.engine import Layout, LearnerUnits, flat_world, make_engine
from qlearn.kernels.jit import U, closure_key
from qlearn.kernels.model import NO_STEPS, episode_log, flat_mdp
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.seeding import streams

FIXED = ScheduleArgs(0, 0.5, 0.5, 0.0)


class CountParams(NamedTuple):
    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    penalty_threshold: float
    action: int  # the one action this learner always takes


class Counter(NamedTuple):
    """A learner that learns nothing: it takes one action and counts what it saw."""

    params: CountParams
    visits: Any  # (S*A,): steps from each (s, a)
    starts: Any  # (S,)
    seen: Any  # (4,): steps, episodes ended, the sum of t, the steps told "ended"


inline = njit(inline="always")  # (numba's own: a user's learner, not the package's)


@inline
def _prepare(L, A):
    L.seen[:] = 0


@inline
def _start(L, s):
    L.starts[s] += 1


@inline
def _act(L, A, s, epsilon, below, rng):
    return U(L.params.action), rng[0], rng[1]


@inline
def _step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):
    L.visits[s * A + a] += 1
    L.seen[0] += 1
    L.seen[2] += t
    L.seen[3] += ended
    return U(L.params.action), rng[0], rng[1]


COUNTER = LearnerUnits(_prepare, _start, _act, _step, picks_in_step=True)


def _chain(max_steps):
    """State 0: action 0 ends the episode with reward 1; action 1 stays with reward
    -1. One outcome each, every episode starts in 0."""
    prob = np.ones((2, 2, 1))
    next_state = np.array([[[1], [0]], [[1], [1]]], np.int64)
    reward = np.array([[[1.0], [-1.0]], [[0.0], [0.0]]])
    terminated = np.array([[[True], [False]], [[True], [True]]])
    return flat_mdp(prob, next_state, reward, terminated, np.ones((2, 2), bool),
                    np.array([1.0, 0.0]), max_steps)  # fmt: skip


def _run(kernel, model, action, episodes, budget=NO_LIMIT, params=None):
    rs = streams(0)
    env_st, agent_st = pcg_state(rs.env_rng), pcg_state(rs.agent_rng)
    before = env_st.copy(), agent_st.copy()
    log = episode_log(episodes)
    p = params or CountParams(FIXED, FIXED, -1.0, action)
    L = Counter(p, np.zeros(4, np.int64), np.zeros(2, np.int64), np.zeros(4, np.int64))
    steps, done = kernel((model, model, NO_LIMIT, NO_STEPS), L, 0, env_st, agent_st, log, budget)
    return steps, done, log, L, before, (env_st, agent_st), rs


def test_an_episode_cut_by_its_limit_is_logged_truncated_with_its_penalties():
    kernel = make_engine(flat_world(Layout()), COUNTER, True)
    steps, done, log, L, before, after, rs = _run(kernel, _chain(5), 1, 3)
    assert (steps, done) == (15, 3)
    assert log.lengths.tolist() == [5, 5, 5] and log.returns.tolist() == [-5.0, -5.0, -5.0]
    assert log.penalties.tolist() == [5, 5, 5]  # r = -1 <= the threshold -1, each step
    assert (log.endings == Ending.TRUNCATED).all()
    assert L.visits.tolist() == [0, 15, 0, 0] and L.starts.tolist() == [3, 0]
    assert L.seen.tolist() == [15, 0, 3 * (0 + 1 + 2 + 3 + 4), 3]  # t from 0; ended once each
    # the agent stream is the learner's (it drew nothing); the env's: one draw a reset
    # and a step, none computed, all skipped at the end
    assert np.array_equal(after[1], before[1])
    rs.env_rng.random(3 + 15)
    assert np.array_equal(after[0], pcg_state(rs.env_rng))


def test_a_terminal_step_ends_the_episode_with_its_reward():
    kernel = make_engine(flat_world(Layout()), COUNTER, True)
    steps, done, log, L, *_ = _run(kernel, _chain(0), 0, 4)
    assert (steps, done) == (4, 4)
    assert log.returns.tolist() == [1.0] * 4 and log.penalties.tolist() == [0] * 4
    assert (log.endings == Ending.TERMINATED).all()
    assert L.visits.tolist() == [4, 0, 0, 0]


def test_a_budgeted_learner_stops_mid_episode_and_logs_it_truncated():
    budgeted = COUNTER._replace(budgeted=True)
    kernel = make_engine(flat_world(Layout()), budgeted, True)
    steps, done, log, L, *_ = _run(kernel, _chain(5), 1, 10, budget=12)
    assert (steps, done) == (12, 3)
    assert log.lengths[:3].tolist() == [5, 5, 2] and L.seen[3] == 3


def test_a_kernel_refuses_what_it_was_not_compiled_for():
    fixed = make_engine(flat_world(Layout()), COUNTER, True)
    with pytest.raises(ValueError, match="no step budget"):
        _run(fixed, _chain(5), 1, 3, budget=7)
    moving = CountParams(ScheduleArgs(1, 0.5, 0.1, 10.0), FIXED, -1.0, 1)
    with pytest.raises(ValueError, match="fixed schedules"):
        _run(fixed, _chain(5), 1, 3, params=moving)
    # the kernel for moving schedules takes them, the same numbers (it learns nothing)
    assert _run(make_engine(flat_world(Layout()), COUNTER, False), _chain(5), 1, 3,
                params=moving)[:2] == (15, 3)  # fmt: skip


def test_a_closure_s_key_names_its_units_by_code_not_by_identity():
    a = make_engine(flat_world(Layout()), COUNTER, True)
    b = make_engine(flat_world(Layout(switch=True)), COUNTER, True)
    assert closure_key(a.py_func) != closure_key(b.py_func)
    other = LearnerUnits(_prepare, _start, _act, njit(inline="always")(_step.py_func), True)
    assert closure_key(make_engine(flat_world(Layout()), other, True).py_func) == closure_key(
        a.py_func
    )  # the same code, another dispatcher: one kernel


# A process that loads only the kernels package at the path it is given, calls one
# engine kernel (the TD learner's) and prints numba's cache hits and misses for it:
# its closure holds compiled units, which numba's own key (a pickle of the cells) named
# afresh in every process.
_CALL_ENGINE = """
import sys, types
package = types.ModuleType("qlearn")
package.__path__ = [sys.argv[1]]
sys.modules["qlearn"] = package
import numpy as np
from qlearn.kernels.codes import NO_LIMIT, Rule
from qlearn.kernels.engine import Layout
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.model import NO_STEPS, episode_log, flat_mdp
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.kernels.engine import flat_world, kernel_for
from qlearn.kernels.td import TDLearner, TDParams, td_learner
p = np.ones((2, 2, 1))
m = flat_mdp(p, np.ones((2, 2, 1), np.int64), p, p > 0, np.ones((2, 2), bool),
             np.array([1.0, 0.0]), None)
fixed = ScheduleArgs(0, 0.1, 0.1, 0.0)
params = TDParams(fixed, fixed, 0.9, -10.0)
kernel = kernel_for(flat_world(Layout(prefetch=True)), td_learner(Rule.EXPECTED_SARSA), params)
st = pcg_state(np.random.default_rng(0))
L = TDLearner(params, np.zeros((1, 4)), greedy_cache(2, 2), m.allowed)
kernel((m, m, NO_LIMIT, NO_STEPS), L, 0, st.copy(), st.copy(), episode_log(3), NO_LIMIT)
print(sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values()))
"""


def test_an_engine_kernel_compiled_in_one_tree_loads_in_another(tmp_path):
    """Two copies of the kernels package at two paths, one cache: the second loads what
    the first compiled (a unit's code is keyed without the path of its file)."""
    env = {**os.environ, "QLEARN_CACHE_DIR": str(tmp_path / "cache")}
    kernels = Path(engine.__file__).parent

    def hits_and_misses(tree):
        package = tree / "qlearn"
        if not package.exists():
            shutil.copytree(kernels, package / "kernels",
                            ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
        out = subprocess.run([sys.executable, "-c", _CALL_ENGINE, str(package)],
                             capture_output=True, text=True, env=env, check=True)  # fmt: skip
        return tuple(int(n) for n in out.stdout.split())

    assert hits_and_misses(tmp_path / "a") == (0, 1)
    assert hits_and_misses(tmp_path / "a") == (1, 0)  # the next process
    assert hits_and_misses(tmp_path / "b") == (1, 0)  # another tree
