"""Linear function approximation over tile-coded states (Sutton and Barto, 2nd
edition, chapters 9, 10 and 12): LinearSarsa (semi-gradient Sarsa(lambda)) and
LinearQ (Watkins's Q(lambda), semi-gradient), on any env with a Box observation
space and Discrete actions, Mountain Car solved with no network at all.

q(s, a) = sum of the weights of the tiles (s, a) falls in (``qlearn.TileCoder``).
Gymnasium's Mountain Car and CartPole train in native kernels, their dynamics
written from Gymnasium's equations (``kernels.classic``); any other Box env in a
plain-Python loop that runs the same compiled step, so both paths give the same
weights, bit for bit.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control import CartPoleEnv, MountainCarEnv
from numpy.typing import NDArray

from qlearn.agents.base import SavedAgent
from qlearn.agents.config import (
    TRACES,
    RateConfig,
    TrainResult,
    check_traces,
    document_fields,
    make_config,
)
from qlearn.agents.loop import StepLearner, fit_env
from qlearn.agents.registry import declare_learner
from qlearn.agents.tabular import check_fit_args, kernel_episodes
from qlearn.envs.adapters import as_problem, origin
from qlearn.errors import (
    ModelFileError,
    UserError,
    affordable,
    integer_in,
    positive_int,
)
from qlearn.errors import action_mask as action_mask_of
from qlearn.evaluate import EvalReport, evaluate
from qlearn.kernels.classic import Classic, ClassicArrays, classic_world
from qlearn.kernels.codes import NO_LIMIT, Trace
from qlearn.kernels.engine import kernel_for
from qlearn.kernels.linear import (
    LINEAR,
    LinearLearner,
    LinearParams,
    greedy_values,
    linear_work,
    value_grid,
)
from qlearn.kernels.traces import sparse_trace
from qlearn.mdp import FiniteMDP
from qlearn.schedules import Schedule, as_schedule
from qlearn.seeding import Streams, streams
from qlearn.tiles import MOST_TILES_PER_DIM, MOST_TILINGS, TileCoder

L = TypeVar("L", bound="LinearAgent")
# Wrappers that leave an env's dynamics as they are: the kernels may stand in for it.
PLAIN_WRAPPERS = ("TimeLimit", "OrderEnforcing", "PassiveEnvChecker")
# Boxes for the variables Gymnasium leaves unbounded (a tile coder needs finite ones).
RECOMMENDED_BOUNDS = {
    "CartPole": ((-2.4, -3.0, -0.21, -3.5), (2.4, 3.0, 0.21, 3.5)),
}


@document_fields
@dataclass(frozen=True)
class LinearConfig(RateConfig):
    """Hyperparameters of a linear learner over tile-coded states (the field docs are
    the CLI's help). The defaults are the book's Mountain Car (Figure 10.1).

    Examples
    --------
    >>> LinearConfig().alpha, LinearConfig().tilings
    (0.0625, 8)
    """

    alpha: float | Schedule = field(
        default=0.5 / 8,
        metadata={
            "help": "step size of each weight, in (0, 1]: with T tilings, the book's "
            "alpha/T (0.0625 = 0.5/8)"
        },
    )
    gamma: float = field(default=1.0, metadata={"help": "discount factor gamma, in [0, 1]"})
    epsilon: float | Schedule = field(
        default=0.0,
        metadata={
            "help": "exploration rate epsilon, in [0, 1] (or a schedule); the book's 0 "
            "explores by optimism where rewards are negative"
        },
    )
    lam: float = field(
        default=0.0, metadata={"help": "lambda, the traces' decay, in [0, 1] (0: one-step)"}
    )
    trace: str = field(
        default="replacing",
        metadata={
            "help": "how a trace marks the tiles just used: replacing (z = 1), "
            "accumulating (z + 1) or dutch (z + 1 - alpha z^T x)",
            "choices": TRACES,
        },
    )
    tilings: int = field(default=8, metadata={"help": "T, the tilings (active tiles a state)"})
    tiles_per_dim: int = field(
        default=8, metadata={"help": "tiles across each variable's range, in one tiling"}
    )
    hashed_size: int | None = field(
        default=None,
        metadata={
            "help": "number the tiles with tiles3's hash table of this size (the book's "
            "2048) instead of densely"
        },
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        check_traces(self.lam, self.trace)
        integer_in("tilings", self.tilings, 1, MOST_TILINGS)
        integer_in("tiles_per_dim", self.tiles_per_dim, 1, MOST_TILES_PER_DIM)
        if self.hashed_size is not None:
            positive_int("hashed_size", self.hashed_size)


class LinearAgent(SavedAgent):
    """The shared machinery; use LinearSarsa or LinearQ.

    Parameters
    ----------
    config : LinearConfig, optional
        The hyperparameters, or give them as keywords.
    features : TileCoder, optional
        The tile coder. By default one over the env's observation box, with the
        config's tilings, tiles_per_dim and hashed_size.
    **hyperparameters
        LinearConfig's fields.

    Attributes
    ----------
    weights : ndarray of float64
        One weight a (tile, action) (dense) or a hashed tile; None before fit.
    features : TileCoder
    n_actions : int
    env_id, env_kwargs, seed

    Examples
    --------
    >>> agent = LinearSarsa(lam=0.9)
    >>> agent.fit("MountainCar-v0", episodes=50, seed=0).episodes
    50
    """

    algorithm: ClassVar[str] = ""
    watkins: ClassVar[bool] = False
    config_class: ClassVar[type[LinearConfig]] = LinearConfig
    file_kind: ClassVar[str] = "linear"

    def __init__(
        self,
        config: LinearConfig | None = None,
        *,
        features: TileCoder | None = None,
        **hyperparameters: Any,
    ) -> None:
        self.config = make_config(self.config_class, config, hyperparameters)
        if features is not None and not isinstance(features, TileCoder):
            raise UserError(f"features must be a TileCoder, got {type(features).__name__}")
        self.features = features
        self.weights: NDArray[np.float64] | None = None
        self.n_actions = 0
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        self.seed: int | None = None

    def __repr__(self) -> str:
        c = self.config
        return (
            f"{type(self).__name__}(alpha={c.alpha!r}, lam={c.lam}, trace={c.trace!r}, "
            f"epsilon={c.epsilon!r}, features={self.features!r})"
        )

    # ---------------------------------------------------------------- values
    def q_values(self, obs: Any) -> NDArray[np.float64]:
        """q(obs, a) for every action (a tile never numbered counts 0).

        Parameters
        ----------
        obs : array_like of float, shape (D,)

        Returns
        -------
        ndarray of float64, shape (A,)

        Raises
        ------
        UserError
            Untrained, or an observation of another shape.

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=5, seed=0)
        >>> agent.q_values([-0.5, 0.0]).shape
        (3,)
        """
        w, coder = self._trained()
        wk = linear_work(coder.dims, self.n_actions, coder.tilings)
        greedy_values(coder.spec, coder.table, w, wk, coder.point(obs))
        return wk.q.copy()

    def act(self, obs: Any, action_mask: Any | None = None) -> int:
        """The greedy action at ``obs`` (the first of the best; among ``action_mask``'s
        where given).

        Parameters
        ----------
        obs : array_like of float
        action_mask : array_like of bool, optional

        Returns
        -------
        int

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=5, seed=0)
        >>> agent.act([-0.5, 0.0]) in (0, 1, 2)
        True
        """
        q = self.q_values(obs)
        if action_mask is not None:
            q = np.where(action_mask_of(action_mask, q.size), q, -np.inf)
        return int(np.argmax(q))

    def cost_to_go(
        self, resolution: int = 50
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """-max_a q over a grid of the first two variables' box (the book's Figure 10.1
        for Mountain Car: position by velocity).

        Parameters
        ----------
        resolution : int, default 50
            Points along each axis.

        Returns
        -------
        xs, ys : ndarray, shapes (resolution,)
        cost : ndarray, shape (resolution, resolution)
            cost[j, i] at (xs[i], ys[j]).

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=5, seed=0)
        >>> agent.cost_to_go(10)[2].shape
        (10, 10)
        """
        w, coder = self._trained()
        n = positive_int("resolution", resolution)
        if coder.dims != 2:
            raise UserError(
                f"the cost-to-go is drawn over two variables; these states have {coder.dims}"
            )
        xs = np.linspace(coder.low[0], coder.high[0], n)
        ys = np.linspace(coder.low[1], coder.high[1], n)
        cost = np.zeros((n, n))
        value_grid(
            coder.spec, coder.table, w, linear_work(2, self.n_actions, coder.tilings), xs, ys, cost
        )
        return xs, ys, -cost

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> EvalReport:
        """``qlearn.evaluate`` of the greedy policy on ``env``.

        Parameters
        ----------
        env : gymnasium.Env or str
        episodes : int, default 100
        seed : int or None, default 0

        Returns
        -------
        EvalReport

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=100, seed=0)
        >>> agent.evaluate("MountainCar-v0", episodes=5).episodes
        5
        """
        weights, coder = self._trained()
        problem = as_problem(env)
        if isinstance(problem, FiniteMDP):
            raise UserError(
                f"{self.algorithm} plays Box observations; {problem.env_id or 'this model'} "
                "has finitely many states"
            )
        A, D = self._spaces(problem)
        if (A, D) != (self.n_actions, coder.dims):
            raise UserError(
                f"the agent has {coder.dims} variables x {self.n_actions} actions, "
                f"{getattr(problem.spec, 'id', None) or 'the env'} {D} x {A}"
            )
        return evaluate(
            self, problem, episodes=episodes, seed=seed,
            penalty_threshold=self.config.penalty_threshold,
        )  # fmt: skip

    def _trained(self) -> tuple[NDArray[np.float64], TileCoder]:
        if self.weights is None or self.features is None:
            raise UserError(f"{type(self).__name__} has not been trained: call fit() first")
        return self.weights, self.features

    # -------------------------------------------------------------------- fit
    def fit(
        self,
        env: Any,
        *,
        episodes: int,
        seed: int | None = None,
        progress: bool | None = None,
        warm_start: bool = False,
        first_episode: int = 0,
    ) -> TrainResult:
        """Learn the weights on ``env``: a Gymnasium id or env with a Box observation
        space and Discrete actions. Gymnasium's Mountain Car and CartPole (made with
        their own settings, wrapped at most in TimeLimit and Gymnasium's checkers) run
        in native kernels; any other env in the plain-Python loop. The env's own time
        limit holds: Gymnasium's MountainCar-v0 stops at 200 steps, its unwrapped env
        (the book's task) never.

        Parameters
        ----------
        env : gymnasium.Env or str
        episodes : int
        seed : int or None
        progress : bool or None
        warm_start : bool, default False
            Continue from the current weights (and tile table).
        first_episode : int, default 0
            This call's first episode in the alpha and epsilon schedules.

        Returns
        -------
        TrainResult

        Raises
        ------
        UserError
            An env of other spaces, a box the coder cannot tile, bad arguments.

        Examples
        --------
        >>> import gymnasium as gym
        >>> agent = LinearSarsa(lam=0.9)
        >>> result = agent.fit(gym.make("MountainCar-v0").unwrapped, episodes=100, seed=0)
        >>> bool(result.lengths[-10:].mean() < 300)
        True
        """
        episodes = check_fit_args(episodes, first_episode)
        problem = as_problem(env)
        if isinstance(problem, FiniteMDP):
            raise UserError(
                f"{self.algorithm} learns over Box observations; "
                f"{problem.env_id or 'this model'} has finitely many states: use a tabular agent"
            )
        A = self._setup(problem, warm_start)
        rs = streams(seed)
        world = classic_env(problem)
        if world is not None:
            result = self._fit_kernel(world, episodes, rs, progress, first_episode)
        else:
            result = self._fit_live(problem, episodes, rs, progress, first_episode, A)
        self.env_id, self.env_kwargs = origin(problem)
        self.seed = rs.seed
        return result

    def _spaces(self, env: Any) -> tuple[int, int]:
        """(A, D) of ``env``: its Discrete actions from 0 and its flat Box observation,
        or a UserError naming the space it has instead."""
        obs, act = env.observation_space, env.action_space
        if not (isinstance(obs, gym.spaces.Box) and len(obs.shape) == 1):
            raise UserError(f"{self.algorithm} needs a flat Box observation space, got {obs}")
        if not (isinstance(act, gym.spaces.Discrete) and int(act.start) == 0):
            raise UserError(f"{self.algorithm} needs Discrete actions from 0, got {act}")
        return int(act.n), int(obs.shape[0])

    def _setup(self, env: Any, warm_start: bool) -> int:
        """The coder and the weights for ``env``'s spaces; returns A."""
        obs = env.observation_space
        A, D = self._spaces(env)
        if warm_start and self.weights is not None and self.features is not None:
            if self.features.dims != D or self.n_actions != A:
                raise UserError(
                    f"warm_start: the agent has {self.features.dims} variables x "
                    f"{self.n_actions} actions, the env {D} x {A}"
                )
            return A
        if self.features is None or not warm_start:
            self.features = self.features or self._default_coder(env, obs)
            self.features = _fresh(self.features)
        if self.features.dims != D:
            raise UserError(
                f"the tile coder has {self.features.dims} variables, the env's observations {D}"
            )
        n = self.features.n_features * (A if self.features.hashed_size is None else 1)
        affordable(8.0 * 4 * n, f"{n:,} weights and their trace")
        self.weights, self.n_actions = np.zeros(n), A
        return A

    def _default_coder(self, env: Any, space: Any) -> TileCoder:
        low, high = np.asarray(space.low, float), np.asarray(space.high, float)
        spec = getattr(env, "spec", None)
        family = (spec.id if spec is not None else "").split("-v")[0]
        if family in RECOMMENDED_BOUNDS and not np.isfinite([low, high]).all():
            low, high = (np.array(b, float) for b in RECOMMENDED_BOUNDS[family])
        if not np.isfinite([low, high]).all():
            raise UserError(
                f"the observation box is unbounded ({space}): give features=TileCoder(low, high)"
            )
        c = self.config
        return TileCoder(low, high, c.tilings, c.tiles_per_dim, c.hashed_size)

    def params(self) -> LinearParams:
        """The kernels' parameters.

        Returns
        -------
        LinearParams

        Examples
        --------
        >>> LinearQ(lam=0.5).params().watkins
        True
        """
        c = self.config
        return LinearParams(
            as_schedule(c.alpha).args,
            as_schedule(c.epsilon).args,
            float(c.gamma),
            float(c.lam),
            int(Trace[c.trace.upper()]),
            self.watkins,
            float(c.penalty_threshold),
        )

    def _fit_kernel(
        self,
        world: tuple[Classic, int],
        episodes: int,
        rs: Streams,
        progress: bool | None,
        first: int,
    ) -> TrainResult:
        w, coder = self._trained()
        kind, max_steps = world
        tr, wk = sparse_trace(len(w)), linear_work(coder.dims, self.n_actions, coder.tilings)
        W = ClassicArrays(wk.state, wk.x, wk.x_next, max_steps)

        params = self.params()
        train = kernel_for(classic_world(kind), LINEAR, params)

        L = LinearLearner(params, coder.spec, coder.table, w, tr, wk)

        def piece(lo: int, steps: int, log: Any, env_st: Any, agent_st: Any) -> tuple[int, int]:
            return train(W, L, first + lo, env_st, agent_st, log, NO_LIMIT)

        label = f"{self.algorithm} on {kind.name.replace('_', ' ').title()}"
        return kernel_episodes(piece, episodes, progress, label, rs)

    def _fit_live(
        self, env: Any, episodes: int, rs: Streams, progress: bool | None, first: int, A: int
    ) -> TrainResult:
        """The Python loop (``loop.fit_env``, every agent's) through a ``FeatureLearner``."""
        w, coder = self._trained()
        learner = FeatureLearner(coder, w, self.params(), A, rs.agent_rng)
        label = f"{self.algorithm} (Python loop)"
        return fit_env(self.config, env, episodes, rs, progress, label, first, learner=learner)

    # ------------------------------------------------------------- save, load
    def arrays_to_save(self) -> dict[str, Any]:
        """The arrays ``save`` writes: the weights and the tile coder's table.

        Returns
        -------
        dict of str to ndarray

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=2, seed=0)
        >>> sorted(agent.arrays_to_save())[-1]
        'weights'
        """
        w, coder = self._trained()
        return {"weights": w, **coder.arrays()}

    def meta_to_save(self) -> dict[str, Any]:
        """The tile coder and the number of actions, beside the provenance.

        Returns
        -------
        dict

        Examples
        --------
        >>> agent = LinearSarsa()
        >>> _ = agent.fit("MountainCar-v0", episodes=2, seed=0)
        >>> sorted(agent.meta_to_save())
        ['features', 'n_actions']
        """
        _, coder = self._trained()
        return {"features": coder.to_json(), "n_actions": self.n_actions}

    @classmethod
    def from_file(
        cls: type[L], config: Any, arrays: dict[str, Any], meta: dict[str, Any], path: str
    ) -> L:
        """The agent a saved file holds (``SavedAgent.load`` calls it): its tile coder
        and weights, checked against each other.

        Parameters
        ----------
        config : LinearConfig
        arrays : dict of str to ndarray
        meta : dict
        path : str

        Returns
        -------
        LinearAgent

        Raises
        ------
        ModelFileError
            A coder, a number of actions or weights that are not what a save writes.

        Examples
        --------
        >>> import os, tempfile
        >>> agent = LinearQ()
        >>> _ = agent.fit("MountainCar-v0", episodes=2, seed=0)
        >>> path = os.path.join(tempfile.mkdtemp(), "car.npz")
        >>> agent.save(path)
        >>> bool((LinearAgent.load(path).weights == agent.weights).all())
        True
        """
        try:
            A = positive_int("n_actions", meta.get("n_actions"))
        except UserError as e:
            raise ModelFileError(f"{path}: corrupt qlearn model file ({e})") from None
        coder = TileCoder.from_saved(meta.get("features"), arrays, path)
        w = arrays.get("weights")
        n = coder.n_features * (A if coder.hashed_size is None else 1)
        if w is None or w.dtype != np.float64 or w.shape != (n,) or not np.isfinite(w).all():
            raise ModelFileError(
                f"{path}: corrupt qlearn model file (weights: {n:,} finite numbers expected)"
            )
        agent = cls(config, features=coder)
        agent.weights, agent.n_actions = w, A
        return agent


class FeatureLearner(StepLearner):
    """A linear agent's weights learning one transition at a time in the shared Python
    loop (``loop.fit_env``), through the kernel's own units (``kernels.linear.LINEAR``)
    over the tile coder's features, so it makes the kernel's choices and updates from
    the same draws. It always picks a' itself (``picks_next``); the agent's stream
    lives in an array while it works and goes back with ``close``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> agent = LinearSarsa()
    >>> env = gym.make("MountainCar-v0")
    >>> agent._setup(env, False)
    3
    >>> learner = FeatureLearner(agent.features, agent.weights, agent.params(), 3,
    ...                          np.random.default_rng(0))
    >>> obs, _ = env.reset(seed=0)
    >>> learner.begin(obs)
    >>> learner.act(obs, 0.0) in (0, 1, 2)
    True
    """

    def __init__(
        self,
        coder: TileCoder,
        w: NDArray[np.float64],
        params: LinearParams,
        n_actions: int,
        agent_rng: np.random.Generator,
    ) -> None:
        self.coder = coder
        work = linear_work(coder.dims, n_actions, coder.tilings)
        arrays = LinearLearner(params, coder.spec, coder.table, w, sparse_trace(len(w)), work)
        super().__init__(LINEAR, arrays, n_actions, agent_rng)

    def index(self, s: Any, after: bool = False) -> int:
        """The units read the observation's point, not an index: it is written where
        they read it (``work.x``, or ``work.x_next`` for the step's next state)."""
        work = self.arrays.work
        (work.x_next if after else work.x)[:] = self.coder.point(s)
        return 0


def _fresh(coder: TileCoder) -> TileCoder:
    """A coder of the same settings with an empty tile table (a new fit numbers anew)."""
    return TileCoder(
        coder.low, coder.high, coder.tilings, coder.tiles_per_dim.tolist(), coder.hashed_size
    )


def classic_env(env: Any) -> tuple[Classic, int] | None:
    """(the kernel's world, its time limit or 0) where ``env`` is Gymnasium's Mountain
    Car or CartPole with their own settings under plain wrappers only, else None.

    Parameters
    ----------
    env : gymnasium.Env

    Returns
    -------
    tuple of (Classic, int) or None

    Examples
    --------
    >>> classic_env(gym.make("MountainCar-v0"))
    (<Classic.MOUNTAIN_CAR: 0>, 200)
    >>> classic_env(gym.make("Acrobot-v1")) is None
    True
    """
    limit, inner = 0, env
    while isinstance(inner, gym.Wrapper):
        name = type(inner).__name__
        if name not in PLAIN_WRAPPERS or type(inner).__module__.split(".")[0] != "gymnasium":
            return None
        if name == "TimeLimit":
            spec = inner.spec  # (a TimeLimit's spec says its own limit)
            if spec is None or not spec.max_episode_steps:
                return None  # a limit it does not say: the Python loop keeps it
            limit = int(spec.max_episode_steps)
        inner = inner.env
    if type(inner) is MountainCarEnv and inner.goal_velocity == 0:
        return Classic.MOUNTAIN_CAR, limit
    if type(inner) is CartPoleEnv and _stock_cartpole(inner):
        return Classic.CARTPOLE, limit
    return None


def _stock_cartpole(env: Any) -> bool:
    stock = {"gravity": 9.8, "masscart": 1.0, "masspole": 0.1, "length": 0.5, "force_mag": 10.0,
             "tau": 0.02, "kinematics_integrator": "euler"}  # fmt: skip
    if not all(getattr(env, k, None) == v for k, v in stock.items()):
        return False
    # The reward is the env's own business (Gymnasium keeps sutton_barto_reward
    # private): a copy's first step from a reset pays stock CartPole's +1, the book's
    # variant 0.
    probe = copy.deepcopy(env)
    probe.reset(seed=0)
    return bool(probe.step(0)[1] == 1.0)


class LinearSarsa(LinearAgent):
    """Semi-gradient Sarsa(lambda) over tile-coded states (Sutton and Barto, sections
    10.1 and 12.7): ``lam=0`` is episodic semi-gradient one-step SARSA (10.2).

    Parameters
    ----------
    config : LinearConfig, optional
    features : TileCoder, optional
    **hyperparameters
        LinearConfig's fields.

    Examples
    --------
    >>> agent = LinearSarsa(alpha=0.5 / 8, lam=0.9)
    >>> agent.fit("MountainCar-v0", episodes=20, seed=0).episodes
    20
    """

    algorithm = "linear-sarsa"
    watkins = False


class LinearQ(LinearAgent):
    """Semi-gradient Watkins's Q(lambda) over tile-coded states: Q-learning's target,
    traces cut after an exploratory action (``lam=0``: one-step semi-gradient
    Q-learning).

    Parameters
    ----------
    config : LinearConfig, optional
    features : TileCoder, optional
    **hyperparameters
        LinearConfig's fields.

    Examples
    --------
    >>> agent = LinearQ(alpha=0.5 / 8, lam=0.9)
    >>> agent.fit("MountainCar-v0", episodes=20, seed=0).episodes
    20
    """

    algorithm = "linear-q"
    watkins = True


LINEAR_AGENTS: dict[str, type[LinearAgent]] = {k.algorithm: k for k in (LinearSarsa, LinearQ)}
# Each reads LinearConfig's fields past the rates (alpha, gamma, epsilon).
_RATES = {f.name for f in dataclasses.fields(RateConfig)}
_OPTIONS = tuple(f.name for f in dataclasses.fields(LinearConfig) if f.name not in _RATES)
for _cls in LINEAR_AGENTS.values():
    declare_learner(
        _cls.algorithm,
        "linear",
        f"{__name__}:{_cls.__name__}",
        f"{__name__}:LinearConfig",
        _OPTIONS,
    )
