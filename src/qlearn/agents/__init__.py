"""Agents: tabular TD learners (and, with the [dqn] extra, a Deep Q-Network)."""
