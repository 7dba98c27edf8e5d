"""Make the gallery (docs/gallery.md): every picture qlearn draws, from the commands' own functions.

    python examples/make_gallery.py                 # writes docs/gallery/*.png
    python examples/make_gallery.py --out DIR --quick   # small runs, for a check

Each picture is what a command draws with --plot (named beside each below).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import qlearn
from qlearn.apps.factory import optimal_route
from qlearn.apps.factory.plots import route_figure
from qlearn.apps.news.plots import regret_figure
from qlearn.apps.traffic import Intersection
from qlearn.apps.traffic.plots import traffic_figure
from qlearn.apps.traffic.report import compare_controllers
from qlearn.apps.webconfig.plots import webconfig_figure
from qlearn.apps.webconfig.report import webconfig_report
from qlearn.book.chapter8 import figure_8_2, figure_8_4
from qlearn.book.chapter10 import figure_10_1, figure_10_2, figure_12_10
from qlearn.envs.registry import recommended
from qlearn.plots import learning_curves
from qlearn.plots.book import book_figure
from qlearn.plots.policy import policy_picture


def grid_policy(env: str, episodes: int) -> Callable[[Path], None]:
    """qlearn train ENV --plot-policy FILE"""

    def draw(path: Path) -> None:
        mdp = qlearn.from_gymnasium(env)
        agent = qlearn.QLearning(**recommended(mdp.env_id))
        agent.fit(mdp, episodes=episodes, seed=0)
        plan = qlearn.value_iteration(mdp, agent.config.gamma)
        policy_picture(mdp, agent.q, plan, path, title=f"Q-learning on {env}, seed 0")

    return draw


def taxi_curves(seeds: int, episodes: int) -> Callable[[Path], None]:
    """qlearn train taxi --plot FILE --plot-seeds 10"""

    def draw(path: Path) -> None:
        mdp = qlearn.from_gymnasium("taxi")
        agents = [qlearn.QLearning(alpha=0.1, gamma=0.6, epsilon=0.1) for _ in range(seeds)]
        results = qlearn.fit_many(agents, mdp, episodes=episodes, seeds=list(range(seeds)))
        plan = qlearn.value_iteration(mdp, 0.6)
        optimum = qlearn.evaluate_policy(mdp, plan.policy).expected_return
        title = f"Q-learning on Taxi, seeds 0-{seeds - 1}"
        learning_curves(results, path, optimum=optimum, title=title)

    return draw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "docs" / "gallery")
    parser.add_argument("--quick", action="store_true", help="small runs, for a check")
    args = parser.parse_args()
    q = args.quick
    pictures: dict[str, Callable[[Path], None]] = {
        "taxi_curves.png": taxi_curves(3 if q else 10, 2_000 if q else 100_000),
        "taxi_episode.png": grid_policy("taxi", 2_000 if q else 100_000),
        "frozenlake_policy.png": grid_policy("FrozenLake-v1", 2_000 if q else 100_000),
        "frozenlake8x8_policy.png": grid_policy("FrozenLake8x8-v1", 2_000 if q else 100_000),
        "cliffwalking_policy.png": grid_policy("CliffWalking-v1", 500 if q else 5_000),
        "slipgrid_policy.png": grid_policy("slipgrid", 2_000 if q else 100_000),
        "factory_route.png": lambda p: route_figure(optimal_route("L1", "L9"), p),
        "traffic.png": lambda p: traffic_figure(
            compare_controllers(
                Intersection(queue_cap=6 if q else 20), episodes=300 if q else 5_000
            ),
            p,
        ),
        "news_regret.png": lambda p: regret_figure(p, rounds=1_000 if q else 20_000),
        "webconfig.png": lambda p: webconfig_figure(
            webconfig_report(chunks=10 if q else 200, hill_periods=2_000 if q else 200_000), p
        ),
        "book_8_2.png": lambda p: book_figure(figure_8_2(runs=3 if q else 30), p),
        "book_8_4.png": lambda p: book_figure(figure_8_4(runs=3 if q else 20), p),
        "book_10_1.png": lambda p: book_figure(figure_10_1(resolution=10 if q else 40), p),
        "book_10_2.png": lambda p: book_figure(figure_10_2(runs=2 if q else 100), p),
        "book_12_10.png": lambda p: book_figure(figure_12_10(runs=1 if q else 30), p),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    for name, draw in pictures.items():
        draw(args.out / name)
        print(f"wrote {args.out / name}")


if __name__ == "__main__":
    main()
