"""Training runs the page watches: any table learner of qlearn's (the one-step rules,
n-step and traces, Dyna: ``agents.registry``) on one of qlearn's problems,
run in pieces (each piece continues the last, so the table is fit's, bit for bit),
with the planned optimum beside it and the certificate after each piece (and, for
Dyna-Q, the optimum of the model it has learned, certified on the true one)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from qlearn.agents.config import TabularConfig
from qlearn.agents.dyna import DynaAgent
from qlearn.agents.registry import TABLE_FAMILIES, learner, learners
from qlearn.agents.tabular import TabularAgent, TrainingRun
from qlearn.apps.factory import factory_mdp
from qlearn.apps.traffic import Intersection
from qlearn.envs.adapters import from_gymnasium
from qlearn.envs.grids import grid_of
from qlearn.envs.registry import recommended
from qlearn.errors import UserError
from qlearn.evaluate import optimality
from qlearn.kernels.traces import TRACE_FLOOR
from qlearn.mdp import FiniteMDP
from qlearn.planning import PlanResult, value_iteration
from qlearn.schedules import Schedule

PROBLEMS = ("factory", "slipgrid", "frozenlake", "cliffwalking", "taxi", "traffic", "dynamaze")
RULES = tuple(x.name for x in learners(*TABLE_FAMILIES))  # every learner with a table
MOST_PLANNING_STEPS = 200  # the slider's end: 200 updates a step keep a piece quick
DEFAULT_PLANNING_STEPS = 5
# The options the page sets, each for the learners that read it (the registry's):
# its bounds, and whether it is a whole number. (trace and model keep their defaults.)
OPTIONS: dict[str, tuple[float, float, bool]] = {
    "planning_steps": (0, MOST_PLANNING_STEPS, True),
    "n": (1, 100, True),
    "lam": (0.0, 1.0, False),
    "target_epsilon": (0.0, 1.0, False),
    "kappa": (0.0, 1.0, False),
    "theta": (0.0, 1e6, False),
}
CURVE_POINTS = 2_000  # a run's learning curve keeps at most this many points
STEPS_PER_REQUEST = 20_000_000  # the most steps' worth of episodes one request may ask for


@lru_cache(maxsize=len(PROBLEMS))
def problem(name: str) -> FiniteMDP:
    """The model of one of the page's problems (built once per process)."""
    if name == "factory":
        return factory_mdp("L9")
    if name == "traffic":
        return Intersection(queue_cap=8).mdp(env_id="qlearn/Traffic-v0")
    if name in PROBLEMS:
        return from_gymnasium(name)
    raise UserError(f"unknown problem {name!r}; valid: {', '.join(PROBLEMS)}")


