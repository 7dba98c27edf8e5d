"""A sweep's specification, read from TOML: the environment, the algorithm, the settings
to vary (a grid), those to fix, the seeds and the budget; and the trials it expands to.

    env = "taxi"
    algo = "q"                 # any learner: q, sarsa, ..., dyna-q, linear-sarsa, dqn
    episodes = 100000          # tables and linear; dqn takes steps = ...
    seeds = 10                 # 0..9, or a list
    [grid]
    alpha = [0.05, 0.1, 0.2]
    epsilon = [0.05, 0.1]
    [fixed]
    gamma = 0.6
    [random]                   # optional: settings drawn at random, each for every seed
    samples = 20               # (and every point of the grid, if there is one)
    seed = 0                   # the draws' own seed
    [random.alpha]
    low = 0.01
    high = 0.5
    log = true                 # uniform in log space; integer = true rounds
    [random.hidden_units]      # or choices = [...]
    [metrics]
    eval_episodes = 100        # greedy episodes each trial is evaluated on
    agreement_level = 0.99     # optional: episodes until agreement first reaches it
    check_every = 1000         # ... checked this often (episodes)

algo is any learner of qlearn's (``qlearn.agents.registry``: the one-step rules,
n-step and traces, Dyna, the linear learners over tiles, dqn). A setting is any
field of its config that it reads (``Learner.settings``); a value may be a schedule
written as in the CLI ("linear:1:0.05:50000").
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from qlearn.agents.registry import Learner, learner, learners
from qlearn.envs.registry import resolve
from qlearn.errors import UserError, is_integer, is_real, shown
from qlearn.schedules import as_schedule

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

KEYS = {"env", "algo", "episodes", "steps", "seeds", "grid", "fixed", "metrics", "random",
        "search", "optuna"}  # fmt: skip
OPTUNA_KEYS = {"trials", "batch", "metric", "direction", "seed"}
OPTIMIZED = ("policy_agreement", "optimality_gap", "eval_mean_return", "train_mean_return")
RANGE_KEYS = {"low", "high", "log", "integer", "choices"}
METRIC_KEYS = {"eval_episodes", "agreement_level", "check_every"}
TRIALS_MOST = 1_000_000


@dataclass(frozen=True)
class Trial:
    """One run: its settings and its seed. ``key`` names it in the results table."""

    index: int
    settings: dict[str, Any]
    seed: int

    @property
    def key(self) -> str:
        return json.dumps({**self.settings, "seed": self.seed}, sort_keys=True, default=str)


@dataclass(frozen=True)
class SweepSpec:
    env: str
    algo: str
    budget: int  # episodes (tabular) or steps (dqn)
    seeds: tuple[int, ...]
    grid: dict[str, tuple[Any, ...]]
    fixed: dict[str, Any] = field(default_factory=dict)
    eval_episodes: int = 100
    agreement_level: float | None = None
    check_every: int = 1_000
    random: dict[str, dict[str, Any]] = field(default_factory=dict)
    samples: int = 0
    random_seed: int = 0
    search: str = "grid"  # or "optuna": [random]'s ranges are its search space
    optuna: dict[str, Any] = field(default_factory=dict)  # trials, batch, metric, direction, seed

    @property
    def varied(self) -> list[str]:
        """The settings a trial's row is told apart by: the grid's, then the drawn."""
        return [*self.grid, *self.random]

    def draws(self) -> list[dict[str, Any]]:
        """The random settings, ``samples`` of them, from their own seeded stream."""
        if not self.random:
            return [{}]
        rng = np.random.default_rng(self.random_seed)
        out = []
        for _ in range(self.samples):
            d: dict[str, Any] = {}
            for name, r in self.random.items():
                if "choices" in r:
                    d[name] = r["choices"][int(rng.integers(len(r["choices"])))]
                    continue
                lo, hi = float(r["low"]), float(r["high"])
                if r.get("log"):
                    v = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
                else:
                    v = float(rng.uniform(lo, hi))
                d[name] = int(round(v)) if r.get("integer") else float(f"{v:.6g}")
            out.append(d)
        return out

    @property
    def learner(self) -> Learner:
        """The learner the trials train (agents/registry.py)."""
        return learner(self.algo)

    @property
    def is_dqn(self) -> bool:
        return self.learner.family == "dqn"

    def trials(self) -> list[Trial]:
        """Every combination of the grid, for every seed, in a stable order."""
        names = list(self.grid)
        out: list[Trial] = []
        draws = self.draws()
        for values in itertools.product(*(self.grid[n] for n in names)):
            for drawn in draws:
                settings = {**self.fixed, **dict(zip(names, values, strict=True)), **drawn}
                for seed in self.seeds:
                    out.append(Trial(len(out), settings, seed))
        return out

    def config(self, settings: dict[str, Any]) -> Any:
        """The algorithm's config with these settings (schedules parsed)."""
        values = {k: _value(k, v) for k, v in settings.items()}
        try:
            return self.learner.config_class(**values)
        except TypeError as e:
            raise UserError(f"sweep: {e}") from None


