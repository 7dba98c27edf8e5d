"""qlearn's DQN beside Stable-Baselines3's on CartPole-v1, on seeds tuning never saw.

    python benchmarks/bench_dqn_cartpole.py [--first-seed 1000] [--seeds 20] [--json out.json]
    python benchmarks/bench_dqn_cartpole.py --seeds 20 --no-sb3       # qlearn alone

The protocol. qlearn's defaults (``DQNConfig()``) were chosen by measurement on
seeds 0-39 only (the tuning seeds); this report runs on seeds from 1000 on, which
no choice looked at. Stable-Baselines3 runs with rl-baselines3-zoo's CartPole-v1
hyperparameters. Both get 50,000 environment steps at most, one torch thread, and
the same test: the mean return of 100 greedy episodes on env seeds of their own
(10,000 + seed); solved means at least 475. Runs alternate, one at a time, and each
run's wall time includes everything its fit does. qlearn's evaluation episodes
during training (config.eval_every) are counted apart from its training steps.
stable-baselines3 is needed for this script only: pip install 'qlearn[bench]'.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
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
    args = p.parse_args()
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
    summary["runs"] = rows
    print("\n".join(lines))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)


if __name__ == "__main__":
    main()
