"""qlearn's DQN beside Stable-Baselines3's on CartPole-v1, on seeds tuning never saw.

    python benchmarks/bench_dqn_cartpole.py [--first-seed 1000] [--seeds 20] [--json out.json]
    python benchmarks/bench_dqn_cartpole.py --seeds 20 --no-sb3       # qlearn alone
    python benchmarks/bench_dqn_cartpole.py --batched                 # + the seeds as one batch
    python benchmarks/bench_dqn_cartpole.py --scaling 1,4,20,64       # steps/s against N
    python benchmarks/bench_dqn_cartpole.py --same-learner            # alone vs batched, 0-39
    python benchmarks/bench_dqn_cartpole.py --seams                   # PER and dueling on/off

The protocol. qlearn's defaults (``DQNConfig()``) were chosen by measurement on
seeds 0-39 only (the tuning seeds); this report runs on seeds from 1000 on, which
no choice looked at. Stable-Baselines3 runs with rl-baselines3-zoo's CartPole-v1
hyperparameters. Both get 50,000 environment steps at most, one torch thread, and
the same test: the mean return of 100 greedy episodes on env seeds of their own
(10,000 + seed); solved means at least 475. Runs alternate, one at a time, and each
run's wall time includes everything its fit does. qlearn's evaluation episodes
during training (config.eval_every) are counted apart from its training steps.
stable-baselines3 is needed for this script only: pip install 'qlearn[bench]'.

``--batched`` also trains the same seeds as one batch (``DQN.fit_many``, every core),
before the alternating runs, judged by the same test; its wall time is the whole
batch's, set beside the sum of the sequential runs'. ``--scaling`` measures training
throughput alone (selection and early stop off, ``--scaling-steps`` steps a seed):
qlearn's batch of N seeds, and N Stable-Baselines3 processes (every core) with
qlearn's own hyperparameters (the same network, buffer, training rounds and n-step
returns; SB3's DQN is not Double DQN), steps per second per seed and in total.
``--seams`` trains the held-out seeds as one batch four times: the defaults,
prioritized replay, dueling heads, and both (one config field each, nothing else
changed), each judged by the same test, side by side (solved, median return, time).
``--same-learner`` trains seeds 0-39 (the tuning seeds: this is no claim of quality)
alone and as one batch and compares the two as samples: solved shares by Fisher's
exact test, final returns by Mann-Whitney and Kolmogorov-Smirnov (scipy).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from qlearn.agents.dqn import DQN
from qlearn.evaluate import evaluate_live

# rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1
ZOO = dict(
    learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1000,
    gamma=0.99, target_update_interval=10, train_freq=256, gradient_steps=128,
    exploration_fraction=0.16, exploration_final_eps=0.04,
    policy_kwargs=dict(net_arch=[256, 256]),
)  # fmt: skip
SOLVED = 475.0
TUNING_SEEDS = range(0, 40)  # what the defaults were chosen on; never reported here


def run_sb3(seed: int, steps: int) -> dict[str, float]:
    from stable_baselines3 import DQN as SB3DQN

    env = gym.make("CartPole-v1")
    t0 = time.perf_counter()
    model = SB3DQN("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ZOO)
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - t0
    act = lambda obs, info: int(model.predict(obs, deterministic=True)[0])  # noqa: E731
    report = evaluate_live(act, gym.make("CartPole-v1"), episodes=100, seed=10_000 + seed)
    return {"seconds": seconds, "mean_return": report.mean_return, "steps": steps}


def run_qlearn(seed: int, steps: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    agent = DQN()
    result = agent.fit("CartPole-v1", steps=steps, seed=seed, progress=False)
    seconds = time.perf_counter() - t0
    report = agent.evaluate("CartPole-v1", episodes=100, seed=10_000 + seed)
    return {
        "seconds": seconds,
        "mean_return": report.mean_return,
        "steps": result.steps,
        "eval_episodes": result.eval_episodes,
        "eval_env_steps": result.eval_env_steps,
        "best_step": result.best_step,
        "reached_threshold": result.reached_threshold,
    }


def run_batched(seeds: range, steps: int, **config: Any) -> dict[str, Any]:
    """The seeds as one batch on every core, each judged as run_qlearn judges one."""
    t0 = time.perf_counter()
    agents, results = DQN(**config).fit_many(
        "CartPole-v1", seeds=seeds, steps=steps, progress=False
    )
    seconds = time.perf_counter() - t0
    runs = []
    for seed, agent, result in zip(seeds, agents, results, strict=True):
        report = agent.evaluate("CartPole-v1", episodes=100, seed=10_000 + seed)
        runs.append({"seed": seed, "mean_return": report.mean_return, "steps": result.steps,
                     "reached_threshold": result.reached_threshold})  # fmt: skip
    return {"seconds": seconds, "runs": runs}


# qlearn's DQNConfig() defaults in SB3's words, for a throughput comparison of like work
SB3_LIKE_QLEARN = dict(
    learning_rate=2.5e-3, buffer_size=50_000, learning_starts=1000, batch_size=64, tau=0.01,
    gamma=0.99, train_freq=4, gradient_steps=1, n_steps=3, target_update_interval=1,
    exploration_fraction=0.2, exploration_final_eps=0.02, max_grad_norm=10.0,
    policy_kwargs=dict(net_arch=[64, 64]),
)  # fmt: skip


def _sb3_steps(seed: int, steps: int) -> float:
    """One SB3 process's run of ``steps`` steps; its wall time."""
    from stable_baselines3 import DQN as SB3DQN

    torch.set_num_threads(1)
    model = SB3DQN("MlpPolicy", gym.make("CartPole-v1"), seed=seed, device="cpu", verbose=0,
                   **SB3_LIKE_QLEARN)  # fmt: skip
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    return time.perf_counter() - t0


