"""Gymnasium's classic-control dynamics as kernels, written from its equations, so a
learner over continuous states (tile coding, linear Q) runs an episode without
leaving compiled code: Mountain Car (Sutton and Barto, Example 10.1; Gymnasium's
``MountainCar-v0``) and CartPole (``CartPole-v1``). Each matches Gymnasium's env
step for step, bit for bit (tests/kernels/test_classic.py): the same float64 state,
the same operations in the same order, the same draws at reset from the env's
stream, observations rounded to float32 as the env returns them. (CartPole's
np.cos and np.sin of a float64 are the C library's here, as numba's math.cos and
math.sin are; a NumPy built with its own vectorized float64 sine would differ in
the last bit, and the test would say so.)

The time limits are Gymnasium's TimeLimit wrappers' (``truncated`` at the step the
limit is reached, even where the episode also terminates there). ``classic_world``
makes each a world of the episode engine (``kernels.engine``).
"""

from __future__ import annotations

import functools
import math
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from qlearn.kernels.codes import NO_LIMIT
from qlearn.kernels.engine import WorldUnits
from qlearn.kernels.jit import U, inline, jit
from qlearn.kernels.pcg import advance, as_double

# Gymnasium's MountainCarEnv constants (goal_velocity 0)
CAR_FORCE, CAR_GRAVITY, CAR_MAX_SPEED = 0.001, 0.0025, 0.07
CAR_MIN, CAR_MAX, CAR_GOAL = -1.2, 0.6, 0.5
CAR_START_LOW, CAR_START_HIGH = -0.6, -0.4
CAR_TIME_LIMIT = 200  # MountainCar-v0's TimeLimit (the book's task has none)

# Gymnasium's CartPoleEnv constants (Euler integration)
POLE_GRAVITY, CART_MASS, POLE_MASS, POLE_HALF_LENGTH = 9.8, 1.0, 0.1, 0.5
POLE_TOTAL_MASS = POLE_MASS + CART_MASS
POLE_MASS_LENGTH = POLE_MASS * POLE_HALF_LENGTH
POLE_FORCE, POLE_TAU = 10.0, 0.02
POLE_THETA_LIMIT = 12 * 2 * math.pi / 360
POLE_X_LIMIT = 2.4
POLE_TIME_LIMIT = 500  # CartPole-v1's TimeLimit


@jit
def uniform(st, low, high):  # type: ignore[no-untyped-def]
    """``Generator.uniform(low, high)`` from the stream ``st`` (a PCG64 state array,
    ``pcg.pcg_state``): low + (high - low) * next_double, as NumPy computes it."""
    hi, lo = advance(st[0], st[1], st[2], st[3])
    st[0], st[1] = hi, lo
    return low + (high - low) * as_double(hi, lo)


@jit
def mountain_car_reset(st):  # type: ignore[no-untyped-def]
    """The start (position, velocity): position uniform in [-0.6, -0.4), at rest."""
    return uniform(st, CAR_START_LOW, CAR_START_HIGH), 0.0


@jit
def mountain_car_step(position, velocity, action):  # type: ignore[no-untyped-def]
    """One step of Mountain Car: action 0 pushes left, 1 not at all, 2 right;
    returns (position, velocity, reward, terminated). The book's equations (10.1):
    v <- bound(v + 0.001 (a - 1) - 0.0025 cos(3 x)), x <- bound(x + v), and at the
    left wall the car stops; the episode ends on reaching x >= 0.5, reward -1 a step."""
    velocity += (action - 1) * CAR_FORCE + math.cos(3 * position) * (-CAR_GRAVITY)
    velocity = min(max(velocity, -CAR_MAX_SPEED), CAR_MAX_SPEED)
    position += velocity
    position = min(max(position, CAR_MIN), CAR_MAX)
    if position == CAR_MIN and velocity < 0:
        velocity = 0.0
    return position, velocity, -1.0, position >= CAR_GOAL and velocity >= 0.0


@jit
def cartpole_reset(st, state):  # type: ignore[no-untyped-def]
    """The start: the four state variables each uniform in [-0.05, 0.05), into ``state``."""
    for i in range(4):
        state[i] = uniform(st, -0.05, 0.05)


