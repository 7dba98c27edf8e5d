"""The seminar's factory robot: routes between nine locations L1..L9.

layout.py the locations, corridors and layout files; model.py the MDP and the
greedy route; report.py the seminar's training recipe and its route; cli.py ``qlearn route``.
"""

from qlearn.application import Application, declare
from qlearn.apps.factory.layout import CORRIDORS, LOCATIONS, load_layout, reward_matrix
from qlearn.apps.factory.model import factory_mdp, greedy_route
from qlearn.apps.factory.report import RouteResult, optimal_route

declare(
    Application(
        "factory",
        "The factory robot",
        commands=("qlearn.apps.factory.cli:route",),
        extras={"layout": "the layout files a user's factory is read from"},
    )
)

__all__ = [
    "CORRIDORS",
    "LOCATIONS",
    "RouteResult",
    "factory_mdp",
    "greedy_route",
    "load_layout",
    "optimal_route",
    "reward_matrix",
]
