"""Our own environments (factory routes, slip grid) and the environment registry.

envs never import agents; the factory's route helpers take a Q-table, not an agent.
"""
