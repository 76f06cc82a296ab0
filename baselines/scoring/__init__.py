"""Scoring and the leaderboards: an episode's metrics and their statistics
(:mod:`~.metrics`), the leaderboard's files (:mod:`~.leaderboard`), the v0 rows and episodes
(:mod:`~.rows`), the v1 benchmark (:mod:`~.v1_scoring`, :mod:`~.benchmark`, its Pareto figure
:mod:`~.pareto` and learning curves :mod:`~.curves`), the README's tables
(:mod:`~.readme_tables`) and the runs' progress lines (:mod:`~.runtime`)."""
