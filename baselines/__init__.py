"""Baseline redundancy-resolution policies, their evaluation and the leaderboard.

:mod:`~baselines.policies` (the classical rows), :mod:`~baselines.evaluate` (scores every policy
and writes ``leaderboards/``), :mod:`~baselines.metrics` (episode scores, IQM and bootstrap CIs),
:mod:`~baselines.sweep` (the baselines' parameters), :mod:`~baselines.train` (stable-baselines3
agents), :mod:`~baselines.agents` (the shipped agents' safe format) and
:mod:`~baselines.readme_tables` (the README's generated tables).
"""
