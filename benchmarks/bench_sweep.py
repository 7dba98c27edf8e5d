"""The issue's sweep: 1,000 Taxi trials (10 alphas x 10 epsilons x 10 seeds, 100,000
episodes each), on 1 core and on every core, and on a local Ray cluster (its start-up
reported apart); the tables compared.

    python benchmarks/bench_sweep.py [--no-ray] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

from qlearn.sweep import parse_spec, sweep

SPEC = {
    "env": "taxi",
    "algo": "q",
    "episodes": 100_000,
    "seeds": 10,
    "grid": {
        "alpha": [round(0.02 * (i + 1), 2) for i in range(10)],
        "epsilon": [round(0.02 * (i + 1), 2) for i in range(10)],
    },
    "fixed": {"gamma": 0.6},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    spec = parse_spec(SPEC)
    cores = (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )
    report: dict[str, float | int | bool] = {"trials": len(spec.trials()), "cores": cores}
    t0 = time.perf_counter()
    one = sweep(spec, workers=1, progress=False)
    report["one_core_seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    every = sweep(spec, workers=cores, progress=False)
    report["all_cores_seconds"] = time.perf_counter() - t0
    report["speedup"] = report["one_core_seconds"] / report["all_cores_seconds"]
    report["same_table"] = one.rows == every.rows
    if not args.no_ray:
        import ray

        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        t0 = time.perf_counter()
        ray.init(num_cpus=cores, include_dashboard=False, log_to_driver=False)
        report["ray_start_seconds"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        remote = sweep(spec, backend="ray", progress=False)
        report["ray_seconds"] = time.perf_counter() - t0
        report["ray_same_table"] = remote.rows == every.rows
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        f"{report['trials']:,} Taxi trials: 1 core {report['one_core_seconds']:.1f} s, "
        f"{cores} cores {report['all_cores_seconds']:.1f} s ({report['speedup']:.2f}x), "
        f"same table: {report['same_table']}"
    )
    if not args.no_ray:
        print(
            f"Ray (local cluster, {cores} CPUs): start-up {report['ray_start_seconds']:.1f} s, "
            f"sweep {report['ray_seconds']:.1f} s, same table: {report['ray_same_table']}"
        )


if __name__ == "__main__":
    main()