def scaling(sizes: list[int], steps: int, sb3: bool) -> list[dict[str, Any]]:
    """Training steps per second, per seed and in total, for N seeds: qlearn's batch,
    and N SB3 processes over every core."""
    free = dict(select_every=0, stop_at_threshold=False)
    rows = []
    for n in sizes:
        t0 = time.perf_counter()
        DQN(**free).fit_many("CartPole-v1", seeds=range(n), steps=steps, progress=False)
        wall = time.perf_counter() - t0
        row: dict[str, Any] = {
            "n": n,
            "qlearn_seconds": wall,
            "qlearn_per_seed": steps / wall,
            "qlearn_total": n * steps / wall,
        }
        if sb3:
            t0 = time.perf_counter()
            with ProcessPoolExecutor(min(n, os.cpu_count() or 1)) as pool:
                list(pool.map(_sb3_steps, range(n), [steps] * n))
            wall = time.perf_counter() - t0
            row |= {"sb3_seconds": wall, "sb3_per_seed": steps / wall,
                    "sb3_total": n * steps / wall}  # fmt: skip
        rows.append(row)
        line = (f"N={n:3d}: qlearn batch {row['qlearn_per_seed']:8,.0f} steps/s a seed, "
                f"{row['qlearn_total']:9,.0f} in total")  # fmt: skip
        if sb3:
            line += (f"; SB3, {n} processes: {row['sb3_per_seed']:7,.0f} a seed, "
                     f"{row['sb3_total']:8,.0f} in total")  # fmt: skip
        print(line, flush=True)
    return rows


