"""The Gymnasium environments: ``RedundantPuma-v0`` (the paper's task) and ``RedundantPuma-v1``
(the benchmark suite), each as a single env and a vector env over one engine.

:mod:`~.config` (the validated options), :mod:`~.episode` (what the single and the vector env
share), :mod:`~.env`, :mod:`~.vector_env`, :mod:`~.env_v1` and :mod:`~.render`.
"""

from .config import EnvConfig
from .env import RedundantPumaEnv
from .env_v1 import RedundantPumaV1Env, RedundantPumaV1VectorEnv
from .vector_env import RedundantPumaVectorEnv

__all__ = [
    "EnvConfig",
    "RedundantPumaEnv",
    "RedundantPumaV1Env",
    "RedundantPumaV1VectorEnv",
    "RedundantPumaVectorEnv",
]
