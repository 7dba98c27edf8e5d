"""Agents: the tabular TD agents (tabular.py, with loop.py their plain-Python twin)
and the Deep Q-Network (dqn/, the dqn extra)."""
