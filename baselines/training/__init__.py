"""Training agents: the settings per env (:mod:`~.settings`), one run with its checkpoints and
callbacks (:mod:`~baselines.training.train`, :mod:`~.checkpoints`, :mod:`~.callbacks`), the
compiled vector env for SB3 (:mod:`~.sb3_vec`), sweeps and searches on Ray (:mod:`~.ray_sweep`,
:mod:`~.ray_search`), rl-zoo3's files (:mod:`~.zoo`) and the v1 ANFIS (:mod:`~.anfis_v1`)."""
