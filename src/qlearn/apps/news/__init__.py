"""News recommendation: articles for readers of several segments, as a contextual
bandit (gamma 0) and as sessions where what a reader was shown changes what they
click next (gamma 0.9); bandit learners by exact regret; offline evaluation."""

from qlearn.apps.news.bandit import NewsBanditEnv
from qlearn.apps.news.model import NewsProblem, news_mdp

__all__ = ["NewsBanditEnv", "NewsProblem", "news_mdp"]