@jit
def cartpole_step(state, action):  # type: ignore[no-untyped-def]
    """One step of CartPole (Euler integration, Gymnasium's equations), ``state`` =
    (x, x_dot, theta, theta_dot) updated in place; action 1 pushes right, 0 left.
    Returns (reward, terminated): reward 1 a step, the episode ending when the pole
    leans past 12 degrees or the cart leaves [-2.4, 2.4]."""
    x, x_dot, theta, theta_dot = state[0], state[1], state[2], state[3]
    force = POLE_FORCE if action == 1 else -POLE_FORCE
    costheta = math.cos(theta)
    sintheta = math.sin(theta)
    temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sintheta) / POLE_TOTAL_MASS
    thetaacc = (POLE_GRAVITY * sintheta - costheta * temp) / (
        POLE_HALF_LENGTH * (4.0 / 3.0 - POLE_MASS * (costheta * costheta) / POLE_TOTAL_MASS)
    )
    xacc = temp - POLE_MASS_LENGTH * thetaacc * costheta / POLE_TOTAL_MASS
    state[0] = x + POLE_TAU * x_dot
    state[1] = x_dot + POLE_TAU * xacc
    state[2] = theta + POLE_TAU * theta_dot
    state[3] = theta_dot + POLE_TAU * thetaacc
    x, theta = state[0], state[2]
    terminated = (
        x < -POLE_X_LIMIT
        or x > POLE_X_LIMIT
        or theta < -POLE_THETA_LIMIT
        or theta > POLE_THETA_LIMIT
    )
    return 1.0, terminated


class Classic(IntEnum):
    """The envs whose dynamics run in the kernel."""

    MOUNTAIN_CAR = 0
    CARTPOLE = 1


class ClassicArrays(NamedTuple):
    """A classic world's arrays as the engine takes them (its ``W``): the float64
    state, the observation now and after the step (float32 values, as the env
    returns them), and the time limit (0: none)."""

    state: Any  # (4,): CartPole's state, Mountain Car's (position, velocity) first
    x: Any  # (D,)
    x_next: Any  # (D,)
    max_steps: int


@inline
def observe(x, values):  # type: ignore[no-untyped-def]
    """x <- the env's float32 observation of its float64 state ``values``."""
    for i in range(x.shape[0]):
        x[i] = np.float64(np.float32(values[i]))


@functools.cache
def classic_world(kind: Classic) -> WorldUnits:
    """Mountain Car or CartPole as a world of the episode engine: its reset draws
    from the env's stream as the env's ``np_random`` would, its steps draw nothing;
    the state is in the arrays (``s`` is always 0), written at each reset and step.

    Examples
    --------
    >>> classic_world(Classic.CARTPOLE) is classic_world(Classic.CARTPOLE)
    True
    """
    mountain_car = kind == Classic.MOUNTAIN_CAR
    n_actions = 3 if mountain_car else 2

    @inline
    def setup(W):  # type: ignore[no-untyped-def]
        return U(n_actions), False, 0

    @inline
    def limit(W, total):  # type: ignore[no-untyped-def]
        return W.max_steps if W.max_steps > 0 else NO_LIMIT

    @inline
    def reset(W, ws, total, skipped, env_st, rng):  # type: ignore[no-untyped-def]
        env_st[0], env_st[1] = rng[0], rng[1]  # (the reset draws from the array)
        if mountain_car:
            W.state[0], W.state[1] = mountain_car_reset(env_st)
        else:
            cartpole_reset(env_st, W.state)
        observe(W.x, W.state)
        return U(0), env_st[0], env_st[1]

    @inline
    def step(W, A, s, a, clock, one_outcome, env_st, rng):  # type: ignore[no-untyped-def]
        car = W.state
        if mountain_car:
            car[0], car[1], r, terminated = mountain_car_step(car[0], car[1], np.int64(a))
        else:
            r, terminated = cartpole_step(W.state, np.int64(a))
        observe(W.x_next, W.state)
        return U(0), r, terminated, rng[0], rng[1]

    return WorldUnits(setup, limit, reset, step)
