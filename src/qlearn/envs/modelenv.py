"""One base for qlearn's environments whose dynamics are a model: ``reset``, ``step``,
``P``, the render-mode check and ``finite_mdp()`` written once, from the model's
arrays, as Gymnasium's toy-text envs (taxi.py) do them.

A subclass builds its ``FiniteMDP`` (as ``self.model``, or a property where the model
changes, as a maze's walls do) and says what only it knows through small hooks: the
picture (``frame``), what ``info`` adds (``extra_info``), a start that is not a draw
of the model's start distribution (``start_state``), a clock (``after_move``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from qlearn.envs.toytext import PTable, check_render_mode, p_table, sample_outcome
from qlearn.errors import discrete_action
from qlearn.mdp import FiniteMDP
from qlearn.scores import categorical


class ModelEnv(gym.Env):
    """A Gymnasium env that plays a ``FiniteMDP``: the base of qlearn's model-backed envs.

    ## Description
    Each step draws one outcome of (s, a) as Gymnasium's toy-text envs draw it (one
    uniform, ``categorical_sample``); a model with one outcome an action (a
    deterministic one) draws nothing. Reset draws the start from the model's start
    distribution (``start_state``, which a subclass may replace).

    ## Action Space
    ``Discrete(model.n_actions)``; ``info["action_mask"]`` (int8, Gymnasium's form)
    where the model allows fewer than every action somewhere.

    ## Observation Space
    ``Discrete(model.n_states)``.

    ## Rewards
    The model's reward of the outcome drawn.

    ## Episode End
    Terminated where the model's outcome is terminal; truncation is the registration's
    (``max_episode_steps``).

    Parameters
    ----------
    render_mode : str or None
        One of the class's ``metadata["render_modes"]``, or None.
    n_states, n_actions : int
        The sizes of the spaces (known before a lazily built model is).

    Examples
    --------
    >>> import numpy as np
    >>> from qlearn.mdp import FiniteMDP
    >>> class Coin(ModelEnv):
    ...     def __init__(self):
    ...         P = np.array([[[0.5, 0.5]], [[0.0, 1.0]]])
    ...         self.model = FiniteMDP.from_arrays(P, np.array([[0.0], [1.0]]), terminal=[1])
    ...         super().__init__(None, 2, 1)
    >>> env = Coin()
    >>> env.reset(seed=0)
    (0, {'prob': 1.0})
    >>> env.P[0][0]
    [(0.5, 0, 0.0, False), (0.5, 1, 0.0, True)]
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}
    action_help: ClassVar[str | None] = None
    """What the actions mean, for the error on a bad one (default: the model's names)."""

    model: FiniteMDP

    def __init__(self, render_mode: str | None, n_states: int, n_actions: int) -> None:
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.observation_space = spaces.Discrete(n_states)
        self.action_space = spaces.Discrete(n_actions)
        self.s = 0
        self.lastaction: int | None = None
        self._p_tables: dict[FiniteMDP, PTable] = {}
        self._masks: dict[FiniteMDP, bool] = {}  # whether a model masks any action

    # ------------------------------------------------------------------ model
    def finite_mdp(self) -> FiniteMDP:
        """The model in force, as arrays (what ``qlearn.from_gymnasium`` reads).

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> from qlearn.apps.slipgrid.env import SlipGridEnv
        >>> env = SlipGridEnv()
        >>> bool(env.finite_mdp().n_states == env.observation_space.n)
        True
        """
        return self.model

    @property
    def P(self) -> PTable:  # noqa: N802  (Gymnasium's name)
        """``P[s][a]``: the (probability, next state, reward, terminated) outcomes of the
        model in force (``envs.toytext.p_table``), built when first read."""
        model = self.model
        if model not in self._p_tables:
            self._p_tables[model] = p_table(model)
        return self._p_tables[model]

    # ------------------------------------------------------------------ hooks
    def start_state(self) -> int:
        """The state an episode starts in: one draw of the model's start distribution."""
        return int(categorical(np.cumsum(self.model.initial), self.np_random.random()))

    def extra_info(self) -> dict[str, Any]:
        """What ``info`` holds besides ``prob`` and the action mask (default: nothing)."""
        return {}

    def after_move(self) -> None:
        """Called after every step's move, before its ``info`` (default: nothing)."""

    def frame(self) -> str:
        """The state as text (default: its name)."""
        return f"{self.model.state_name(self.s)}\n"

    def _info(self, prob: float) -> dict[str, Any]:
        info: dict[str, Any] = {"prob": prob}
        model = self.model
        if model not in self._masks:  # found once a model, not every step
            self._masks[model] = not model.allowed.all()
        if self._masks[model]:
            info["action_mask"] = model.allowed[self.s].astype(np.int8)
        info.update(self.extra_info())
        return info

    # --------------------------------------------------------------- Gymnasium
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        """Start an episode (Gymnasium's reset).

        Parameters
        ----------
        seed : int, optional
            Seeds the env's generator.
        options : dict, optional
            Unused.

        Returns
        -------
        tuple
            (int observation, info).

        Examples
        --------
        >>> from qlearn.apps.slipgrid.env import SlipGridEnv
        >>> SlipGridEnv().reset(seed=0)
        (8, {'prob': 1.0})
        """
        super().reset(seed=seed)
        self.s = self.start_state()
        self.lastaction = None
        if self.render_mode == "human":
            self.render()
        return self.s, self._info(float(self.model.initial[self.s]))

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """One step (Gymnasium's step): the action's outcome drawn from the model.

        Parameters
        ----------
        action : int
            An element of the action space.

        Returns
        -------
        tuple
            (int observation, reward, terminated, truncated, info).

        Examples
        --------
        >>> from qlearn.apps.slipgrid.env import SlipGridEnv
        >>> env = SlipGridEnv()
        >>> _ = env.reset(seed=0)
        >>> len(env.step(0))
        5
        """
        m, s = self.model, self.s
        a = discrete_action(action, m.n_actions, self._action_help(m))
        k = 0 if m.prob.shape[2] == 1 else sample_outcome(m, s, a, self.np_random)
        self.s, self.lastaction = int(m.next_state[s, a, k]), a
        reward, terminated = float(m.reward[s, a, k]), bool(m.terminated[s, a, k])
        self.after_move()
        if self.render_mode == "human":
            self.render()
        return self.s, reward, terminated, False, self._info(float(m.prob[s, a, k]))

    def _action_help(self, m: FiniteMDP) -> str:
        if self.action_help is not None:
            return self.action_help
        if m.action_names:
            return " (" + ", ".join(f"{i} {n}" for i, n in enumerate(m.action_names)) + ")"
        return ""

    def render(self) -> str | None:
        """The state as text: returned with render_mode "ansi", printed with "human";
        without a render mode, None and Gymnasium's warning, as its toy-text envs do.

        Returns
        -------
        str or None

        Examples
        --------
        >>> from qlearn.apps.slipgrid.env import SlipGridEnv
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> env.render().splitlines()             # the robot R on S, bottom left
        ['...G', '.#.P', 'R...']
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; use render_mode='ansi'")
            return None
        text = self.frame()
        if self.render_mode == "human":
            print(text.rstrip("\n") + "\n")  # a blank line between frames
            return None
        return text
