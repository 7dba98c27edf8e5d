"""A sweep from spec to table: trials in batches on a backend, each batch's rows added
to ``DIR/results.csv`` atomically as it finishes (so a sweep stopped by Ctrl-C or kill
-9 loses at most the batches that were running), ``--resume`` running only the
trials the table lacks, and a summary per setting with bootstrap intervals."""

from __future__ import annotations

import csv
import io
import json
import os
import socket
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qlearn.errors import UserError, shown
from qlearn.io import atomic_write_bytes
from qlearn.progress import TrialBar
from qlearn.sweep.plots import curves as curves_figure
from qlearn.sweep.plots import heatmap
from qlearn.sweep.spec import SweepSpec, Trial, load_spec
from qlearn.sweep.trials import run_dqn, run_tabular, warm_up

METRICS = (
    "eval_mean_return",
    "eval_mean_steps",
    "optimality_gap",
    "policy_agreement",
    "episodes_to_agreement",
    "train_mean_return",
)
BATCH = 16  # tabular trials a task trains at once (a trial is milliseconds)


@dataclass(frozen=True)
class SweepResult:
    spec: SweepSpec
    rows: list[dict[str, Any]]  # one per trial: settings, seed, every metric
    curves: dict[str, list[float]]  # trial key -> its learning curve
    ran: int  # trials this call ran (the others were in the table already)
    folder: Path | None

    def summary(self) -> list[dict[str, Any]]:
        return summarize(self.spec, self.rows)


def columns(spec: SweepSpec) -> list[str]:
    return [*sorted({*spec.grid, *spec.fixed, *spec.random}), "seed", *METRICS]


def _cell(v: Any) -> str:
    if v is None:
        return ""
    return repr(v) if isinstance(v, float) else str(v)


