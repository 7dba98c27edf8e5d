"""Our own environments (factory routes, slip grid) and the environment registry.

envs never import agents; the factory's route helpers take a Q-table, not an agent.
"""

from qlearn.envs.registry import _register_own

_register_own()  # gymnasium.make("qlearn/...") works once qlearn.envs is imported
