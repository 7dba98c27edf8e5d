"""qlearn's DQN beside Stable-Baselines3's on CartPole-v1, side by side on this machine.

    python benchmarks/bench_dqn_cartpole.py [--seeds 5] [--steps 50000] [--json out.json]
    python benchmarks/bench_dqn_cartpole.py --seeds 10 --no-sb3    # qlearn alone

Stable-Baselines3 runs with rl-baselines3-zoo's CartPole-v1 hyperparameters;
qlearn with its defaults (``DQNConfig()``). Both get the same number of
environment steps, one torch thread, and the same evaluation: mean return over
100 episodes of the greedy (deterministic) policy. Runs alternate, one at a time.
stable-baselines3 is needed for this script only: pip install stable-baselines3.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time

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


def run_sb3(seed: int, steps: int) -> dict[str, float]:
    from stable_baselines3 import DQN as SB3DQN

    env = gym.make("CartPole-v1")
    t0 = time.perf_counter()
    model = SB3DQN("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ZOO)
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - t0
    act = lambda obs, info: int(model.predict(obs, deterministic=True)[0])  # noqa: E731
    report = evaluate_live(act, gym.make("CartPole-v1"), episodes=100, seed=10_000 + seed)
    return {"seconds": seconds, "mean_return": report.mean_return}


def run_qlearn(seed: int, steps: int) -> dict[str, float]:
    t0 = time.perf_counter()
    agent = DQN()
    agent.fit("CartPole-v1", steps=steps, seed=seed, progress=False)
    seconds = time.perf_counter() - t0
    report = agent.evaluate("CartPole-v1", episodes=100, seed=10_000 + seed)
    return {"seconds": seconds, "mean_return": report.mean_return}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=50_000)
    p.add_argument("--json", help="write the results here too")
    p.add_argument("--no-sb3", action="store_true", help="run qlearn's DQN only")
    args = p.parse_args()
    if not args.no_sb3 and importlib.util.find_spec("stable_baselines3") is None:
        print(
            "bench_dqn_cartpole: Stable-Baselines3 is not installed: pip install "
            "'qlearn[bench]' (or make bench-dqn), or run with --no-sb3",
            file=sys.stderr,
        )
        sys.exit(2)
    torch.set_num_threads(1)
    rows = []
    for seed in range(args.seeds):
        ours = run_qlearn(seed, args.steps)
        if args.no_sb3:
            rows.append({"seed": seed, "qlearn": ours})
            print(f"seed {seed}: qlearn {ours['seconds']:6.1f} s, "
                  f"return {ours['mean_return']:6.1f}", flush=True)  # fmt: skip
            continue
        sb3 = run_sb3(seed, args.steps)
        rows.append({"seed": seed, "sb3": sb3, "qlearn": ours})
        print(f"seed {seed}: SB3 {sb3['seconds']:6.1f} s, return {sb3['mean_return']:6.1f}   "
              f"qlearn {ours['seconds']:6.1f} s, return {ours['mean_return']:6.1f}   "
              f"time ratio {sb3['seconds'] / ours['seconds']:.1f}x", flush=True)  # fmt: skip
    if args.no_sb3:
        solved = sum(r["qlearn"]["mean_return"] >= 475 for r in rows)
        print(f"solved (>= 475): qlearn {solved}/{args.seeds}")
        return
    summary = {
        "steps": args.steps,
        "sb3_solved": sum(r["sb3"]["mean_return"] >= 475 for r in rows),
        "qlearn_solved": sum(r["qlearn"]["mean_return"] >= 475 for r in rows),
        "sb3_mean_seconds": float(np.mean([r["sb3"]["seconds"] for r in rows])),
        "qlearn_mean_seconds": float(np.mean([r["qlearn"]["seconds"] for r in rows])),
        "runs": rows,
    }
    summary["time_ratio"] = summary["sb3_mean_seconds"] / summary["qlearn_mean_seconds"]
    print(f"solved (>= 475): SB3 {summary['sb3_solved']}/{args.seeds}, qlearn "
          f"{summary['qlearn_solved']}/{args.seeds}; mean time SB3 "
          f"{summary['sb3_mean_seconds']:.1f} s, qlearn {summary['qlearn_mean_seconds']:.1f} s "
          f"({summary['time_ratio']:.1f}x)")  # fmt: skip
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)


if __name__ == "__main__":
    main()
