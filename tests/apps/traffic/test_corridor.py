"""The corridor: its rules (conservation, spillback, the timing rules), max pressure's
decision, determinism, and the DQN against max pressure."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from qlearn import UserError
from qlearn.apps.traffic.baselines import fixed_time_action, max_pressure_action
from qlearn.apps.traffic.env import TrafficCorridorEnv
from qlearn.apps.traffic.report import compare_corridor, score_corridor


def test_check_env_and_the_registered_id():
    check_env(TrafficCorridorEnv(3), skip_render_check=True)
    env = gym.make("qlearn/TrafficCorridor-v0")
    assert env.spec.max_episode_steps == 360 and env.action_space.n == 4


def test_vehicles_are_conserved_and_spill_back():
    env = TrafficCorridorEnv(2, queue_cap=5)
    env.reset(seed=0)
    for _ in range(300):
        before = env.q_ew.sum() + env.q_ns.sum()
        admitted, turned = env.admitted, env.turned_away
        q_last, q_cross = env.q_ew[-1], env.q_ns.copy()
        _, r, *_, info = env.step(max_pressure_action(env))
        entered = env.admitted - admitted
        left = before + entered - (env.q_ew.sum() + env.q_ns.sum())
        assert left >= 0 and env.turned_away - turned == info["turned_away"]
        assert r <= 0 and (env.q_ew <= 5).all() and (env.q_ns <= 5).all()
        assert left <= (q_last + q_cross.sum())  # only the last arterial and cross queues leave


def test_a_full_downstream_queue_blocks_the_arterial():
    env = TrafficCorridorEnv(2, queue_cap=5)
    env.reset(seed=0)
    env.q_ew[:] = [4, 5]  # the second approach is full
    env.elapsed[:] = 3
    env.phase[:] = [1, 0]  # first: east-west green; second: cross street green
    env.step(0)
    assert env.q_ew[0] >= 4  # nothing moved on: no room downstream


def test_the_timing_rules_override_and_max_pressure_decides_by_pressure():
    env = TrafficCorridorEnv(2)
    env.reset(seed=0)
    _, _, *_, info = env.step(3)  # switch both at 5 s: overridden
    assert info["overridden"] == 2 and (env.phase == 1).all()
    env.elapsed[:] = 3
    env.q_ew[:] = [1, 0]
    env.q_ns[:] = [6, 0]  # the first cross street outweighs its arterial approach
    assert max_pressure_action(env) == 1
    env.q_ew[:] = [9, 0]
    assert max_pressure_action(env) == 0
    with pytest.raises(UserError, match="is not in the action space"):
        env.step(7)
    with pytest.raises(UserError, match="2 to 6 intersections"):
        TrafficCorridorEnv(1)


def test_scores_are_seeded_and_max_pressure_beats_fixed_time():
    def mp(e, o, i):
        return max_pressure_action(e)

    a, b = score_corridor(mp, episodes=5), score_corridor(mp, episodes=5)
    assert a == b
    ft = score_corridor(lambda e, o, i: fixed_time_action(e), episodes=5)
    assert a.delay_per_vehicle < ft.delay_per_vehicle


def test_the_dqn_beats_max_pressure_on_unseen_episodes():
    """Measured: 16.7 s a vehicle (16.3-17.1) against max pressure's 21.2 (20.3-22.1)
    and fixed time's 24.0, after 20,000 steps (50,000, the command's default: 15.4)."""
    r = compare_corridor(2, steps=20_000, seed=0).scores
    assert r["dqn"].high < r["max_pressure"].low
    assert np.isfinite(r["dqn"].delay_per_vehicle)


def test_cli_json_and_bad_input():
    import json

    from cli_runner import run_cli

    def run(*args):
        return run_cli("corridor", *args)

    r = run("--steps", "1000", "--episodes", "2", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert {"dqn", "max_pressure", "fixed_time"} <= set(data)
    assert data["max_pressure"]["low"] <= data["max_pressure"]["delay_per_vehicle"]
    bad = run("--intersections", "9")
    assert bad.returncode == 2 and "2<=x<=6" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