def most_episodes(name: str) -> int:
    """The episodes of ``name`` one request may train: about 20 million steps' worth, an
    episode counted at its time limit (1,000 steps where it has none)."""
    return max(1, STEPS_PER_REQUEST // (problem(name).max_steps or 1_000))


def step_work(settings: dict[str, Any], mdp: FiniteMDP) -> int:
    """What one step of a learner with these settings costs, in one-step updates, at
    most: the planning updates after it, the n rewards of an n-step return, the traces
    it updates (a trace lives until (gamma lambda)^k falls under ``TRACE_FLOOR``, and
    there are at most as many as state-action pairs).

    Examples
    --------
    >>> mdp = problem("frozenlake")
    >>> step_work({"gamma": 0.9}, mdp), step_work({"gamma": 0.9, "planning_steps": 5}, mdp)
    (1, 6)
    >>> step_work({"gamma": 0.99, "lam": 0.9}, mdp), step_work({"gamma": 0.99, "lam": 0.0}, mdp)
    (64, 1)
    """
    work = (1 + int(settings.get("planning_steps", 0))) * int(settings.get("n", 1))
    lam = settings.get("lam")
    if lam is not None:
        decay = float(settings["gamma"]) * float(lam)
        pairs = mdp.n_states * mdp.n_actions
        if decay <= 0:
            lives = 1  # lambda 0: the one-step update
        elif decay >= 1:
            lives = pairs
        else:
            lives = math.ceil(math.log(TRACE_FLOOR) / math.log(decay))
        work *= max(1, min(pairs, lives))
    if "theta" in settings:  # prioritized sweeping queues the predecessors of each update
        work *= 1 + most_predecessors(mdp)
    return work


def most_predecessors(mdp: FiniteMDP) -> int:
    """The most state-action pairs that can lead into one state: what one update of
    prioritized sweeping may put on its queue.

    Examples
    --------
    >>> most_predecessors(problem("taxi")), most_predecessors(problem("frozenlake"))
    (6, 16)
    """
    s, a, k = np.nonzero(mdp.prob > 0)
    into = mdp.next_state[s, a, k].astype(np.int64)
    links = np.unique((s * mdp.n_actions + a) * mdp.n_states + into)
    return int(np.bincount(links % mdp.n_states, minlength=mdp.n_states).max())


def defaults(name: str) -> dict[str, float]:
    """alpha, gamma and epsilon the page starts with: the problem's recommended values
    (where it recommends a schedule, alpha's start and epsilon 0.1), else the seminar's."""
    out = {"alpha": 0.1, "gamma": 0.9, "epsilon": 0.1}
    if name == "factory":
        return {"alpha": 0.9, "gamma": 0.75, "epsilon": 1.0}
    for key, value in recommended(problem(name).env_id).items():
        if isinstance(value, Schedule):  # the page runs constants: alpha's start, a little
            value = value.start if key == "alpha" else 0.1  # exploration for epsilon
        out[key] = float(value)
    return out


# The most outcome reads one request's planning may make (value iteration's sweeps
# times the model's outcomes): about 3 s of one core here. A gamma near 1 needs many
# sweeps (about ln(tol (1 - gamma)) / ln(gamma)); past the bound it is refused.
PLAN_READS_MOST = 3_000_000_000
PLAN_TOL = 1e-10


def sweeps_needed(gamma: float, tol: float = PLAN_TOL) -> float:
    """The sweeps value iteration needs to bring V within ``tol`` of V* (relative).

    Examples
    --------
    >>> round(sweeps_needed(0.9)), round(sweeps_needed(0.999))
    (247, 30611)
    """
    if gamma < 1e-9:
        return 1.0
    if gamma >= 1.0:
        return float("inf")
    return max(1.0, np.log(tol * (1.0 - gamma) / 2.0) / np.log(gamma))


def most_gamma(name: str) -> float:
    """The largest gamma (to 4 decimals) whose planning on ``name`` stays in the bound."""
    reads = int(np.count_nonzero(problem(name).prob))
    gamma = 0.9999
    while gamma > 0.9 and sweeps_needed(gamma) * reads > PLAN_READS_MOST:
        gamma = round(gamma - 0.0001, 4)
    return gamma


def check_gamma(name: str, gamma: float) -> None:
    """A UserError where planning ``name`` at ``gamma`` is past one request's bound."""
    reads = int(np.count_nonzero(problem(name).prob))
    if sweeps_needed(gamma) * reads > PLAN_READS_MOST:
        raise UserError(
            f"gamma {gamma} on {name} needs more planning than one request may do "
            f"(about {sweeps_needed(gamma) * reads / 1e9:,.0f} billion outcome reads); "
            f"at most {most_gamma(name)} here"
        )


@lru_cache(maxsize=64)
def _plan(name: str, gamma: float) -> PlanResult:
    check_gamma(name, gamma)
    return value_iteration(problem(name), gamma, tol=PLAN_TOL, progress=False)


@dataclass
class Run:
    """A training run and its learning curve (mean return of each piece)."""

    name: str
    rule: str
    settings: dict[str, float]
    seed: int
    agent: TabularAgent
    training: TrainingRun
    steps: int = 0
    curve: list[tuple[int, float]] = field(default_factory=list)
    last: dict[str, Any] | None = None  # the last single update, for the page
    partial: float = 0.0  # the return so far of an episode single updates began

    @cached_property
    def most_episodes(self) -> int:
        """The episodes one request may train this run: ``most_episodes`` of its problem
        over what a step of its learner costs (``step_work``; both fixed for a run, so
        found once: the predecessor count reads every outcome of the model)."""
        return max(1, most_episodes(self.name) // step_work(self.settings, self.training.problem))

    def train(self, episodes: int) -> None:
        most = self.most_episodes
        if episodes > most:
            raise UserError(
                f"{episodes:,} episodes of {self.name} are more than one request may ask "
                f"for; at most {max(1, most):,}"
            )
        mid = self.training.midway
        result = self.training.run(episodes)
        self.steps += result.steps
        self.curve.append((self.training.done, float(np.mean(result.returns))))
        self.partial = 0.0 if mid else self.partial
        if len(self.curve) > CURVE_POINTS:  # keep every other point of the older half
            half = len(self.curve) // 2
            self.curve = self.curve[:half:2] + self.curve[half:]

    def step(self) -> None:
        """One TD update (``TrainingRun.step``)."""
        u = self.training.step()
        self.steps += 1
        self.partial += u.r
        names = problem(self.name).action_names
        self.last = {**u._asdict(), "action": names[u.a] if names else str(u.a)}
        if u.terminated or u.truncated:
            self.curve.append((self.training.done, self.partial))
            self.partial = 0.0

    def model_fields(self) -> dict[str, Any]:
        """Dyna-Q's: the learned model's optimal policy and its certificate on the true
        model (None before the first real step)."""
        agent = self.agent
        if not isinstance(agent, DynaAgent):
            return {}
        fields: dict[str, Any] = {"model_greedy": None, "model_gap": None, "model_agreement": None}
        if agent.learned is not None and agent.learned.counters[4] > 0:
            cert = agent.model_optimality(problem(self.name))
            fields["model_greedy"] = agent.model_policy().tolist()
            fields["model_gap"] = _number(cert.gap)
            fields["model_agreement"] = _number(cert.agreement)
        fields["updates"] = agent.updates
        return fields

    def progress(self) -> dict[str, Any]:
        """What a stream's event between whole states carries: the counts and the curve
        (``partial``: the tables, policies and certificate are those of the last whole
        state)."""
        return {
            "partial": True,
            "episodes": self.training.done,
            "steps": self.steps,
            "curve": [[e, _number(r)] for e, r in self.curve],
            "midway": self.training.midway,
        }

    def state(self) -> dict[str, Any]:
        mdp = problem(self.name)
        gamma = self.settings["gamma"]
        plan = _plan(self.name, gamma)
        q = self.agent.q
        greedy = self.agent.policy()
        cert = optimality(mdp, greedy, gamma=gamma, plan=plan) if self.training.done else None
        optimal = plan.optimal_actions()
        wrong = ~optimal[np.arange(mdp.n_states), greedy] & mdp.reachable()
        grid = grid_of(mdp.env_id, mdp.env_kwargs)
        return {
            "problem": self.name,
            "rule": self.rule,
            **self.settings,
            "seed": self.seed,
            "most_episodes": self.most_episodes,
            "episodes": self.training.done,
            "steps": self.steps,
            "q": _finite(q),
            "greedy": greedy.tolist(),
            "planned": plan.policy.tolist(),
            "planned_q": _finite(plan.Q),
            "optimal_actions": optimal.tolist(),
            "disagreements": np.flatnonzero(wrong).tolist(),
            "gap": None if cert is None else _number(cert.gap),
            "agreement": None if cert is None else _number(cert.agreement),
            "curve": [[e, _number(r)] for e, r in self.curve],
            "last_update": self.last,
            "midway": self.training.midway,
            "grid": None if grid is None else {"cells": list(grid.cells), "moves": grid.moves},
            "state_names": list(mdp.state_names)
            if mdp.state_names and mdp.n_states <= 100
            else None,
            "action_names": list(mdp.action_names) if mdp.action_names else None,
            **self.model_fields(),
        }


def _number(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _finite(a: np.ndarray) -> list[list[float | None]]:
    return [[_number(v) for v in row] for row in np.asarray(a, dtype=np.float64)]


def page_learners() -> list[dict[str, Any]]:
    """The learners the page offers, each with the options it sets (``OPTIONS``).

    Examples
    --------
    >>> [x for x in page_learners() if x["name"] == "tree-backup"][0]["options"]
    ['n', 'target_epsilon']
    """
    return [
        {"name": x.name, "family": x.family, "options": [o for o in x.options if o in OPTIONS]}
        for x in learners(*TABLE_FAMILIES)
    ]


def start_run(name: str, rule: str, settings: dict[str, float | None], seed: int) -> Run:
    """A run of ``rule`` (any table learner) on problem ``name``; settings left None
    take the defaults (``planning_steps``: 5 here), and an option the rule does not
    read is refused, naming those that do.

    Examples
    --------
    >>> run = start_run("dynamaze", "dyna-q", {"planning_steps": 10}, 0)
    >>> run.settings["planning_steps"], run.training.done
    (10, 0)
    >>> start_run("taxi", "tree-backup", {"n": 3}, 0).settings["n"]
    3
    """
    mdp = problem(name)
    if rule not in RULES:
        raise UserError(f"unknown rule {rule!r}; valid: {', '.join(RULES)}")
    entry = learner(rule)
    options: dict[str, float] = {}
    for key in OPTIONS:
        value = settings.pop(key, None)
        if value is not None:
            options[key] = value
    for key in options:
        if key not in entry.options:
            readers = [x.name for x in learners(*TABLE_FAMILIES) if key in x.options]
            raise UserError(f"{key} is for {', '.join(readers)}, not {rule}")
    if "planning_steps" in entry.options:
        options.setdefault("planning_steps", DEFAULT_PLANNING_STEPS)
    for key, value in options.items():
        low, high, whole = OPTIONS[key]
        if not low <= float(value) <= high or (whole and float(value) != int(value)):
            kind = "a whole number" if whole else "a number"
            raise UserError(f"{key} must be {kind} in [{low:g}, {high:g}], got {value}")
        options[key] = int(value) if whole else float(value)
    chosen: dict[str, Any] = defaults(name)
    chosen.update({k: float(v) for k, v in settings.items() if v is not None})
    check_gamma(name, chosen["gamma"])
    config = TabularConfig(alpha=chosen["alpha"], gamma=chosen["gamma"], epsilon=chosen["epsilon"])
    learner_config = entry.config_class(**vars_of(config), **options)
    # the run's settings show every option the learner reads, the defaults too
    chosen.update({k: getattr(learner_config, k) for k in entry.options if k in OPTIONS})
    agent: TabularAgent = entry.load()(learner_config)
    return Run(name, rule, chosen, seed, agent, TrainingRun(agent, mdp, seed=seed))


def vars_of(config: TabularConfig) -> dict[str, Any]:
    """A TabularConfig's fields as keywords.

    Examples
    --------
    >>> vars_of(TabularConfig())["gamma"]
    0.6
    """
    return {f: getattr(config, f) for f in ("alpha", "gamma", "epsilon", "penalty_threshold")}