def same_learner(seeds: range, steps: int) -> dict[str, Any]:
    """Seeds alone and in one batch, as two samples of one learner."""
    from scipy import stats

    alone = [run_qlearn(seed, steps)["mean_return"] for seed in seeds]
    batch = [r["mean_return"] for r in run_batched(seeds, steps)["runs"]]
    solved = [sum(r >= SOLVED for r in x) for x in (alone, batch)]
    n = len(seeds)
    out = {
        "seeds": [seeds.start, seeds.stop - 1], "alone": _distribution(alone),
        "batched": _distribution(batch), "solved": solved,
        "fisher_p": float(stats.fisher_exact([[solved[0], n - solved[0]],
                                              [solved[1], n - solved[1]]])[1]),
        "mannwhitney_p": float(stats.mannwhitneyu(alone, batch).pvalue),
        "ks_p": float(stats.ks_2samp(alone, batch).pvalue),
    }  # fmt: skip
    print(
        f"seeds {seeds.start}-{seeds.stop - 1}: solved alone {solved[0]}/{n}, batched "
        f"{solved[1]}/{n} (Fisher p = {out['fisher_p']:.3f}); final returns median "
        f"{out['alone']['median']:.1f} against {out['batched']['median']:.1f}, min "
        f"{out['alone']['min']:.1f} against {out['batched']['min']:.1f} (Mann-Whitney p = "
        f"{out['mannwhitney_p']:.3f}, Kolmogorov-Smirnov p = {out['ks_p']:.3f})"
    )
    return out


SEAMS = {
    "defaults": {},
    "prioritized replay": {"prioritized_replay": True},
    "dueling": {"dueling": True},
    "both": {"prioritized_replay": True, "dueling": True},
}


def seams(seeds: range, steps: int) -> dict[str, Any]:
    """The held-out seeds as one batch with each of the DQN's two options on and off."""
    out: dict[str, Any] = {"seeds": [seeds.start, seeds.stop - 1], "steps": steps}
    for name, config in SEAMS.items():
        run = run_batched(seeds, steps, **config)
        returns = [r["mean_return"] for r in run["runs"]]
        out[name] = {"config": config, "seconds": run["seconds"],
                     "solved": sum(x >= SOLVED for x in returns),
                     "returns": _distribution(returns)}  # fmt: skip
        row = out[name]
        print(f"{name:20s} solved {row['solved']:2d}/{len(seeds)}, median return "
              f"{row['returns']['median']:6.1f}, min {row['returns']['min']:6.1f}, "
              f"{run['seconds']:6.1f} s", flush=True)  # fmt: skip
    return out