def _value(name: str, v: Any) -> Any:
    if isinstance(v, str) and ":" in v:
        return as_schedule(v)
    if isinstance(v, list):
        return tuple(v)  # hidden = [64, 64]
    return v


def _whole(key: str, v: Any, low: int = 1) -> int:
    if not is_integer(v) or v < low:
        raise UserError(f"{key} must be a whole number >= {low}, got {shown(v)}")
    return v


def parse_spec(data: dict[str, Any]) -> SweepSpec:
    """A SweepSpec from a parsed TOML table, every key checked.

    Examples
    --------
    >>> spec = parse_spec({"env": "taxi", "algo": "q", "episodes": 1000, "seeds": 2,
    ...                    "grid": {"alpha": [0.1, 0.2]}, "fixed": {"gamma": 0.6}})
    >>> len(spec.trials()), spec.trials()[1].settings, spec.trials()[1].seed
    (4, {'gamma': 0.6, 'alpha': 0.1}, 1)
    """
    unknown = set(data) - KEYS
    if unknown:
        raise UserError(
            f"unknown key {shown(sorted(unknown)[0])} in the spec; valid: {', '.join(sorted(KEYS))}"
        )
    algo, budget = _algo_and_budget(data)
    seeds = _seeds(data.get("seeds", 1))
    valid = set(learner(algo).settings())
    grid, fixed = _grid_and_fixed(data, valid, algo)
    search = data.get("search", "grid")
    if search not in ("grid", "optuna"):
        raise UserError(f"search must be 'grid' or 'optuna', got {shown(search)}")
    optuna = _optuna(data.get("optuna"), search)
    if search == "optuna":
        data = _optuna_space(data, grid)
    random, samples, random_seed = _random(data.get("random"), valid, grid, fixed, algo)
    metrics, level = _metrics(data.get("metrics", {}))
    if level is not None and not learner(algo).table:
        raise UserError(
            f"[metrics] agreement_level is for a table's trials (checked against the plan "
            f"every check_every episodes), not {algo}'s"
        )
    spec = SweepSpec(
        data["env"],
        algo,
        budget,
        seeds,
        {k: tuple(v) for k, v in grid.items()},
        dict(fixed),
        _whole("[metrics] eval_episodes", metrics.get("eval_episodes", 100)),
        level,
        _whole("[metrics] check_every", metrics.get("check_every", 1_000)),
        random,
        samples,
        random_seed,
        search,
        optuna,
    )
    _check_settings(spec)
    return spec


def _algo_and_budget(data: dict[str, Any]) -> tuple[str, int]:
    """env and algo as strings, and the budget the algo counts (episodes, or steps)."""
    for key in ("env", "algo"):
        if not isinstance(data.get(key), str):
            raise UserError(f'the spec needs {key} = "..." (a string)')
    env_id = resolve(data["env"])  # known, or refused now (not in every trial)
    algo = data["algo"]
    names = [x.name for x in learners()]
    if algo not in names:
        raise UserError(f"algo {shown(algo)} is unknown; valid: {', '.join(names)}")
    made = gym.make(env_id)  # its spaces the learner's, or refused before any trial
    try:
        learner(algo).check_spaces(made)
    finally:
        made.close()
    budget_key = learner(algo).budget
    other = "episodes" if budget_key == "steps" else "steps"
    if other in data:
        raise UserError(f"{other} is not a budget of {algo}: give {budget_key}")
    if budget_key not in data:
        raise UserError(f"the spec needs {budget_key} = N")
    return algo, _whole(budget_key, data[budget_key])


