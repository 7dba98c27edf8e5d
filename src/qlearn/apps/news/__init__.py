"""News recommendation: articles for readers of several segments, as a contextual
bandit (gamma 0, ``qlearn/NewsBandit-v0``, also known as ``news``) and as sessions
where what a reader was shown changes what they click next (gamma 0.9); the bandit
learners by exact regret; offline evaluation."""

from qlearn.application import Application, declare
from qlearn.apps.news.env import ENV_ID, NewsBanditEnv
from qlearn.apps.news.model import NewsProblem, news_mdp
from qlearn.envs.registry import register

# One reader an episode: Q-learning with gamma 0 is a sample-average bandit per segment.
register(
    ENV_ID,
    "qlearn.apps.news.env:NewsBanditEnv",
    max_episode_steps=1,
    hyperparameters={"alpha": 0.05, "gamma": 0.0, "epsilon": 0.1},
)

declare(
    Application(
        "news",
        "News recommendation",
        commands=("qlearn.apps.news.cli:news",),
        extras={"offline": "replay and IPS: offline evaluation from logged readers"},
    )
)

__all__ = ["ENV_ID", "NewsBanditEnv", "NewsProblem", "news_mdp"]
