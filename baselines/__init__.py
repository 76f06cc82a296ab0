"""Baseline redundancy-resolution policies, their evaluation and the leaderboards.

In layers: :mod:`~baselines.policies` (the classical rows and the SB3 adapter),
:mod:`~baselines.agents` (the shipped agents' safe format), :mod:`~baselines.scoring` (episode
scores and statistics, the leaderboards, the v1 benchmark), :mod:`~baselines.training`
(stable-baselines3 agents, Ray, rl-zoo3) and :mod:`~baselines.tuning` (the classical methods'
sweeps), and :mod:`~baselines.evaluate` on top (scores every policy on ``RedundantPuma-v0`` and
writes ``leaderboards/``).
"""
