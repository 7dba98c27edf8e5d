"""Many seeds of one DQN trained at once, as one batched computation (PureJaxRL's idea,
on a CPU): each layer's weights stacked over the seeds (``StackedQNetwork``), one
vector env with a copy per seed (``vector.vector_env``), one replay buffer per seed in
one array (``StackedReplay``), and one ``Learner`` whose step is every seed's step.

A small network's step costs the framework's dispatch more than its arithmetic, so
one step of N seeds costs little more than one seed's. The batch moves in lockstep:
every seed still training is at the same step, with the same schedules (epsilon,
learning rate, training rounds, evaluations). What is a seed's own: its first weights
(drawn as ``DQN.fit`` draws them), its streams of exploration and minibatch draws, its
buffer, its gradient clipping, its evaluations, its best weights, its curves and its
early stop; a seed that stops is dropped from the stacks and costs nothing more.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.dqn.learner import Learner
from qlearn.agents.dqn.logger import RunLog
from qlearn.agents.dqn.network import QNetwork, StackedQNetwork
from qlearn.agents.dqn.replay import StackedReplay
from qlearn.agents.dqn.selection import selection_seed
from qlearn.agents.dqn.training import DQNResult, network_spec
from qlearn.agents.dqn.vector import (
    action_mask,
    play_greedy,
    random_actions,
    reset_vector,
    vector_env,
)
from qlearn.errors import UserError, affordable, is_integer
from qlearn.seeding import streams

DRAW_BLOCK = 1024  # steps of exploration draws (two a step) each seed draws at once
SAMPLE_BLOCK = 64  # minibatches of uniforms each seed draws at once


def seed_list(seeds: Any) -> tuple[int, ...]:
    """``seeds`` as a tuple of distinct non-negative integers, or a UserError naming
    the bad value.

    Parameters
    ----------
    seeds : iterable of int
        One seed a run.

    Returns
    -------
    tuple of int

    Raises
    ------
    UserError
        Empty, not integers, negative, a seed given twice, or more than
        ``MOST_SEEDS`` (4,096).

    Examples
    --------
    >>> seed_list(range(3))
    (0, 1, 2)
    >>> seed_list([4, 4])
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: seeds must be distinct: 4 is given twice
    """
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise UserError(f"seeds must be a list of integers such as range(20), got {seeds!r}")
    out = tuple(seeds)
    if not out:
        raise UserError("seeds is empty: give at least one seed, such as range(20)")
    if len(out) > MOST_SEEDS:
        raise UserError(
            f"{len(out):,} seeds in one batch: at most {MOST_SEEDS:,} (each seed is an env "
            "copy and a network stacked with the others' and set up one by one); train "
            "more seeds as several batches"
        )
    seen: set[int] = set()
    for s in out:
        if not is_integer(s) or s < 0:
            raise UserError(f"seeds must be non-negative integers, got {s!r}")
        if int(s) in seen:
            raise UserError(f"seeds must be distinct: {int(s)} is given twice")
        seen.add(int(s))
    return tuple(int(s) for s in out)


# The most seeds one batch trains: 4,096 small CartPole seeds set up in about 12 s and
# 200 MB here; 100,000 took minutes before the first step.
MOST_SEEDS = 4_096
PER_SEED_BYTES = 64 * 1024  # a seed's env copy, streams and logs (about 49 KB on CartPole)


class BatchedTraining:
    """The state the seeds of one batch share and hold apart (see the module's doc).

    Arrays of per-seed state have a first axis of all N seeds (in ``seeds``' order);
    the stacks (networks, Adam, buffers) hold only the seeds still training, in the
    order ``rows`` lists them.
    """

    def __init__(
        self,
        agents: Sequence[Any],
        env_id: str,
        env_kwargs: dict[str, Any],
        seeds: tuple[int, ...],
        *,
        steps: int,
        progress: bool | None,
        vectorization: str | None = None,
    ) -> None:
        c = self.config = agents[0].config
        self.agents, self.seeds, self.steps, self.n = list(agents), seeds, steps, len(seeds)
        probe = vector_env(env_id, env_kwargs, 1)  # the spaces, before any size is paid
        single = SimpleNamespace(
            observation_space=probe.single_observation_space,
            action_space=probe.single_action_space,
        )
        probe.close()
        self.spec = spec = network_spec(single)
        self._check_memory(spec)
        self.vectorization = vectorization
        self.env = vector_env(env_id, env_kwargs, self.n, vectorization)
        self.rs = [streams(s) for s in seeds]
        self.device = agents[0].device
        first = [self._first_network(i) for i in range(self.n)]
        online, target = StackedQNetwork(first), StackedQNetwork(first)  # two copies
        self.learner = Learner(
            online.to(self.device), target.to(self.device), lr=c.lr, double_dqn=c.double_dqn,
            max_grad_norm=c.max_grad_norm, tau=c.tau,
            target_update_interval=c.target_update_interval, device=self.device,
        )  # fmt: skip
        self.replay_rngs = [np.random.default_rng(r.agent_rng.integers(2**63)) for r in self.rs]
        self.buffer = StackedReplay(
            self.n, c.buffer_size, spec["shape"], np.dtype(spec["dtype"]), spec["n_actions"],
            gamma=c.gamma, n_step=c.n_step, prioritized=c.prioritized_replay,
        )  # fmt: skip
        self.rows = np.arange(self.n)  # the seeds still training, in the stacks' order
        self.step = 0
        self.obs, info = reset_vector(self.env, [r.env_seed for r in self.rs])
        self.mask = self._mask(info)  # the actions each copy allows now (None: all)
        self._setup_per_seed(env_id, env_kwargs)
        self.log = RunLog(
            total_steps=steps,
            progress=progress if progress is not None else steps * self.n > 20_000,
            label=f"DQN x{self.n}",
        )
        self.t0 = time.perf_counter()

    def _check_memory(self, spec: dict[str, Any]) -> None:
        """Every seed's buffer and networks, checked before anything is allocated."""
        c, A = self.config, spec["n_actions"]
        obs_bytes = int(np.prod(spec["shape"], dtype=np.int64)) * np.dtype(spec["dtype"]).itemsize
        per_transition = 2 * obs_bytes + 16 + A + 32 * c.prioritized_replay  # + its tree's
        sizes = (int(spec["n_inputs"]), *c.hidden, int(A))
        params = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        # window and buffer per seed; weights, gradients, Adam's two moments, the target;
        # and what each seed costs besides (its env copy, streams, logs: 49 KB measured)
        total = self.n * (c.buffer_size * per_transition + 5 * 4 * params + PER_SEED_BYTES)
        affordable(total, f"{self.n:,} seeds of {c.buffer_size:,}-transition buffers")

    def _first_network(self, i: int) -> QNetwork:
        """Seed ``i``'s first weights, drawn as its ``DQN.fit`` draws them."""
        gen = torch.Generator().manual_seed(int(self.rs[i].agent_rng.integers(2**63)))
        return self.agents[i].build_network(self.spec, gen).cpu()

    def _setup_per_seed(self, env_id: str, env_kwargs: dict[str, Any]) -> None:
        c, n, spec = self.config, self.n, self.spec
        self.env_id, self.env_kwargs = env_id, env_kwargs
        self.stop_step = np.zeros(n, np.int64)
        self.stop_seconds = np.zeros(n)
        self.restarting = np.zeros(n, bool)  # the env restarts this step (no transition)
        self.G, self.length = np.zeros(n), np.zeros(n, np.int64)
        self.loss_sum, self.loss_count = np.zeros(n), np.zeros(n, np.int64)
        self.curves: list[dict[str, list[float]]] = [
            {k: [] for k in ("returns", "lengths", "end_steps", "losses")} for _ in range(n)
        ]
        self.draws = np.zeros((n, DRAW_BLOCK, 2))
        self.uniforms = np.zeros((n, SAMPLE_BLOCK, c.batch_size, c.gradient_steps))
        self.samples = 0  # minibatches drawn so far
        self.mask_table = (
            np.ones((n, spec["n_inputs"], spec["n_actions"]), bool) if spec["one_hot"] else None
        )
        self.final: list[dict[str, torch.Tensor] | None] = [None] * n
        self.best: list[dict[str, torch.Tensor] | None] = [None] * n
        self.best_return, self.best_step = np.full(n, -np.inf), np.full(n, -1)
        self.eval_steps: list[list[int]] = [[] for _ in range(n)]
        self.eval_returns: list[list[float]] = [[] for _ in range(n)]
        self.eval_episodes, self.eval_env_steps = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.reached = np.zeros(n, bool)
        self.eval_env: Any = None
        if c.select_every:
            E = c.select_episodes
            self.eval_env = vector_env(env_id, env_kwargs, n * E, self.vectorization)
            self.eval_seeds = [
                int(np.random.SeedSequence([selection_seed(r.seed), k]).generate_state(1)[0])
                for r in self.rs
                for k in range(E)
            ]
            threshold = gym.spec(env_id).reward_threshold
            self.threshold: float | None = threshold if c.stop_at_threshold else None

    @property
    def online(self) -> StackedQNetwork:
        """The stacked online networks of the seeds still training."""
        net = self.learner.online
        assert isinstance(net, StackedQNetwork)
        return net

    # ---------------------------------------------------------------- acting
    def greedy(self, x: NDArray[Any], mask: NDArray[np.bool_] | None) -> NDArray[np.int64]:
        """The greedy actions of the training seeds for (len(rows), B, ...) observations."""
        if not self.config.use_action_mask:
            mask = None
        return stacked_greedy(self.online, x, mask, self.device)

    def _explore_draws(self) -> NDArray[np.float64]:
        """This step's two uniforms of each seed, from its own stream."""
        k = self.step % DRAW_BLOCK
        if k == 0:
            for i in self.rows:
                self.draws[i] = self.rs[i].agent_rng.random((DRAW_BLOCK, 2))
        return self.draws[:, k]

    def collect(self) -> None:
        """One step of every env: epsilon-greedy actions of the training seeds (random
        before learning starts), their transitions into their buffers."""
        c, rows, n_actions = self.config, self.rows, self.spec["n_actions"]
        epsilon = c.epsilon_at(self.step, self.steps)
        mask = self.mask
        if self.mask_table is not None and mask is not None:
            self.mask_table[rows, self.obs[rows]] = mask[rows]
        uv = self._explore_draws()
        actions = random_actions(uv[:, 1], mask, n_actions)
        if self.step >= c.learning_starts:
            exploit = uv[rows, 0] >= epsilon
            if exploit.any():  # the stacks run every training seed at once
                m = None if mask is None else mask[rows][:, None]
                chosen = self.greedy(self.obs[rows][:, None], m)[:, 0]
                actions[rows[exploit]] = chosen[exploit]
        next_obs, r, terminated, truncated, info = self.env.step(actions)
        self.step += 1
        live = ~self.restarting[rows]
        next_mask = self._mask(info)
        self.buffer.push(
            live, self.obs[rows], actions[rows], r[rows], next_obs[rows],
            None if next_mask is None else next_mask[rows], terminated[rows], truncated[rows],
        )  # fmt: skip
        moved = rows[live]
        self.G[moved] += r[moved]
        self.length[moved] += 1
        ended = terminated | truncated
        for i in moved[ended[moved]]:
            self._end_episode(int(i), epsilon)
        self.restarting = ended
        self.obs, self.mask = next_obs, next_mask

    def _mask(self, info: dict[str, Any]) -> NDArray[np.bool_] | None:
        """The (N, A) actions a vector env's ``info`` allows, where masks are used."""
        if not self.config.use_action_mask:
            return None
        return action_mask(info, self.n, self.spec["n_actions"])

    def run(self) -> list[DQNResult]:
        """Collect, train and select until every seed has stopped (at the threshold,
        or at the step budget); each agent given its kept weights."""
        while self.rows.size:
            self.collect()
            self.train()
            self.select()
            if self.step % 1000 == 0:
                self.log.tick(self.step)
            if self.step >= self.steps:
                self.stop(np.arange(len(self.rows)))
        return self.finish()

    def _end_episode(self, i: int, epsilon: float) -> None:
        n_loss = self.loss_count[i]
        loss = float(self.loss_sum[i] / n_loss) if n_loss else float("nan")
        curves = self.curves[i]
        curves["returns"].append(float(self.G[i]))
        curves["lengths"].append(int(self.length[i]))
        curves["end_steps"].append(self.step)
        curves["losses"].append(loss)
        lr = self.config.lr_at(self.step, self.steps)
        self.log.episode(self.step, len(curves["returns"]), self.G[i], self.length[i], epsilon,
                         lr, loss)  # fmt: skip
        self.G[i], self.length[i], self.loss_sum[i], self.loss_count[i] = 0.0, 0, 0.0, 0

    # ---------------------------------------------------------------- training
    def train(self) -> None:
        """Every train_freq steps once learning has started: gradient_steps steps of
        every training seed, each on a minibatch of its own buffer."""
        c = self.config
        if not (self.step > c.learning_starts and self.step % c.train_freq == 0):
            return
        if self.buffer.size.min() == 0:  # nothing stored yet (a long n-step window)
            return
        lr = c.lr_at(self.step, self.steps)
        k = self.samples % SAMPLE_BLOCK
        if k == 0:
            for i in self.rows:
                self.uniforms[i] = self.replay_rngs[i].random(self.uniforms.shape[1:])
        self.samples += 1
        beta = c.beta_at(self.step, self.steps)
        for g in range(c.gradient_steps):
            u = self.uniforms[self.rows, k, :, g]
            if c.prioritized_replay:  # the same uniforms, stratified over the priorities
                idx, w = self.buffer.sample_prioritized(u, beta)
                weights = torch.from_numpy(w).to(self.device)
                loss = self.learner.step(self.buffer.batch(idx, self.device), lr, weights)
                assert self.learner.td_error is not None
                self.buffer.update_priorities(idx, self.learner.td_error)
            else:
                idx = self.buffer.sample(u)
                loss = self.learner.step(self.buffer.batch(idx, self.device), lr)
            self.loss_sum[self.rows] += loss.cpu().numpy()
            self.loss_count[self.rows] += 1

    def select(self) -> None:
        """Every select_every steps and at the last: each training seed's greedy
        episodes, its best weights kept; seeds at the reward threshold stop."""
        c = self.config
        if self.eval_env is None or not (
            self.step % c.select_every == 0 or self.step == self.steps
        ):
            return
        G, T = play_greedy(self.eval_env, self.eval_seeds, self.rows, self.n, self.greedy)
        stopping = []
        for j, i in enumerate(self.rows):
            mean = float(G[j].mean())
            self.eval_steps[i].append(self.step)
            self.eval_returns[i].append(mean)
            self.eval_episodes[i] += G.shape[1]
            self.eval_env_steps[i] += int(T[j].sum())
            if mean >= self.best_return[i]:  # among equal means the later one
                self.best_return[i], self.best_step[i] = mean, self.step
                self.best[i] = self.online.state_of(j)
            if self.threshold is not None and float(G[j].min()) >= self.threshold:
                self.reached[i] = True
                stopping.append(j)
        self.stop(np.array(stopping, np.int64))

    def stop(self, positions: NDArray[np.int64]) -> None:
        """Seeds at ``positions`` of the stacks are done: their last weights kept,
        dropped from the stacks (and so from every later step's cost)."""
        if positions.size == 0:
            return
        for j in positions:
            i = self.rows[j]
            self.final[i] = self.online.state_of(int(j))
            self.stop_step[i] = self.step
            self.stop_seconds[i] = time.perf_counter() - self.t0
        keep = np.setdiff1d(np.arange(len(self.rows)), positions)
        self.rows = self.rows[keep]
        if self.rows.size:
            self.learner.keep(torch.as_tensor(keep, device=self.device))
            self.buffer.keep(keep)

    # ---------------------------------------------------------------- the end
    def close(self) -> None:
        """The log and both vector envs closed."""
        self.log.close()
        self.env.close()
        if self.eval_env is not None:
            self.eval_env.close()

    def finish(self) -> list[DQNResult]:
        """Each seed's agent given its kept weights (its best evaluation's, else its
        last), and each seed's result."""
        results = []
        for i, agent in enumerate(self.agents):
            net = agent.build_network(self.spec, torch.Generator().manual_seed(0)).cpu()
            state = self.best[i] if self.best[i] is not None else self.final[i]
            assert state is not None
            net.load_state_dict(state)
            masks = None if self.mask_table is None else self.mask_table[i].copy()
            agent.adopt(net.to(self.device), dict(self.spec), seed=self.rs[i].seed,
                        env=(self.env_id, self.env_kwargs), mask_table=masks)  # fmt: skip
            results.append(self.result(i))
        return results

    def result(self, i: int) -> DQNResult:
        """What seed ``i`` did: its own curves, evaluations and stop."""
        curves = self.curves[i]
        return DQNResult(
            steps=int(self.stop_step[i]),
            episodes=len(curves["returns"]),
            seconds=float(self.stop_seconds[i]),
            seed=self.rs[i].seed,
            returns=np.array(curves["returns"], np.float64),
            lengths=np.array(curves["lengths"], np.int64),
            end_steps=np.array(curves["end_steps"], np.int64),
            losses=np.array(curves["losses"], np.float64),
            eval_steps=np.array(self.eval_steps[i], np.int64),
            eval_returns=np.array(self.eval_returns[i], np.float64),
            eval_episodes=int(self.eval_episodes[i]),
            eval_env_steps=int(self.eval_env_steps[i]),
            best_step=int(self.best_step[i]) if self.best[i] is not None else None,
            reached_threshold=bool(self.reached[i]),
        )


def stacked_greedy(
    net: StackedQNetwork, x: NDArray[Any], mask: NDArray[np.bool_] | None, device: torch.device
) -> NDArray[np.int64]:
    """Each stacked network's greedy actions for (N, B, ...) observations (among
    ``mask``'s, if given), in NumPy on the CPU (a tenth of torch's dispatch), shape (N, B).

    Examples
    --------
    >>> g = torch.Generator().manual_seed(0)
    >>> net = StackedQNetwork([QNetwork(2, 3, (4,), generator=g) for _ in range(2)])
    >>> x = np.zeros((2, 1, 2), np.float32)
    >>> only_1 = np.array([[[False, True, False]]] * 2)
    >>> stacked_greedy(net, x, only_1, torch.device("cpu")).tolist()
    [[1], [1]]
    """
    if device.type == "cpu":
        q_np = net.q_numpy(x)
        if mask is not None:
            q_np = np.where(mask, q_np, -np.inf)
        return q_np.argmax(axis=-1)
    with torch.inference_mode():
        q = net(torch.as_tensor(x, device=device))
        if mask is not None:
            q = q.masked_fill(~torch.as_tensor(mask, device=device), -torch.inf)
        return q.argmax(dim=-1).cpu().numpy()


def evaluate_batch(
    agents: Sequence[Any], env_id: str, env_kwargs: dict[str, Any], *, episodes: int, seed: int
) -> NDArray[np.float64]:
    """Each trained agent's greedy returns on ``episodes`` episodes, all played at once
    on one vector env (its copies reset from seeds derived from ``seed``).

    Parameters
    ----------
    agents : sequence of DQN
        Trained, of one network shape.
    env_id : str
        A Gymnasium id with a vector version.
    env_kwargs : dict
        Its keyword arguments.
    episodes : int
        Episodes of each agent.
    seed : int
        Where the episodes' start states come from.

    Returns
    -------
    ndarray of float64, shape (len(agents), episodes)

    Examples
    --------
    >>> from qlearn.agents.dqn import DQN
    >>> agents, _ = DQN(hidden=(8,), learning_starts=100).fit_many(
    ...     "CartPole-v1", seeds=[0, 1], steps=200)
    >>> evaluate_batch(agents, "CartPole-v1", {}, episodes=3, seed=0).shape
    (2, 3)
    """
    n = len(agents)
    net = StackedQNetwork([a.online for a in agents]).cpu()  # a copy: acting in NumPy
    use_mask = agents[0].config.use_action_mask
    venv = vector_env(env_id, env_kwargs, n * episodes)
    seeds = [
        int(np.random.SeedSequence([seed, i, k]).generate_state(1)[0])
        for i in range(n)
        for k in range(episodes)
    ]
    cpu = torch.device("cpu")

    def act(x: NDArray[Any], mask: NDArray[np.bool_] | None) -> NDArray[np.int64]:
        return stacked_greedy(net, x, mask if use_mask else None, cpu)

    try:
        G, _ = play_greedy(venv, seeds, np.arange(n), n, act)
    finally:
        venv.close()
    return G


def fit_batch(
    agents: Sequence[Any],
    env_id: str,
    env_kwargs: dict[str, Any],
    seeds: Any,
    *,
    steps: int,
    progress: bool | None = None,
    threads: int | None = None,
    vectorization: str | None = None,
) -> list[DQNResult]:
    """Train ``agents`` (DQNs of one config), agent ``i`` on seed ``seeds[i]``, as one
    batch; each agent is left with its kept weights, as its ``fit`` leaves it.

    Parameters
    ----------
    agents : sequence of DQN
        One a seed, all of the same config.
    env_id : str
        A Gymnasium id with a vector version (``vector.vector_env``).
    env_kwargs : dict
        Its keyword arguments.
    seeds : sequence of int
        Distinct and non-negative.
    steps : int
        Environment steps of each seed at most.
    progress : bool or None
        A bar: None for a batch past 20,000 seed-steps.
    threads : int or None
        torch threads for the run, put back after (None: torch's own setting,
        every core unless OMP_NUM_THREADS says fewer).
    vectorization : str or None
        ``vector.vector_env``'s mode: None for Gymnasium's NumPy vector env where there
        is one; "sync" for separate copies, each reset from its seed's own stream, so
        that a seed's numbers are its own whatever batch it is in.

    Returns
    -------
    list of DQNResult
        In the seeds' order.

    Raises
    ------
    UserError
        Bad seeds, agents of different configs, an env without a vector version, or
        more memory than the machine has.

    Examples
    --------
    >>> from qlearn.agents.dqn import DQN
    >>> agents = [DQN(hidden=(16,), learning_starts=100) for _ in range(2)]
    >>> results = fit_batch(agents, "CartPole-v1", {}, [0, 1], steps=400, progress=False)
    >>> [r.steps for r in results], agents[1].act(np.zeros(4, np.float32)) in (0, 1)
    ([400, 400], True)
    """
    seeds = seed_list(seeds)
    if len(agents) != len(seeds):
        raise UserError(f"{len(agents)} agents but {len(seeds)} seeds")
    if any(a.config != agents[0].config for a in agents):
        raise UserError("a batch trains agents of one config: group them by config first")
    run = BatchedTraining(
        agents, env_id, env_kwargs, seeds, steps=steps, progress=progress,
        vectorization=vectorization,
    )  # fmt: skip
    before = torch.get_num_threads()
    torch.set_num_threads(threads or torch.get_num_threads())
    try:
        return run.run()
    finally:
        run.close()
        torch.set_num_threads(before)
