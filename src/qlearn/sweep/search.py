"""``search = "optuna"``: Optuna's TPE sampler chooses the settings, a batch at a time
(the optuna extra, imported here only). Each setting runs for every seed on the sweep's
backend; the mean of the chosen metric over the seeds is told back. With the sampler
seeded and the results the same on every backend, the same settings are chosen on
every backend."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from functools import partial
from typing import Any

import numpy as np
import optuna

from qlearn.sweep.spec import SweepSpec, Trial

optuna.logging.set_verbosity(optuna.logging.WARNING)


def _suggest(trial: optuna.trial.Trial, spec: SweepSpec) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, r in spec.random.items():
        if "choices" in r:
            out[name] = trial.suggest_categorical(name, r["choices"])
        elif r.get("integer"):
            out[name] = trial.suggest_int(
                name, int(r["low"]), int(r["high"]), log=bool(r.get("log"))
            )
        else:
            v = trial.suggest_float(name, float(r["low"]), float(r["high"]), log=bool(r.get("log")))
            out[name] = float(f"{v:.6g}")
    return out


def optuna_rounds(
    spec: SweepSpec,
) -> Iterator[tuple[list[Trial], Callable[[list[dict[str, Any]]], None]]]:
    """Rounds of trials: each round's settings (a batch of them, every seed), and the
    function that tells Optuna their results once they are in the rows."""
    o = spec.optuna
    study = optuna.create_study(
        direction=o["direction"], sampler=optuna.samplers.TPESampler(seed=o["seed"])
    )
    index, asked = 0, 0
    while asked < o["trials"]:
        batch = [study.ask() for _ in range(min(o["batch"], o["trials"] - asked))]
        asked += len(batch)
        settings = [{**spec.fixed, **_suggest(t, spec)} for t in batch]
        trials = []
        for s in settings:
            for seed in spec.seeds:
                trials.append(Trial(index, s, seed))
                index += 1

        tell = partial(_tell, study, o["metric"], batch, settings, {t.key for t in trials})
        yield trials, tell


def _tell(
    study: optuna.Study,
    metric: str,
    batch: list[optuna.trial.Trial],
    settings: list[dict[str, Any]],
    keys: set[str],
    rows: list[dict[str, Any]],
) -> None:
    """Tell each asked trial the mean of ``metric`` over its seeds' rows."""
    for t, s in zip(batch, settings, strict=True):
        values = [
            r[metric] for r in rows if r["key"] in keys and _same(r, s) and r[metric] is not None
        ]
        study.tell(t, float(np.mean(values)) if values else float("nan"))


def _same(row: dict[str, Any], settings: dict[str, Any]) -> bool:
    return all(str(row[k]) == str(v) for k, v in settings.items())