def _write_table(path: Path, spec: SweepSpec, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = columns(spec)
    w.writerow(cols)
    for r in sorted(rows, key=lambda r: r["trial"]):
        w.writerow([_cell(r.get(c)) for c in cols])
    atomic_write_bytes(path, buf.getvalue().encode())


def _write_parquet(path: Path, rows: list[dict[str, Any]]) -> None:
    try:
        import pyarrow as pa  # optional: Parquet where pyarrow is installed
        import pyarrow.parquet as pq
    except ImportError:
        return
    table = pa.Table.from_pylist([{k: v for k, v in r.items() if k != "curve"} for r in rows])
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _key_of_row(spec: SweepSpec, row: dict[str, str]) -> str:
    settings = {}
    for k in sorted({*spec.grid, *spec.fixed, *spec.random}):
        settings[k] = row[k]
    return json.dumps({**settings, "seed": row["seed"]}, sort_keys=True, default=str)


def _key_str(trial: Trial) -> str:
    """The key a trial has once its row went through the CSV (every value a string)."""
    return json.dumps(
        {**{k: _cell(v) for k, v in trial.settings.items()}, "seed": str(trial.seed)},
        sort_keys=True,
    )


def _stored(folder: Path, spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """The rows of the folder's table, by the key their trial's CSV values make."""
    path = folder / "results.csv"
    if not path.exists():
        return {}
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != columns(spec):
                raise UserError(f"{path}: its columns are another sweep's; give another --out")
            stored = {}
            for r in reader:
                if None in r or None in r.values():  # more cells, or fewer, than columns
                    raise ValueError(f"line {reader.line_num} has not one cell per column")
                stored[_key_of_row(spec, r)] = _parse_row(spec, r)
            return stored
    except (UnicodeDecodeError, csv.Error, ValueError) as e:
        if isinstance(e, UserError):
            raise
        raise UserError(
            f"{path}: not this sweep's results table ({shown(str(e))}); give another --out"
        ) from None


def _stored_curves(folder: Path) -> dict[str, list[float]]:
    """The folder's curves.json: trial key -> its curve (a list of numbers)."""
    path = folder / "curves.json"
    if not path.exists():
        return {}
    try:
        curves = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise UserError(f"{path}: not this sweep's curves (not JSON: {e})") from None
    if not isinstance(curves, dict) or not all(
        isinstance(c, list) and all(isinstance(x, (int, float)) for x in c) for c in curves.values()
    ):
        raise UserError(f"{path}: not this sweep's curves (an object of lists of numbers)")
    return curves


def _parse_row(spec: SweepSpec, r: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in r.items():
        if k == "seed":
            out[k] = int(v)
        elif k in METRICS:
            out[k] = None if v == "" else (int(v) if k == "episodes_to_agreement" else float(v))
        else:  # a setting: the type it had before the CSV, so resumed rows match fresh ones
            out[k] = _typed(v)
    return out


def _batches(spec: SweepSpec, todo: list[Trial]) -> list[list[Trial]]:
    """Tabular trials in batches of BATCH; DQN trials one batch per setting (its seeds
    trained at once: ``trials.run_dqn``)."""
    if spec.is_dqn:
        by_setting: dict[str, list[Trial]] = {}
        for t in todo:
            by_setting.setdefault(json.dumps(t.settings, sort_keys=True), []).append(t)
        return list(by_setting.values())
    return [todo[i : i + BATCH] for i in range(0, len(todo), BATCH)]


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _stream(
    spec: SweepSpec, backend: str, address: str | None, batches: list[list[Trial]], n: int
) -> Iterator[list[dict[str, Any]]]:
    if not batches:
        return iter(())
    if backend == "ray":
        try:
            from qlearn.sweep.ray_backend import run_on_ray  # the ray extra's gate
        except ImportError as e:
            raise UserError(
                f"--backend ray needs the ray extra: pip install 'qlearn[ray]' ({e})"
            ) from None
        return run_on_ray(spec, batches, address, _run_batch)
    return _local(spec, batches, n)


def _run_batch(spec: SweepSpec, batch: list[Trial]) -> list[dict[str, Any]]:
    raw = run_dqn(spec, batch) if spec.is_dqn else run_tabular(spec, batch, workers=1)
    return [
        {**t.settings, "seed": t.seed, **m, "trial": t.index, "key": t.key}
        for t, m in zip(batch, raw, strict=True)
    ]


def _local(
    spec: SweepSpec, batches: list[list[Trial]], workers: int
) -> Iterator[list[dict[str, Any]]]:
    """A process a core, each running whole batches: a trial's measuring is NumPy that
    holds the GIL, so threads would share one core for it (measured: 1,000 Taxi trials
    in 28-33 s on 2 threads, 38 s on 1). One core: this process."""
    if workers == 1:
        for b in batches:
            yield _run_batch(spec, b)
        return
    if not spec.is_dqn and batches:  # load the model and the kernels once, before the
        warm_up(spec)  # processes fork, so that each starts with them in memory
    with ProcessPoolExecutor(workers) as pool:
        yield from pool.map(_run_batch, [spec] * len(batches), batches)


def sweep(
    spec: SweepSpec | str | os.PathLike[str],
    *,
    out: str | os.PathLike[str] | None = None,
    backend: str = "local",
    address: str | None = None,
    resume: bool = False,
    workers: int | None = None,
    progress: bool | None = None,
) -> SweepResult:
    """Run every trial of ``spec`` (a SweepSpec or a TOML file) and return the table.

    ``out`` is the folder for results.csv (and results.parquet with pyarrow),
    curves.json and summary.csv; a folder with another run's table is refused unless
    ``resume``, which runs only the trials the table lacks. ``backend`` "local" runs on
    this machine's cores, "ray" on a Ray cluster (``address``, or a local one started
    for the sweep). The same spec and seeds give the same numbers on both.

    Examples
    --------
    >>> from qlearn.sweep.spec import parse_spec
    >>> spec = parse_spec({"env": "taxi", "algo": "q", "episodes": 2000, "seeds": 2,
    ...                    "grid": {"alpha": [0.1, 0.5]}})
    >>> result = sweep(spec)
    >>> len(result.rows), result.ran, [s["alpha"] for s in result.summary()]
    (4, 4, [0.1, 0.5])
    """
    if not isinstance(spec, SweepSpec):
        spec = load_spec(Path(spec))
    if backend not in ("local", "ray"):
        raise UserError(f"backend must be 'local' or 'ray', got {backend!r}")
    if address is not None and backend != "ray":
        raise UserError("--address is for --backend ray")
    if address is not None:
        check_address(address)
    table = _Table(spec, None if out is None else Path(out), resume)
    n = workers or _cores()

    def execute(trials: list[Trial], label: str) -> None:
        table.execute(trials, label, progress, backend=backend, address=address, workers=n)

    if spec.search == "optuna":
        for trials, tell in _optuna_rounds(spec):
            execute(trials, f"optuna round of {len(trials):,} trials")
            tell(table.rows)
    else:
        trials = spec.trials()
        execute(trials, f"sweep of {len(trials):,} trials")
    return table.finish()


def check_address(address: str) -> None:
    """A UserError, at once, unless ``address`` is ``auto`` or HOST:PORT (``ray://``
    in front for Ray Client) where something answers: Ray itself retries a closed
    port for minutes, and names other addresses in its log while it does.

    Examples
    --------
    >>> check_address("banana")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --address must be HOST:PORT of a Ray head ...; got 'banana'
    """
    if address == "auto":
        return
    host, colon, port = address.removeprefix("ray://").rpartition(":")
    if not (colon and host and port.isdigit() and 0 < int(port) < 65536):
        raise UserError(
            "--address must be HOST:PORT of a Ray head (such as 10.0.0.5:6379), "
            f"ray://HOST:PORT or auto; got {shown(address)}"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_SECONDS).close()
    except OSError as e:
        raise UserError(f"no Ray cluster at {shown(address)}: {e.strerror or e}") from None


CONNECT_SECONDS = 5.0


def _optuna_rounds(spec: SweepSpec) -> Any:
    """Optuna's rounds of trials, each with its ``tell`` (the optuna extra's gate)."""
    try:
        from qlearn.sweep.search import optuna_rounds
    except ImportError as e:
        raise UserError(
            f"search = optuna needs optuna: pip install 'qlearn[optuna]' ({e})"
        ) from None
    return optuna_rounds(spec)


class _Table:
    """A sweep's table as it grows: the rows and curves so far, those a resumed run
    reuses, and their files, rewritten atomically after every batch."""

    def __init__(self, spec: SweepSpec, folder: Path | None, resume: bool) -> None:
        self.spec, self.folder = spec, folder
        self.stored: dict[str, dict[str, Any]] = {}
        self.curves: dict[str, list[float]] = {}
        self.rows: list[dict[str, Any]] = []
        self.ran = 0
        if folder is None:
            return
        if folder.exists() and not folder.is_dir():
            raise UserError(f"{folder} is not a folder")
        if (folder / "results.csv").exists() and not resume:
            raise UserError(f"{folder} holds a sweep's results: --resume continues it")
        if resume:
            self.stored, self.curves = _stored(folder, spec), _stored_curves(folder)

    def save(self) -> None:
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)  # at the first results, not before
        _write_table(self.folder / "results.csv", self.spec, self.rows)
        _write_parquet(self.folder / "results.parquet", self.rows)
        atomic_write_bytes(self.folder / "curves.json", json.dumps(self.curves).encode())

    def execute(
        self,
        trials: list[Trial],
        label: str,
        progress: bool | None,
        *,
        backend: str,
        address: str | None,
        workers: int,
    ) -> None:
        """Run the trials the table lacks, in batches; take the others from it."""
        todo = []
        for t in trials:
            old = self.stored.get(_key_str(t))
            if old is None:
                todo.append(t)
            else:
                self.rows.append({**old, "trial": t.index, "key": t.key})
        self.ran += len(todo)
        batches = _batches(self.spec, todo)
        with TrialBar(len(todo), progress, label) as bar:
            for part in _stream(self.spec, backend, address, batches, workers):
                for r in part:
                    self.curves[r["key"]] = r.pop("curve")
                self.rows.extend(part)
                self.save()
                bar.advance(len(part))

    def finish(self) -> SweepResult:
        """The table saved in trial order, its summary and pictures."""
        self.save()
        self.rows.sort(key=lambda r: r["trial"])
        result = SweepResult(self.spec, self.rows, self.curves, self.ran, self.folder)
        if self.folder is not None:
            _write_summary(self.folder / "summary.csv", self.spec, self.rows)
            _draw(result, self.folder)
        return result


def _draw(result: SweepResult, folder: Path) -> None:
    """heatmap.png (the first two settings of the grid; policy agreement, or the
    evaluation return without a model) and curves.png, where matplotlib is installed."""
    summary = result.summary()
    names = list(result.spec.grid)  # a heatmap needs a grid: drawn settings do not line up
    try:
        if len(names) >= 2:
            metric = (
                "policy_agreement"
                if summary[0]["policy_agreement"] is not None
                else "eval_mean_return"
            )
            heatmap(summary, names[0], names[1], metric, folder / "heatmap.png")
        curves_figure(result, folder / "curves.png")
    except UserError:  # no matplotlib: the table is the result, the pictures extras
        return


def bootstrap(
    values: Sequence[float], *, resamples: int = 2_000, seed: int = 0
) -> tuple[float, float]:
    """A 95% interval for the mean of ``values`` by the percentile bootstrap.

    Examples
    --------
    >>> low, high = bootstrap([1.0, 2.0, 3.0, 4.0])
    >>> 1.0 <= low < 2.5 < high <= 4.0
    True
    """
    x = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(len(x), size=(resamples, len(x)))].mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def summarize(spec: SweepSpec, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per setting of the grid: each metric's mean over seeds and its 95%
    bootstrap interval; ``best`` marks the setting of smallest optimality gap, ties
    going to the higher agreement (of highest evaluation return where the problem has
    no model)."""
    names = spec.varied
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(str(r[k]) for k in names), []).append(r)
    out = []
    for values, members in groups.items():
        s: dict[str, Any] = {k: _typed(v) for k, v in zip(names, values, strict=True)}
        s["seeds"] = len(members)
        for m in METRICS:
            xs = [r[m] for r in members if r[m] is not None]
            s[m] = float(np.mean(xs)) if xs else None
            s[m + "_low"], s[m + "_high"] = bootstrap(xs) if xs else (None, None)
        out.append(s)
    use_gap = any(s["optimality_gap"] is not None for s in out)

    def key(s: dict[str, Any]) -> tuple[float, float]:
        if use_gap:  # gaps equal to rounding are ties, which agreement breaks
            return round(s["optimality_gap"], 9), -(s["policy_agreement"] or 0.0)
        return -(s["eval_mean_return"] or -np.inf), 0.0

    best = min(out, key=key) if out else None
    for s in out:
        s["best"] = s is best
    return out


def _typed(v: str) -> Any:
    if v in ("True", "False"):
        return v == "True"
    try:
        return float(v) if "." in v or "e" in v else int(v)
    except ValueError:
        return v


def _write_summary(path: Path, spec: SweepSpec, rows: list[dict[str, Any]]) -> None:
    summary = summarize(spec, rows)
    if not summary:
        return
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(summary[0]), lineterminator="\n")
    w.writeheader()
    for s in summary:
        w.writerow({k: _cell(v) for k, v in s.items()})
    atomic_write_bytes(path, buf.getvalue().encode())