SEED_MOST = 2**63 - 1  # a seed is a column of int64 in the results table


def _seeds(raw: Any) -> tuple[int, ...]:
    """seeds = N (0..N-1) or a list of distinct whole numbers in 0..SEED_MOST."""
    if isinstance(raw, list):
        if len(raw) > TRIALS_MOST:
            raise UserError(f"seeds lists {len(raw):,} seeds: more trials than {TRIALS_MOST:,}")
        seeds = tuple(_whole("seeds", s, 0) for s in raw)
        if not seeds or len(set(seeds)) != len(seeds):
            raise UserError("seeds must be a non-empty list of distinct whole numbers")
        too_big = [s for s in seeds if s > SEED_MOST]
        if too_big:
            raise UserError(f"seeds must be in 0..2**63-1, got {too_big[0]}")
        return seeds
    n = _whole("seeds", raw)
    if n > TRIALS_MOST:
        raise UserError(f"seeds = {n:,} makes more trials than {TRIALS_MOST:,}")
    return tuple(range(n))


def _grid_and_fixed(
    data: dict[str, Any], valid: set[str], algo: str
) -> tuple[dict[str, Any], dict[str, Any]]:
    """[grid] (non-empty lists) and [fixed], each key a setting of algo, none in both."""
    grid, fixed = data.get("grid", {}), data.get("fixed", {})
    for name, table in (("grid", grid), ("fixed", fixed)):
        if not isinstance(table, dict):
            raise UserError(f"[{name}] must be a table of settings")
        for key in table:
            if key not in valid:
                raise UserError(
                    f"[{name}] {key}: not a setting of {algo}; valid: {', '.join(sorted(valid))}"
                )
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise UserError(f"[grid] {key} must be a non-empty list of values")
        if key in fixed:
            raise UserError(f"{key} is in both [grid] and [fixed]")
    return grid, fixed


def _optuna_space(data: dict[str, Any], grid: dict[str, Any]) -> dict[str, Any]:
    """search = optuna: its space is [random]'s ranges (one sample a trial by default)."""
    if grid:
        raise UserError("search = optuna draws from [random]'s ranges: give no [grid]")
    table = dict(data.get("random") or {})
    if not table or set(table) <= {"samples", "seed"}:
        raise UserError("search = optuna needs its search space as [random.NAME] ranges")
    table.setdefault("samples", 1)
    return {**data, "random": table}


def _metrics(metrics: Any) -> tuple[dict[str, Any], float | None]:
    """[metrics], and its agreement_level in (0, 1] where given."""
    if not isinstance(metrics, dict) or set(metrics) - METRIC_KEYS:
        raise UserError(f"[metrics] takes only {', '.join(sorted(METRIC_KEYS))}")
    level = metrics.get("agreement_level")
    if level is not None and not (isinstance(level, (int, float)) and 0 < level <= 1):
        raise UserError(f"[metrics] agreement_level must be in (0, 1], got {shown(level)}")
    return metrics, None if level is None else float(level)


def _check_settings(spec: SweepSpec) -> None:
    """No more than TRIALS_MOST trials, and every setting the sweep will use a valid
    value now, not mid-sweep: the grid's corners, each grid value, each draw."""
    grid, fixed = spec.grid, spec.fixed
    n = len(spec.seeds) * max(1, spec.samples)
    for v in grid.values():
        n *= len(v)
    if n > TRIALS_MOST:
        raise UserError(f"the spec makes {n:,} trials, more than {TRIALS_MOST:,}")
    first = {k: vs[0] for k, vs in grid.items()}
    for key, values in grid.items():
        for v in values:
            _config_of(spec, {**fixed, **first, key: v}, f"[grid] {key} = {shown(v)}")
    spec.config({**fixed, **{k: v[-1] for k, v in grid.items()}})
    for drawn in spec.draws():
        try:
            spec.config({**fixed, **first, **drawn})
        except UserError:  # name the range as written, of the first setting at fault
            for name, r in spec.random.items():
                written = (
                    f"choices = {shown(r['choices'])}" if "choices" in r
                    else f"low = {r['low']}, high = {r['high']}"
                )  # fmt: skip
                _config_of(
                    spec, {**fixed, **first, name: drawn[name]}, f"[random.{name}] {written}"
                )
            raise