def _distribution(returns: list[float]) -> dict[str, Any]:
    r = np.sort(np.asarray(returns))
    return {
        "sorted": [round(float(x), 1) for x in r],
        "min": float(r[0]),
        "median": float(np.median(r)),
        "mean": float(r.mean()),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--first-seed", type=int, default=1000, help="held out: 40 or more")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int, default=50_000)
    p.add_argument("--json", help="write the results here too")
    p.add_argument("--no-sb3", action="store_true", help="run qlearn's DQN only")
    p.add_argument("--batched", action="store_true", help="also the seeds as one batch")
    p.add_argument("--scaling", help="only the throughput of N seeds, e.g. 1,4,20,64")
    p.add_argument("--scaling-steps", type=int, default=10_000, help="steps a seed (--scaling)")
    p.add_argument("--same-learner", action="store_true", help="seeds 0-39 alone and batched")
    p.add_argument("--seams", action="store_true", help="prioritized replay, dueling: on/off")
    args = p.parse_args()
    if args.same_learner:
        out = same_learner(range(0, 40), args.steps)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(out, f, indent=2)
        return
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if set(seeds) & set(TUNING_SEEDS):
        print(
            f"bench_dqn_cartpole: seeds {seeds.start}-{seeds.stop - 1} overlap the tuning "
            f"seeds {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1}: give --first-seed 40 or more",
            file=sys.stderr,
        )
        sys.exit(2)
    if not args.no_sb3 and importlib.util.find_spec("stable_baselines3") is None:
        print(
            "bench_dqn_cartpole: Stable-Baselines3 is not installed: pip install "
            "'qlearn[bench]' (or make bench-dqn), or run with --no-sb3",
            file=sys.stderr,
        )
        sys.exit(2)
    if args.seams:
        out = seams(seeds, args.steps)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(out, f, indent=2)
        return
    if args.scaling:
        sizes = [int(x) for x in args.scaling.split(",")]
        table = scaling(sizes, args.scaling_steps, sb3=not args.no_sb3)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"steps": args.scaling_steps, "scaling": table}, f, indent=2)
        return
    batched = run_batched(seeds, args.steps) if args.batched else None
    if batched is not None:
        b = batched["runs"]
        print(f"batched: {len(b)} seeds in {batched['seconds']:.1f} s, solved "
              f"{sum(r['mean_return'] >= SOLVED for r in b)}/{len(b)}", flush=True)  # fmt: skip
    torch.set_num_threads(1)
    sides = ["qlearn"] if args.no_sb3 else ["qlearn", "sb3"]
    rows = []
    for seed in seeds:
        row: dict[str, Any] = {"seed": seed, "qlearn": run_qlearn(seed, args.steps)}
        if not args.no_sb3:
            row["sb3"] = run_sb3(seed, args.steps)
        rows.append(row)
        print(
            f"seed {seed}: "
            + "   ".join(
                f"{side} {row[side]['seconds']:6.1f} s, return {row[side]['mean_return']:6.1f}"
                for side in sides
            ),
            flush=True,
        )
    summary: dict[str, Any] = {"steps": args.steps, "seeds": [seeds.start, seeds.stop - 1]}
    for side in sides:
        runs = [r[side] for r in rows]
        summary[side] = {
            "solved": sum(r["mean_return"] >= SOLVED for r in runs),
            "returns": _distribution([r["mean_return"] for r in runs]),
            "mean_seconds": float(np.mean([r["seconds"] for r in runs])),
        }
    q = [r["qlearn"] for r in rows]
    summary["qlearn"] |= {
        "mean_training_steps": float(np.mean([r["steps"] for r in q])),
        "eval_episodes": int(sum(r["eval_episodes"] for r in q)),
        "eval_env_steps": int(sum(r["eval_env_steps"] for r in q)),
    }
    n = len(rows)
    lines = [
        f"held-out seeds {seeds.start}-{seeds.stop - 1}, {args.steps:,} steps at most, "
        f"solved = 100 greedy episodes averaging >= {SOLVED:.0f}"
    ]
    for side in sides:
        s = summary[side]
        lines.append(
            f"{side}: solved {s['solved']}/{n}; returns min {s['returns']['min']:.1f}, "
            f"median {s['returns']['median']:.1f}; mean wall time {s['mean_seconds']:.1f} s"
        )
    qs = summary["qlearn"]
    lines.append(
        f"qlearn trained {qs['mean_training_steps']:,.0f} steps a run on average; its "
        f"evaluations during training played {qs['eval_episodes']:,} episodes, "
        f"{qs['eval_env_steps']:,} env steps, apart from those"
    )
    if not args.no_sb3:
        ratio = summary["sb3"]["mean_seconds"] / summary["qlearn"]["mean_seconds"]
        summary["time_ratio"] = ratio
        lines.append(f"wall time: qlearn takes 1/{ratio:.1f} of SB3's")
    if batched is not None:
        b, sequential = batched["runs"], sum(r["qlearn"]["seconds"] for r in rows)
        summary["batched"] = {
            "seconds": batched["seconds"], "sequential_seconds": sequential,
            "speedup": sequential / batched["seconds"],
            "solved": sum(r["mean_return"] >= SOLVED for r in b),
            "returns": _distribution([r["mean_return"] for r in b]),
            "mean_training_steps": float(np.mean([r["steps"] for r in b])), "runs": b,
        }  # fmt: skip
        sb = summary["batched"]
        lines.append(
            f"qlearn batched: solved {sb['solved']}/{n}; returns min {sb['returns']['min']:.1f}, "
            f"median {sb['returns']['median']:.1f}; {sb['seconds']:.1f} s for all {n} seeds, "
            f"against {sequential:.1f} s one after another ({sb['speedup']:.1f}x)"
        )
    summary["runs"] = rows
    print("\n".join(lines))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)


if __name__ == "__main__":
    main()
