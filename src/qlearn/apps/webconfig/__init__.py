"""Web system configuration: a server's worker limit and keep-alive under a load that
changes as a Markov chain; response time from M/M/c queueing (Erlang C)."""

from qlearn.application import Application, declare
from qlearn.apps.webconfig.model import WebConfigProblem, erlang_c, webconfig_mdp

declare(
    Application(
        "webconfig",
        "Web server configuration",
        commands=("qlearn.apps.webconfig.cli:webconfig",),
    )
)

__all__ = ["WebConfigProblem", "erlang_c", "webconfig_mdp"]
