"""One exception for a user's mistake, and the checks every validator shares.

``UserError`` is what a person can fix: a bad value, an unknown name, a file
that is not a qlearn model. The command line prints it as one line and exits
with code 2; anything else that escapes is a bug and stays a traceback.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray


class UserError(ValueError):
    """A mistake in what the user gave: the message names the bad value and what is valid.

    Examples
    --------
    >>> try:
    ...     positive_int("episodes", 0)
    ... except UserError as e:
    ...     print(e)
    episodes must be a positive integer, got 0
    """


class ModelFileError(UserError):
    """A file that is missing, corrupt, foreign or from a newer format.

    Examples
    --------
    >>> from qlearn import QLearning
    >>> try:
    ...     QLearning.load("nowhere.npz")
    ... except ModelFileError as e:
    ...     print(e)
    nowhere.npz: no such file
    """


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer, Python's or NumPy's, and not a bool (nor text
    that reads as one): the one test every count and index of qlearn passes.

    Examples
    --------
    >>> is_integer(3), is_integer(np.int64(3)), is_integer(True), is_integer(3.0)
    (True, True, False, False)
    """
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number, Python's or NumPy's, and not a bool, a
    complex number or text ("0.6" from a TOML file): the one test of every rate.

    Examples
    --------
    >>> is_real(0.5), is_real(np.float32(0.5)), is_real(1), is_real(False), is_real(1j)
    (True, True, True, False, False)
    """
    return is_integer(value) or isinstance(value, (float, np.floating))


def positive_int(name: str, value: Any) -> int:
    """``value`` as an int if it is a positive integer (not a bool), else a UserError."""
    if not is_integer(value) or value <= 0:
        raise UserError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def shown(value: Any, most: int = 80) -> str:
    """``repr(value)`` for a message, cut to ``most`` characters: an error names the
    bad value, never echoes megabytes of it.

    Examples
    --------
    >>> shown("x" * 1000, most=12)
    "'xxxxxxxx..."
    """
    text = repr(value)
    return text if len(text) <= most else text[: most - 3] + "..."


def unit_interval(name: str, value: Any, *, open_low: bool = False) -> float:
    """``value`` as a float in [0, 1] (or (0, 1] with ``open_low``), else a UserError.

    Examples
    --------
    >>> unit_interval("gamma", 0.9)
    0.9
    """
    # a number, not text that reads as one ("0.6" from a TOML file) nor a bool
    real = is_real(value)
    v = float(value) if real else math.nan
    low_ok = v > 0.0 if open_low else v >= 0.0
    if not (low_ok and v <= 1.0):
        bounds = "(0, 1]" if open_low else "[0, 1]"
        raise UserError(f"{name} must be in {bounds}, got {value if real else repr(value)}")
    return v


def whole_number(name: str, value: Any, *, minimum: int = 1) -> int:
    """``value`` as an int if it is a whole number (not a bool) of at least ``minimum``.

    Examples
    --------
    >>> whole_number("learning_starts", 0, minimum=0)
    0
    """
    if not is_integer(value) or value < minimum:
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise UserError(f"{name} must be {kind}, got {value!r}")
    return int(value)


def integer_in(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in [low, high] (not a bool), else a UserError naming the range.

    Examples
    --------
    >>> integer_in("seed", 2**32, 0, 2**32 - 1)
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: seed must be an integer in [0, 4294967295], got 4294967296
    """
    if not is_integer(value) or not (low <= value <= high):
        raise UserError(f"{name} must be an integer in [{low}, {high}], got {shown(value)}")
    return int(value)


def action_mask(value: Any, n: int) -> NDArray[np.bool_]:
    """An ``act`` call's ``action_mask`` as n booleans allowing at least one action
    (Gymnasium's int8 masks of 0 and 1 taken too), else a UserError.

    Examples
    --------
    >>> action_mask([True, False], 2)
    array([ True, False])
    >>> action_mask([False, False], 2)
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: action_mask must be 2 booleans allowing at least one ...
    """
    mask = np.asarray(value)
    flags = mask.dtype == np.bool_ or (
        np.issubdtype(mask.dtype, np.integer) and bool(((mask == 0) | (mask == 1)).all())
    )
    if not flags or mask.shape != (n,) or not mask.any():
        raise UserError(
            f"action_mask must be {n} booleans allowing at least one action, got {shown(value)}"
        )
    return mask.astype(bool)


def discrete_action(a: Any, n: int, meaning: str = "") -> int:
    """An env's ``step`` argument as an int of its Discrete(n) space, else a UserError:
    a float, a string, a bool or an integer out of range is refused, never cast (a -1
    would otherwise index the last action and 1.5 play action 1).

    Examples
    --------
    >>> discrete_action(-1, 4, " (0 up, 1 down, 2 left, 3 right)")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: action -1 is not in the action space: an integer 0..3 (0 up, ...
    """
    if not is_integer(a) or not 0 <= a < n:
        raise UserError(
            f"action {shown(a)} is not in the action space: an integer 0..{n - 1}{meaning}"
        )
    return int(a)


RANDOM_STATE_SEEDS = 2**32 - 1  # numpy's RandomState (the book's companion code) takes no more


def available_memory() -> int | None:
    """Bytes of memory this machine can still hand out (None where it cannot say)."""
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def affordable(nbytes: float, what: str) -> None:
    """A UserError, before anything is allocated, when ``what`` needs more memory
    than the machine has free.

    Examples
    --------
    >>> affordable(1e3, "a small table")
    >>> affordable(1e20, "a huge table")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: a huge table needs 9.31e+10 GiB of memory; this machine has ...
    """
    free = available_memory()
    if free is not None and nbytes > free:
        raise UserError(
            f"{what} needs {nbytes / 2**30:.3g} GiB of memory; this machine has "
            f"{free / 2**30:.3g} GiB free"
        )
