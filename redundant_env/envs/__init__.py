"""The Gymnasium environments: one env class and one vector env class, configured by an env
spec (:mod:`~redundant_env.envs.spec`: ``RedundantPuma-v0``, the paper's task;
``RedundantPuma-v1``, the benchmark suite).

:mod:`~redundant_env.envs.spec` (the versions; ``RedundantPuma-v2``, the branch suite under real
sensing, in :mod:`~.env_v2`), :mod:`~.config` (the validated options), :mod:`~.episode` (what
the single and the vector env share), :mod:`~.env`, :mod:`~.vector_env`, :mod:`~.env_v1` (v1's
documentation and classes) and :mod:`~.render`. The env classes are imported on first use, so
that the specs and the options work without Gymnasium.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "EnvConfig",
    "RedundantPumaEnv",
    "RedundantPumaV1Env",
    "RedundantPumaV1VectorEnv",
    "RedundantPumaV2Env",
    "RedundantPumaV2VectorEnv",
    "RedundantPumaVectorEnv",
]

_HOME = {
    "EnvConfig": "config",
    "RedundantPumaEnv": "env",
    "RedundantPumaVectorEnv": "vector_env",
    "RedundantPumaV1Env": "env_v1",
    "RedundantPumaV1VectorEnv": "env_v1",
    "RedundantPumaV2Env": "env_v2",
    "RedundantPumaV2VectorEnv": "env_v2",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
