"""DQN with the verbs of every qlearn agent: fit, act, evaluate, save, load."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.config import make_config
from qlearn.agents.dqn.batched import evaluate_batch, fit_batch, seed_list
from qlearn.agents.dqn.config import DQNConfig
from qlearn.agents.dqn.export import greedy_onnx
from qlearn.agents.dqn.network import QNetwork, dueling_q
from qlearn.agents.dqn.training import DQNResult, fit_alone, progress_of, run_log
from qlearn.envs.registry import make, resolve
from qlearn.errors import ModelFileError, UserError, affordable, positive_int
from qlearn.errors import action_mask as action_mask_of
from qlearn.evaluate import EvalReport, evaluate
from qlearn.io import atomic_write_bytes, load_safetensors, save_safetensors
from qlearn.protocol import TableAgent

__all__ = ["DQN", "DQNResult", "evaluate_batch", "fit_batch", "vector_source"]


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"device {name!r}: CUDA is not available here; use cpu or auto")
    return torch.device(name)


def vector_source(env: Any) -> tuple[str, dict[str, Any]]:
    """The Gymnasium id and keyword arguments a vector version of ``env`` is made from.

    Parameters
    ----------
    env : str or gymnasium.Env
        An id (or one of qlearn's names for it), or an env made from an id.

    Returns
    -------
    tuple
        The id and its keyword arguments.

    Raises
    ------
    UserError
        An env made by hand, with no id to make copies from.

    Examples
    --------
    >>> vector_source("taxi")[0].startswith("Taxi-v")
    True
    """
    if isinstance(env, str):
        return resolve(env), {}
    spec = getattr(env, "spec", None)
    if spec is None or not getattr(spec, "id", None):
        raise UserError(
            f"{type(env).__name__} was not made from a Gymnasium id: a batch of seeds "
            "makes its vector version from one (give the id, such as 'CartPole-v1')"
        )
    return spec.id, dict(spec.kwargs)


def finite_observation(obs: Any) -> NDArray[Any]:
    """``obs`` as an array of numbers, or a UserError naming its first entry that is
    not a finite number (a network given NaN or infinity returns an arbitrary action).

    Examples
    --------
    >>> finite_observation([0.5, float("nan")])
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: observation[1] is nan: an observation must be finite numbers
    """
    try:
        x = np.asarray(obs)
    except (TypeError, ValueError) as e:
        raise UserError(f"an observation must be an array of numbers ({e})") from None
    if x.dtype.kind not in "biuf":
        raise UserError(f"an observation must be an array of numbers, got dtype {x.dtype}")
    if x.dtype.kind == "f" and not np.isfinite(x).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(x))[0])
        where = "".join(f"[{i}]" for i in bad)
        raise UserError(f"observation{where} is {x[bad]}: an observation must be finite numbers")
    return x


def weights_like(
    expected: dict[str, torch.Tensor], found: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """``found`` if it holds exactly ``expected``'s tensors, each of its shape and dtype,
    else a one-line ValueError naming the first that differs (``load`` names the file;
    torch would cast a relabelled dtype silently, and print a size mismatch over lines).

    Examples
    --------
    >>> w = {"w": torch.zeros(2, 3)}
    >>> weights_like(w, {"w": torch.zeros(3, 2)})
    Traceback (most recent call last):
    ...
    ValueError: weight w is float32 (3, 2), the network's is float32 (2, 3)
    """
    if set(found) != set(expected):
        odd = sorted(set(found) ^ set(expected))
        raise ValueError(f"weights missing or extra: {odd[:3]}")
    for name, want in expected.items():
        got = found[name]
        if got.dtype != want.dtype or got.shape != want.shape:
            raise ValueError(
                f"weight {name} is {str(got.dtype)[6:]} {tuple(got.shape)}, the network's is "
                f"{str(want.dtype)[6:]} {tuple(want.shape)}"
            )
    return found


class DQN:
    """Deep Q-Network (Mnih et al. 2015), Double DQN by default, n-step returns.

    Parameters
    ----------
    config : DQNConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        DQNConfig's fields.

    Examples
    --------
    >>> agent = DQN(hidden=(32,), learning_starts=100)
    >>> result = agent.fit("CartPole-v1", steps=500, seed=0, progress=False)
    >>> result.steps, agent.act(np.zeros(4, np.float32)) in (0, 1)
    (500, True)
    """

    algorithm = "dqn"

    def __init__(self, config: DQNConfig | None = None, **hyperparameters: Any) -> None:
        self.config = make_config(DQNConfig, config, hyperparameters)
        self.online: QNetwork | None = None
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        self.seed: int | None = None
        self.spec: dict[str, Any] = {}
        self.mask_table: NDArray[np.bool_] | None = None  # Discrete obs: masks seen per state
        self._q1: Callable[[Any], NDArray[np.float32]] | None = None
        self._q1_net: QNetwork | None = None

    def __repr__(self) -> str:
        c = self.config
        return f"DQN(hidden={c.hidden}, lr={c.lr}, gamma={c.gamma}, n_step={c.n_step})"

    def adopt(
        self,
        network: QNetwork | None,
        spec: dict[str, Any],
        *,
        seed: int | None = None,
        env: tuple[str | None, dict[str, Any]] | None = None,
        mask_table: NDArray[np.bool_] | None = None,
    ) -> None:
        """Take what a training run or a file gives: the network, the ``spec`` of its
        input and output, and where given, the seed, the env (id and kwargs) and the
        action masks seen per state (a Discrete observation's).

        Parameters
        ----------
        network : QNetwork or None
            One network (N = 1).
        spec : dict
            ``training.network_spec`` of the env it was trained on.
        seed : int, optional
        env : (str or None, dict), optional
        mask_table : ndarray of bool, optional
            (states, actions).

        Examples
        --------
        >>> from qlearn.agents.dqn.training import network_spec
        >>> import gymnasium as gym
        >>> agent = DQN(hidden=(8,))
        >>> spec = network_spec(gym.make("CartPole-v1"))
        >>> agent.adopt(agent.build_network(spec, [None]), spec, seed=3)
        >>> agent.seed, agent.q_values([0.0, 0.0, 0.0, 0.0]).shape
        (3, (2,))
        """
        self.online, self.spec = network, spec
        if seed is not None:
            self.seed = seed
        if env is not None:
            self.env_id, self.env_kwargs = env[0], dict(env[1])
        if mask_table is not None:
            self.mask_table = mask_table

    def note_mask(self, obs: Any, mask: NDArray[np.bool_]) -> None:
        """The actions an observation allows, as seen in training: kept per state
        where observations are Discrete (``policy`` and ``q`` read them), else not.

        Parameters
        ----------
        obs : int or array_like
            The observation.
        mask : ndarray of bool, shape (A,)

        Examples
        --------
        >>> agent = DQN()
        >>> agent.mask_table = np.ones((3, 2), bool)   # as a training run on Discrete(3) sets it
        >>> agent.note_mask(1, np.array([True, False]))
        >>> agent.mask_table[1].tolist()
        [True, False]
        """
        if self.mask_table is not None:
            self.mask_table[int(obs)] = mask

    # ------------------------------------------------------------- networks
    def build_network(self, spec: dict[str, Any], generators: Any) -> QNetwork:
        """Q-networks of this config's layers for ``spec`` (``training.network_spec``),
        one a generator, each one's first weights drawn from its own (``None``: from a
        fresh one, as for a target network, which copies the online one).

        Parameters
        ----------
        spec : dict
            ``training.network_spec`` of an env.
        generators : sequence of torch.Generator or None
            Where each network's first weights come from.

        Returns
        -------
        QNetwork

        Raises
        ------
        UserError
            Layers too big for this machine.

        Examples
        --------
        >>> from qlearn.agents.dqn.training import network_spec
        >>> import gymnasium as gym
        >>> net = DQN(hidden=(8,)).build_network(network_spec(gym.make("CartPole-v1")), [None])
        >>> [tuple(w.shape) for w in net.weights], net.seeds
        ([(1, 4, 8), (1, 8, 2)], 1)
        """
        dueling = self.config.dueling
        sizes = (int(spec["n_inputs"]), *self.config.hidden, int(spec["n_actions"]) + dueling)
        params = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        # weights, gradients, Adam's two moments, and the target network: 5 copies
        affordable(5 * 4 * params * len(generators), f"Q-networks of layers {sizes}")
        net = QNetwork(spec["n_inputs"], spec["n_actions"], self.config.hidden,
                       one_hot=spec["one_hot"], dueling=dueling, generators=generators)  # fmt: skip
        return net.to(self.device)

    @property
    def device(self) -> torch.device:
        """The torch device the config names ("auto": CUDA where there is one)."""
        return _device(self.config.device)

    def _net(self) -> QNetwork:
        if self.online is None:
            raise UserError("DQN has not been trained: call fit() first")
        return self.online

    # ----------------------------------------------------------------- acting
    def q_values(self, obs: Any) -> NDArray[np.float32]:
        """Q(obs, .) for one observation (or a batch of them).

        Parameters
        ----------
        obs : array_like
            One observation, or a batch of them.

        Returns
        -------
        ndarray of float32
            (A,) for one, (N, A) for a batch.

        Raises
        ------
        UserError
            Untrained, or an observation that is not all finite numbers.

        Examples
        --------
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> agent.q_values(np.zeros((3, 4), np.float32)).shape
        (3, 2)
        """
        net = self._net()
        obs = finite_observation(obs)
        x = torch.as_tensor(np.asarray(obs, dtype=self.spec["dtype"]), device=self.device)
        single = x.dim() == len(self.spec["shape"])
        with torch.inference_mode():
            q = net((x.unsqueeze(0) if single else x)[None])[0]
        out = q.cpu().numpy()
        return out[0] if single else out

    def _fast_q(self) -> Callable[[Any], NDArray[np.float32]] | None:
        """Q of one observation in NumPy, on views of the CPU network's weights
        (always current, no copy): a few microseconds instead of torch's ~100."""
        net = self._net()
        if self.device.type != "cpu":
            return None
        # network 0's layers: weights (in, out), biases (out,)
        layers = [(w[0], b[0, 0]) for w, b in net.numpy_layers()]
        one_hot, dueling = self.spec["one_hot"], net.dueling

        def q(obs: Any) -> NDArray[np.float32]:
            for i, (w, b) in enumerate(layers):
                if i == 0 and one_hot:  # a one-hot input picks one row
                    x = w[int(obs)] + b
                else:
                    x = (x if i else np.asarray(obs, dtype=np.float32).reshape(-1)) @ w + b
                if i < len(layers) - 1:
                    np.maximum(x, 0.0, out=x)
            return dueling_q(x) if dueling else x

        return q

    def act(self, obs: Any, action_mask: Any = None) -> int:
        """The greedy action for ``obs`` (among ``action_mask``'s, if given).

        Parameters
        ----------
        obs : array_like
            One observation of the training env's shape.
        action_mask : array_like of bool, optional
            The actions it may take.

        Returns
        -------
        int

        Raises
        ------
        UserError
            Untrained, or an observation of another shape or not all finite numbers.

        Examples
        --------
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> agent.act(np.zeros(4, np.float32), [True, False])
        0
        """
        self._net()  # trained?
        obs = finite_observation(obs)
        if np.shape(obs) != self.spec.get("shape"):
            raise UserError(
                f"this DQN was trained on {self.env_id or 'an env'} with observations of shape "
                f"{self.spec.get('shape')}; it got one of shape {np.shape(obs)}"
            )
        if self._q1 is None or self._q1_net is not self.online:
            self._q1, self._q1_net = self._fast_q(), self.online
        q = self._q1(obs) if self._q1 is not None else self.q_values(obs)
        if action_mask is not None and self.config.use_action_mask:
            q = np.where(action_mask_of(action_mask, q.size), q, -np.inf)
        return int(np.argmax(q))

    @property
    def q(self) -> NDArray[np.float32]:
        """For a Discrete observation space: the (S, A) table the network stands for."""
        if not self.spec.get("one_hot"):
            raise UserError("q and policy() need a Discrete observation space")
        return self.q_values(np.arange(self.spec["n_inputs"]))

    def policy(self) -> NDArray[np.int64]:
        """For a Discrete observation space: the greedy action in every state (masks
        seen in training respected).

        Returns
        -------
        ndarray of int64, shape (S,)

        Raises
        ------
        UserError
            A Box observation space (no states to list).

        Examples
        --------
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("FrozenLake-v1", steps=300, seed=0, progress=False)
        >>> agent.policy().shape
        (16,)
        """
        q = self.q
        if self.mask_table is not None and self.config.use_action_mask:
            q = np.where(self.mask_table, q, -np.inf)
        return np.argmax(q, axis=1).astype(np.int64)

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> EvalReport:
        """``qlearn.evaluate`` of the greedy policy (with the certificate on a model).

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
        episodes : int, default 100
        seed : int or None, default 0

        Returns
        -------
        EvalReport

        Examples
        --------
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> agent.evaluate("CartPole-v1", episodes=3).episodes
        3
        """
        return evaluate(self, env, episodes=episodes, seed=seed)

    # --------------------------------------------------------------------- fit
    def fit(
        self,
        env: Any,
        *,
        steps: int,
        seed: int | None = None,
        progress: bool | None = None,
        metrics: str | os.PathLike[str] | None = None,
        tensorboard: str | os.PathLike[str] | None = None,
        checkpoint: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10_000,
        resume: bool = False,
        callback: Callable[[int, DQNResult], None] | None = None,
    ) -> DQNResult:
        """Learn from ``steps`` environment steps of ``env`` (a Gymnasium id or env).

        ``metrics`` writes one CSV row per episode; ``checkpoint`` saves the whole
        training state at the first episode end after every ``checkpoint_every``
        steps, and ``resume=True`` continues from it (the same numbers as a run
        never stopped). ``callback(step, partial_result)`` runs after each episode.
        The run's steps are ``training.Training``'s: setup, then collect, train and
        select each step, and an episode's end where one ends.

        Parameters
        ----------
        env : gymnasium.Env or str
            An env with a Discrete action space (or its id).
        steps : int
            Environment steps.
        seed : int or None
            One seed for the env, the agent's draws and torch.
        progress : bool or None
            A progress bar: None past 2,000 steps.
        metrics : str or PathLike, optional
            A CSV of one row per episode.
        tensorboard : str or PathLike, optional
            A folder for TensorBoard's events.
        checkpoint : str or PathLike, optional
            Where to keep the run's whole state.
        checkpoint_every : int, default 10_000
            Steps between checkpoints (taken at an episode's end).
        resume : bool, default False
            Continue from ``checkpoint``.
        callback : callable, optional
            ``callback(step, partial_result)`` after each episode.

        Returns
        -------
        DQNResult
            The curves, the evaluations during training and the best step kept.

        Raises
        ------
        UserError
            A bad argument, an env without a Discrete action space, a checkpoint of
            other hyperparameters.

        Examples
        --------
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> _.steps, len(_.returns) > 0
        (300, True)
        """
        steps = positive_int("steps", steps)
        if resume and checkpoint is None:
            raise UserError("resume needs a checkpoint path")
        env, made = self._env_of(env)
        log = run_log(progress_of(progress, steps, 1), csv_path=metrics, tensorboard=tensorboard)
        threads = torch.get_num_threads()
        torch.set_num_threads(self.config.threads)  # put back when the run ends
        try:
            return fit_alone(
                self, env, seed, steps=steps, log=log, checkpoint=checkpoint,
                checkpoint_every=checkpoint_every, resume=resume, callback=callback,
            )  # fmt: skip
        finally:
            torch.set_num_threads(threads)
            if made:
                env.close()

    def fit_many(
        self,
        env: Any,
        *,
        seeds: Any,
        steps: int,
        progress: bool | None = None,
        threads: int | None = None,
    ) -> tuple[list[DQN], list[DQNResult]]:
        """Train one new agent of this config per seed, all at once as one batch
        (``batched.fit_batch``: stacked networks, a vector env, one buffer per seed);
        this agent is the template and stays as it is.

        Each seed's first weights, draws, buffer, clipping, evaluations, early stop
        and kept weights are its own, and ``fit`` is the same training loop with one
        seed, so a seed of a batch is the same learner as the seed trained alone
        (tested to be so in distribution; not bit for bit: the vector env draws its
        start states otherwise and restarts an ended episode on the step after, where
        ``fit``'s env restarts within the step). The same seeds give the same agents
        bit for bit.

        Parameters
        ----------
        env : str or gymnasium.Env
            A Gymnasium id (or an env made from one) whose vector version
            ``gymnasium.make_vec`` makes.
        seeds : iterable of int
            Distinct, non-negative: one agent each.
        steps : int
            Environment steps of each seed at most.
        progress : bool or None
            A bar: None for a batch past 20,000 seed-steps.
        threads : int or None
            torch threads (None: torch's own setting, every core unless
            OMP_NUM_THREADS says fewer).

        Returns
        -------
        tuple of list
            The N agents and their N results, in the seeds' order.

        Raises
        ------
        UserError
            Empty, repeated or negative seeds, an env without a vector version, or
            N beyond the machine's memory.

        Examples
        --------
        >>> template = DQN(hidden=(16,), learning_starts=100)
        >>> agents, results = template.fit_many("CartPole-v1", seeds=[0, 1], steps=400)
        >>> len(agents), [r.seed for r in results], template.online is None
        (2, [0, 1], True)
        """
        steps = positive_int("steps", steps)
        seeds = seed_list(seeds)
        env_id, env_kwargs = vector_source(env)
        agents = [DQN(self.config) for _ in seeds]
        results = fit_batch(
            agents, env_id, env_kwargs, seeds, steps=steps, progress=progress, threads=threads
        )
        return agents, results

    def _env_of(self, env: Any) -> tuple[Any, bool]:
        """The env to train on (made from an id, then closed by fit) and where it is from."""
        made = isinstance(env, str)
        if isinstance(env, str):
            env, self.env_id = make(env)
            self.env_kwargs = {}
        else:
            spec = getattr(env, "spec", None)
            self.env_id = spec.id if spec is not None else None
            self.env_kwargs = dict(spec.kwargs) if spec is not None else {}
        if not isinstance(env.action_space, gym.spaces.Discrete):
            if made:
                env.close()
            raise UserError(
                f"DQN needs a Discrete action space, got {type(env.action_space).__name__}"
            )
        return env, made

    # ------------------------------------------------------------- save, load
    def metadata(self) -> dict[str, Any]:
        """What a saved model says of itself: kind, algorithm, config, env, seed, network spec.

        Returns
        -------
        dict

        Examples
        --------
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> agent.metadata()["algorithm"]
        'dqn'
        """
        return {
            "kind": "dqn",
            "algorithm": self.algorithm,
            "config": self.config.to_json(),
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "seed": self.seed,
            "spec": {**self.spec, "shape": list(self.spec.get("shape", ()))},
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the network and metadata as one .safetensors file (atomic, no pickle).

        Parameters
        ----------
        path : str or PathLike
            The .safetensors file.

        Raises
        ------
        UserError
            Untrained.

        Examples
        --------
        >>> import os, tempfile
        >>> import numpy as np
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> path = os.path.join(tempfile.mkdtemp(), "cp.safetensors")
        >>> agent.save(path)
        >>> DQN.load(path).env_id
        'CartPole-v1'
        """
        net = self._net()
        arrays = {f"online.{k}": v.cpu().numpy() for k, v in net.state_of(0).items()}
        if self.mask_table is not None:
            arrays["mask_table"] = self.mask_table.astype(np.uint8)
        save_safetensors(path, arrays, self.metadata())

    def export_onnx(self, path: str | os.PathLike[str]) -> None:
        """Write the greedy network as an ONNX model (atomic; the ``export`` extra):
        input ``observation``, outputs ``q_values`` and ``action`` (``export.py``);
        the metadata (algorithm, env, config, spec) in its metadata_props.

        Parameters
        ----------
        path : str or PathLike
            The .onnx file.

        Raises
        ------
        UserError
            Untrained, onnx not installed, or a path that cannot be written.

        Examples
        --------
        >>> import os, tempfile
        >>> agent = DQN(hidden=(16,), learning_starts=100)
        >>> _ = agent.fit("CartPole-v1", steps=300, seed=0, progress=False)
        >>> path = os.path.join(tempfile.mkdtemp(), "cartpole.onnx")
        >>> agent.export_onnx(path)
        >>> os.path.getsize(path) > 0
        True
        """
        layers = self._net().plain_layers()
        meta = self.metadata()
        del meta["kind"]
        atomic_write_bytes(path, greedy_onnx(layers, self.spec, meta))

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, device: str = "auto") -> DQN:
        """Read an agent written by ``save``; corrupt or foreign files are refused.

        Parameters
        ----------
        path : str or PathLike
            A file ``save`` wrote.
        device : str, default "auto"
            Where the network goes.

        Returns
        -------
        DQN

        Raises
        ------
        ModelFileError
            A missing, corrupt or foreign file.
        UserError
            An unknown device.

        Examples
        --------
        >>> DQN.load("missing.safetensors")
        Traceback (most recent call last):
        ...
        qlearn.errors.ModelFileError: missing.safetensors: no such file
        """
        _device(DQNConfig(device=device).device)  # a bad device is the caller's, not the file's
        arrays, meta = load_safetensors(path, kind="dqn")
        try:
            agent = cls(replace(DQNConfig.from_json(meta["config"]), device=device))
            spec = dict(meta["spec"])
            spec["shape"] = tuple(spec["shape"])
            state = {
                k[len("online.") :]: torch.from_numpy(np.array(v))
                for k, v in arrays.items()
                if k.startswith("online.")
            }
            like = agent.build_network(spec, [None]).state_of(0)
            net = QNetwork.from_states([weights_like(like, state)], one_hot=spec["one_hot"],
                                       dueling=agent.config.dueling).to(agent.device)  # fmt: skip
        except (KeyError, TypeError, ValueError, RuntimeError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn DQN file ({e})") from None
        if not all(bool(torch.isfinite(v).all()) for v in state.values()):
            raise ModelFileError(f"{path}: corrupt qlearn DQN file (weights hold NaN or inf)")
        masks = arrays["mask_table"].astype(bool) if "mask_table" in arrays else None
        env = (meta.get("env_id"), dict(meta.get("env_kwargs") or {}))
        agent.adopt(net, spec, seed=meta.get("seed"), env=env, mask_table=masks)
        return agent


if TYPE_CHECKING:  # mypy checks the contract: DQN is a TableAgent (policy() on Discrete obs)

    def _contract(agent: DQN) -> TableAgent:
        return agent