def _config_of(spec: SweepSpec, settings: dict[str, Any], where: str) -> None:
    try:
        spec.config(settings)
    except UserError as e:
        raise UserError(f"{where}: {str(e).removeprefix('sweep: ')}") from None


def _optuna(table: Any, search: str) -> dict[str, Any]:
    if table is None:
        table = {}
    if table and search != "optuna":
        raise UserError('[optuna] is for search = "optuna"')
    if not isinstance(table, dict) or set(table) - OPTUNA_KEYS:
        raise UserError(f"[optuna] takes only {', '.join(sorted(OPTUNA_KEYS))}")
    metric = table.get("metric", "policy_agreement")
    if metric not in OPTIMIZED:
        raise UserError(
            f"[optuna] metric must be one of {', '.join(OPTIMIZED)}, got {shown(metric)}"
        )
    direction = table.get("direction", "minimize" if metric == "optimality_gap" else "maximize")
    if direction not in ("minimize", "maximize"):
        raise UserError(f"[optuna] direction must be minimize or maximize, got {shown(direction)}")
    trials = _whole("[optuna] trials", table.get("trials", 20))
    if trials > TRIALS_MOST:
        raise UserError(f"[optuna] trials = {trials:,} is more than {TRIALS_MOST:,}")
    return {
        "trials": trials,
        "batch": _whole("[optuna] batch", table.get("batch", 4)),
        "metric": metric,
        "direction": direction,
        "seed": _whole("[optuna] seed", table.get("seed", 0), 0),
    }


def _random(
    table: Any, valid: set[str], grid: dict[str, Any], fixed: dict[str, Any], algo: str
) -> tuple[dict[str, dict[str, Any]], int, int]:
    if table is None:
        return {}, 0, 0
    if not isinstance(table, dict):
        raise UserError("[random] must be a table")
    samples = _whole("[random] samples", table.get("samples"))
    seed = _whole("[random] seed", table.get("seed", 0), 0)
    ranges = {k: v for k, v in table.items() if k not in ("samples", "seed")}
    if not ranges:
        raise UserError("[random] needs at least one setting to draw ([random.NAME])")
    for name, r in ranges.items():
        if name not in valid:
            raise UserError(
                f"[random] {name}: not a setting of {algo}; valid: {', '.join(sorted(valid))}"
            )
        if name in grid or name in fixed:
            raise UserError(f"{name} is drawn in [random] and also in [grid] or [fixed]")
        if not isinstance(r, dict) or set(r) - RANGE_KEYS:
            raise UserError(f"[random.{name}] takes low, high, log, integer, or choices")
        if "choices" in r:
            if not isinstance(r["choices"], list) or not r["choices"]:
                raise UserError(f"[random.{name}] choices must be a non-empty list")
            continue
        bounds = (r.get("low"), r.get("high"))
        if not all(is_real(x) for x in bounds):
            raise UserError(f"[random.{name}] needs low and high numbers, or choices")
        lo, hi = float(bounds[0]), float(bounds[1])  # type: ignore[arg-type]
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise UserError(f"[random.{name}] needs finite low and high, got {lo} and {hi}")
        if not lo < hi or (r.get("log") and lo <= 0):
            raise UserError(f"[random.{name}] needs low < high (and low > 0 with log)")
    return ranges, samples, seed


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a TOML sweep spec."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise UserError(f"{path}: not TOML ({e})") from None
    except RecursionError:
        raise UserError(f"{path}: not a sweep spec (tables or lists nested too deep)") from None
    return parse_spec(data)
