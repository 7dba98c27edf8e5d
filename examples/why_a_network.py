"""Why a network: where the Q-table cannot go, and where both can.

    python examples/why_a_network.py

CartPole's state is four real numbers, so no table lists it: the tabular agent
refuses it, and DQN learns it. Taxi's 500 states fit a table; DQN, fed them one
hot, learns them too, and value iteration says how close each came.
"""

from __future__ import annotations

import qlearn
from qlearn import DQN, QLearning, evaluate


def main() -> None:
    try:
        QLearning().fit("CartPole-v1", episodes=10, seed=0)
    except ValueError as e:
        print(f"Q-table on CartPole: {e}")
    cartpole = DQN()
    result = cartpole.fit("CartPole-v1", steps=50_000, seed=0)
    report = cartpole.evaluate("CartPole-v1", episodes=100, seed=1)
    print(f"DQN on CartPole: {result.steps:,} steps in {result.seconds:.1f} s, "
          f"greedy mean return {report.mean_return:.1f} of 500")  # fmt: skip

    table = QLearning()
    table.fit("taxi", episodes=100_000, seed=0)
    network = DQN(gamma=0.99)
    network.fit("taxi", steps=100_000, seed=0)
    for name, agent in (("Q-table", table), ("DQN", network)):
        opt = evaluate(agent, "taxi", episodes=100, seed=1).optimality
        assert opt is not None
        print(f"{name} on Taxi: optimal action in {opt.agreement:.1%} of "
              f"{opt.states_checked} reachable states (value iteration's), "
              f"{opt.policy_mean_steps:.2f} steps per episode (optimum "
              f"{opt.optimal_mean_steps:.2f})")  # fmt: skip
    print(f"qlearn {qlearn.__version__}")


if __name__ == "__main__":
    main()
