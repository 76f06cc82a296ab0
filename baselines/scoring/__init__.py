"""Scoring and the leaderboards: an episode's metrics and their statistics
(:mod:`~.metrics`), the leaderboard's files (:mod:`~.leaderboard`), the v0 rows and episodes
(:mod:`~baselines.scoring.rows`), the v1 benchmark (:mod:`~.v1_scoring`, :mod:`~.benchmark`, its Pareto figure
:mod:`~.pareto` and learning curves :mod:`~.curves`), the README's and the docs' tables
(:mod:`~.readme_tables`) and the runs' progress lines (:mod:`~.runtime`)."""
