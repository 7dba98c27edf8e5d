"""The partly random robot's grid."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qlearn
from qlearn import UserError, value_iteration
from qlearn.apps.slipgrid import SlipGridEnv


def test_check_env_passes():
    check_env(SlipGridEnv(), skip_render_check=True)
    check_env(gym.make("qlearn/SlipGrid-v0").unwrapped, skip_render_check=True)


def test_slip_probabilities():
    env = SlipGridEnv(success_prob=0.8)
    s = env.reset(seed=0)[0]  # bottom-left corner
    outcomes = env.P[s][3]  # up: 0.8 up, 0.1 left (wall: stay), 0.1 right
    assert [p for p, *_ in outcomes] == pytest.approx([0.8, 0.1, 0.1])
    assert [n for _, n, *_ in outcomes] == [s - 4, s, s + 1]
    for a in range(4):
        assert sum(p for p, *_ in env.P[s][a]) == pytest.approx(1.0)


def test_same_seed_same_rollout():
    def rollout(seed):
        env = SlipGridEnv()
        env.reset(seed=seed)
        return [env.step(t % 4)[:3] for t in range(30)]

    assert rollout(4) == rollout(4)
    assert rollout(4) != rollout(5)


def test_value_iteration_goes_around_the_pit():
    mdp = qlearn.from_gymnasium(SlipGridEnv(success_prob=1.0))
    plan = value_iteration(mdp, 1.0)
    start = int(np.argmax(mdp.initial))
    # Deterministic: 5 moves to the goal: 4 steps of -0.04 then +1.
    assert plan.V[start] == pytest.approx(1.0 - 4 * 0.04)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"layout": ("S.X",)}, "unknown cells"),
        ({"layout": ("S..", "G")}, "equally long rows"),
        ({"layout": ("..G",)}, "exactly one start cell"),
        ({"success_prob": 1.5}, "success_prob"),
        ({"render_mode": "rgb_array"}, "render_mode"),
    ],
)
def test_bad_settings_are_refused(kwargs, message):
    with pytest.raises(UserError, match=message):
        SlipGridEnv(**kwargs)


def test_ansi_render():
    env = SlipGridEnv(render_mode="ansi")
    env.reset(seed=0)
    assert env.render().splitlines()[-1] == "R..."
